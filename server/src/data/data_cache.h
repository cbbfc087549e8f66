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

namespace rs {

class DataCache {
 public:
  explicit DataCache(LoadOptions options = {}) : options_(options) {}
  DataSet get(const std::string& spec);  // throws rs::Error from the loader
  size_t size() const;
  // Memory of the loaded data sets (owned + mapped).
  uint64_t bytes() const;
  // Drops data sets nobody else holds (sessions keep theirs alive); returns bytes freed.
  uint64_t evictUnused();

 private:
  struct Entry {
    std::mutex loading;
    bool loaded = false;
    DataSet data;
  };
  LoadOptions options_;
  mutable std::mutex mutex_;
  std::map<std::string, std::shared_ptr<Entry>> entries_;
};

}  // namespace rs
