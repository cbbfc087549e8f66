#include "accel/accel_cache.h"

namespace rs {

std::vector<AccelInfo> AccelCache::entries() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<AccelInfo> out;
  for (const auto& [key, e] : entries_)
    if (e->tree && !e->volume.expired()) out.push_back(e->info);
  return out;
}

void AccelCache::purgeExpired() {
  std::lock_guard<std::mutex> lock(mutex_);
  for (auto it = entries_.begin(); it != entries_.end();) {
    if (it->second->tree && it->second->volume.expired()) it = entries_.erase(it);
    else ++it;
  }
}

uint64_t AccelCache::bytes() const {
  uint64_t total = 0;
  for (const AccelInfo& i : entries()) total += i.bytes;
  return total;
}

}  // namespace rs
