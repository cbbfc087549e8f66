#include "net/scheduler.h"

#include <algorithm>

namespace rs {

Scheduler::Scheduler(int workers) {
  for (int i = 0; i < std::max(1, workers); ++i) threads_.emplace_back([this] { loop(); });
}

Scheduler::~Scheduler() { stop(); }

void Scheduler::add(const std::shared_ptr<Session>& s) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    sessions_.push_back({s, floor_});
    ++epoch_;
  }
  cv_.notify_all();
}

void Scheduler::remove(uint64_t id) {
  std::lock_guard<std::mutex> lock(mutex_);
  sessions_.erase(std::remove_if(sessions_.begin(), sessions_.end(),
                                 [id](const Entry& e) { return e.session->id() == id; }),
                  sessions_.end());
}

void Scheduler::notify() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ++epoch_;
  }
  cv_.notify_all();
}

void Scheduler::stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stop_ && threads_.empty()) return;
    stop_ = true;
  }
  cv_.notify_all();
  for (std::thread& t : threads_)
    if (t.joinable()) t.join();
  threads_.clear();
}

void Scheduler::loop() {
  std::unique_lock<std::mutex> lock(mutex_);
  while (!stop_) {
    const uint64_t seen = epoch_;
    const Clock::time_point now = Clock::now();
    Clock::time_point wakeAt = Clock::time_point::max();
    // The ready session with the least worker time (ties: round-robin order).
    size_t best = sessions_.size();
    for (size_t k = 0; k < sessions_.size(); ++k) {
      const size_t i = (next_ + k) % sessions_.size();
      const Entry& e = sessions_[i];
      if (busy_.count(e.session->id())) continue;
      if ((best == sessions_.size() || e.used < sessions_[best].used) && e.session->needsWork(now, wakeAt)) best = i;
    }
    if (best == sessions_.size()) {
      if (wakeAt == Clock::time_point::max()) cv_.wait(lock, [&] { return stop_ || epoch_ != seen; });
      else cv_.wait_until(lock, wakeAt, [&] { return stop_ || epoch_ != seen; });
      continue;
    }
    next_ = best + 1;
    Entry& entry = sessions_[best];
    entry.used = std::max(entry.used, floor_ - kMaxCredit);  // no hoarding while idle
    floor_ = std::max(floor_, entry.used);
    const std::shared_ptr<Session> chosen = entry.session;
    busy_.insert(chosen->id());
    lock.unlock();
    const Clock::time_point t0 = Clock::now();
    chosen->work();
    const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
    lock.lock();
    busy_.erase(chosen->id());
    for (Entry& e : sessions_)  // the vector may have changed while unlocked
      if (e.session == chosen) e.used += seconds;
    ++epoch_;  // the session may have more to do; let others look again
    cv_.notify_all();
  }
}

}  // namespace rs
