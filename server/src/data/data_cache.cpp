#include "data/data_cache.h"

#include "data/source.h"

namespace rs {

long DataCache::Entry::users() const {
  return points ? points.use_count() : data.volume ? data.volume.use_count() : data.mesh ? data.mesh.use_count()
                                       : data.surface ? data.surface.use_count() : 0;
}

uint64_t DataCache::Entry::bytes() const {
  if (!loaded) return 0;
  return points ? points->memory().total() : data.memory().total();
}

std::shared_ptr<DataCache::Entry> DataCache::entry(const std::string& key) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto& slot = entries_[key];
  if (!slot) slot = std::make_shared<Entry>();
  return slot;
}

std::shared_ptr<const PointSet> DataCache::getPoints(const std::string& path, const PointSetOptions& options) {
  // "\n" cannot occur in a path: the key cannot collide with a data set's spec.
  const std::shared_ptr<Entry> e = entry("points\n" + options.positions + "\n" + path);
  std::lock_guard<std::mutex> lock(e->loading);
  if (!e->loaded) {
    e->points = openPointSet(path, options, options_);
    e->loaded = true;
  }
  return e->points;
}

DataSet DataCache::get(const std::string& spec) {
  const std::shared_ptr<Entry> entry = this->entry(spec);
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
    if (loading.owns_lock()) total += e->bytes();
  }
  return total;
}

std::vector<std::shared_ptr<const BrickedVolume>> DataCache::bricked() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<std::shared_ptr<const BrickedVolume>> out;
  for (const auto& [spec, e] : entries_) {
    std::unique_lock<std::mutex> loading(e->loading, std::try_to_lock);
    if (loading.owns_lock() && e->loaded && e->data.bricked) out.push_back(e->data.bricked);
  }
  return out;
}

uint64_t DataCache::evictUnused() {
  std::lock_guard<std::mutex> lock(mutex_);
  uint64_t freed = 0;
  for (auto it = entries_.begin(); it != entries_.end();) {
    std::unique_lock<std::mutex> loading(it->second->loading, std::try_to_lock);
    if (loading.owns_lock() && it->second.use_count() == 1 && (!it->second->loaded || it->second->users() == 1)) {
      freed += it->second->bytes();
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
