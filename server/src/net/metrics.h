// Server metrics in Prometheus text format (/metrics). Thread contract: every member may be
// updated from any thread (atomics; histograms take a short lock).
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

namespace rs {

class Histogram {
 public:
  explicit Histogram(std::vector<double> bounds) : bounds_(std::move(bounds)), counts_(bounds_.size() + 1, 0) {}
  void observe(double v);
  // Text lines for name (buckets, sum, count).
  std::string text(const std::string& name, const std::string& help) const;
  // Approximate quantile from the buckets (upper bound of the bucket holding it).
  double quantile(double q) const;

 private:
  mutable std::mutex mutex_;
  std::vector<double> bounds_;
  std::vector<uint64_t> counts_;
  double sum_ = 0.0;
  uint64_t count_ = 0;
};

struct Metrics {
  std::atomic<int64_t> sessions{0};
  std::atomic<uint64_t> sessionsTotal{0}, framesFull{0}, framesCoarse{0}, framesPath{0}, framesCancelled{0}, tilesSent{0},
      bytesSent{0}, messagesReceived{0}, errors{0}, rejectedConnections{0}, rxPauses{0};
  Histogram renderSeconds{{0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1, 2, 5}};
  Histogram encodeSeconds{{0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2}};
  Histogram latencySeconds{{0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1, 2, 5, 10}};
};

}  // namespace rs
