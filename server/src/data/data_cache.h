// Loaded data sets, shared by everything that renders them: each source is loaded once.
//
// Thread contract: get() may be called from any thread; concurrent calls for the same
// source wait for one load; a failed load is not cached (the next call retries).
#pragma once

#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "data/data_set.h"
#include "data/point_set.h"

namespace rs {

class DataCache {
 public:
  explicit DataCache(LoadOptions options = {}) : options_(options) {}
  DataSet get(const std::string& spec);  // throws rs::Error from the loader
  // A point set (data/point_set.h), cached like the data sets (by file and options).
  std::shared_ptr<const PointSet> getPoints(const std::string& path, const PointSetOptions& options);
  size_t size() const;
  // Memory of the loaded data sets (owned + mapped).
  uint64_t bytes() const;
  // The out-of-core volumes loaded (their brick caches, for /metrics).
  std::vector<std::shared_ptr<const BrickedVolume>> bricked() const;
  // Drops data sets nobody else holds (sessions keep theirs alive); returns bytes freed.
  uint64_t evictUnused();

 private:
  struct Entry {
    std::mutex loading;
    bool loaded = false;
    DataSet data;
    std::shared_ptr<const PointSet> points;  // the entries of getPoints
    long users() const;
    uint64_t bytes() const;
  };
  std::shared_ptr<Entry> entry(const std::string& key);
  LoadOptions options_;
  mutable std::mutex mutex_;
  std::map<std::string, std::shared_ptr<Entry>> entries_;
};

}  // namespace rs
