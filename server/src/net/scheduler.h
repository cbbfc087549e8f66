// Render workers, separate from the network thread. Sessions are served round-robin (fair
// sharing: one unit of work per turn, each frame itself parallel over all cores through
// oneTBB); a session is never worked on by two workers at once.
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
  std::vector<std::shared_ptr<Session>> sessions_;
  std::set<uint64_t> busy_;
  size_t next_ = 0;
  bool stop_ = false;
  uint64_t epoch_ = 0;  // bumped by notify, so no wake-up is lost while workers scan
  std::vector<std::thread> threads_;
};

}  // namespace rs
