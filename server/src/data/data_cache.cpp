#include "data/data_cache.h"

#include "data/source.h"

namespace rs {

DataSet DataCache::get(const std::string& spec) {
  std::shared_ptr<Entry> entry;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto& slot = entries_[spec];
    if (!slot) slot = std::make_shared<Entry>();
    entry = slot;
  }
  std::lock_guard<std::mutex> lock(entry->loading);
  if (!entry->loaded) {
    entry->data = openData(spec, options_);  // on throw, the entry stays unloaded
    entry->loaded = true;
  }
  return entry->data;
}

size_t DataCache::size() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return entries_.size();
}

}  // namespace rs
