// Render workers, separate from the network thread. Sessions share them fairly by render
// time, not by turns: the ready session that has used the least worker time goes next
// (each frame itself parallel over all cores through oneTBB), so a client with small
// frames is not queued behind clients with frames a hundred times as expensive. A session
// idle for a while gets at most kMaxCredit seconds ahead of the others. A session is
// never worked on by two workers at once.
#pragma once

#include <condition_variable>
#include <memory>
#include <mutex>
#include <set>
#include <thread>
#include <vector>

#include "net/session.h"

namespace rs {

class Scheduler {
 public:
  explicit Scheduler(int workers);
  ~Scheduler();
  void add(const std::shared_ptr<Session>& s);
  void remove(uint64_t id);
  void notify();  // a session may have work
  void stop();

 private:
  void loop();
  std::mutex mutex_;
  std::condition_variable cv_;
  static constexpr double kMaxCredit = 0.5;  // seconds of worker time
  struct Entry {
    std::shared_ptr<Session> session;
    double used = 0.0;  // worker seconds (virtual time)
  };
  std::vector<Entry> sessions_;
  std::set<uint64_t> busy_;
  double floor_ = 0.0;  // the virtual time of the latest session chosen
  size_t next_ = 0;     // ties: round-robin from here
  bool stop_ = false;
  uint64_t epoch_ = 0;  // bumped by notify, so no wake-up is lost while workers scan
  std::vector<std::thread> threads_;
};

}  // namespace rs
