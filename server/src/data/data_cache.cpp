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

uint64_t DataCache::bytes() const {
  std::lock_guard<std::mutex> lock(mutex_);
  uint64_t total = 0;
  for (const auto& [spec, e] : entries_) {
    std::unique_lock<std::mutex> loading(e->loading, std::try_to_lock);
    if (loading.owns_lock() && e->loaded) total += e->data.memory().total();
  }
  return total;
}

uint64_t DataCache::evictUnused() {
  std::lock_guard<std::mutex> lock(mutex_);
  uint64_t freed = 0;
  for (auto it = entries_.begin(); it != entries_.end();) {
    std::unique_lock<std::mutex> loading(it->second->loading, std::try_to_lock);
    const DataSet& d = it->second->data;
    const long users = d.volume    ? d.volume.use_count()
                       : d.mesh    ? d.mesh.use_count()
                       : d.surface ? d.surface.use_count()
                                   : 0;
    if (loading.owns_lock() && it->second.use_count() == 1 && (!it->second->loaded || users == 1)) {
      if (it->second->loaded) freed += d.memory().total();
      loading.unlock();
      it = entries_.erase(it);
    } else {
      ++it;
    }
  }
  return freed;
}

size_t DataCache::size() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return entries_.size();
}

}  // namespace rs
