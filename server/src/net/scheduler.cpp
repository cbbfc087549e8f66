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
    sessions_.push_back(s);
    ++epoch_;
  }
  cv_.notify_all();
}

void Scheduler::remove(uint64_t id) {
  std::lock_guard<std::mutex> lock(mutex_);
  sessions_.erase(std::remove_if(sessions_.begin(), sessions_.end(),
                                 [id](const std::shared_ptr<Session>& s) { return s->id() == id; }),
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
    std::shared_ptr<Session> chosen;
    for (size_t k = 0; k < sessions_.size() && !chosen; ++k) {
      const size_t i = (next_ + k) % sessions_.size();
      const std::shared_ptr<Session>& s = sessions_[i];
      if (busy_.count(s->id())) continue;
      if (s->needsWork(now, wakeAt)) {
        chosen = s;
        next_ = i + 1;  // round-robin: start after it next time
      }
    }
    if (!chosen) {
      if (wakeAt == Clock::time_point::max()) cv_.wait(lock, [&] { return stop_ || epoch_ != seen; });
      else cv_.wait_until(lock, wakeAt, [&] { return stop_ || epoch_ != seen; });
      continue;
    }
    busy_.insert(chosen->id());
    lock.unlock();
    chosen->work();
    lock.lock();
    busy_.erase(chosen->id());
    ++epoch_;  // the session may have more to do; let others look again
    cv_.notify_all();
  }
}

}  // namespace rs
