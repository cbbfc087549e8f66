// Acceleration structures built once per (volume, field, time step, variant) and shared by
// every renderer that needs them ("built lazily, once per data set and variant").
//
// Thread contract: get() may be called from any thread; concurrent requests for the same
// structure wait for one build; a failed build is not cached.
#pragma once

#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <tuple>
#include <typeindex>
#include <vector>

#include "data/volume.h"

namespace rs {

struct AccelInfo {
  std::string name;     // "max-opt uint8 ch2better.nii.gz field intensity step 0"
  double buildSeconds = 0.0;
  uint64_t bytes = 0;
};

class AccelCache {
 public:
  // make() builds the tree; tree.bytes() reports its memory.
  template <typename Tree, typename Make>
  std::shared_ptr<const Tree> get(const std::shared_ptr<const Volume>& volume, const FieldData& field, int variant,
                                  const std::string& name, Make&& make) {
    return get<Tree>(std::shared_ptr<const void>(volume), field.data(), variant, name, std::forward<Make>(make));
  }

  // Any owner (a volume, a tet mesh): the structure lives while the owner does. fieldKey
  // tells structures of one owner apart (a field's storage, or null).
  template <typename Tree, typename Make>
  std::shared_ptr<const Tree> get(const std::shared_ptr<const void>& volume, const void* fieldKey, int variant,
                                  const std::string& name, Make&& make) {
    const Key key{volume.get(), fieldKey, std::type_index(typeid(Tree)), variant};
    std::shared_ptr<Entry> entry;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      auto& slot = entries_[key];
      // A dead volume's address may be reused: its trees are stale.
      if (!slot || slot->volume.expired()) slot = std::make_shared<Entry>();
      entry = slot;
    }
    // One build per entry (others wait on `building`); the entry's fields are written
    // holding both locks, so readers hold either (entries(), purgeExpired(): mutex_).
    std::lock_guard<std::mutex> lock(entry->building);
    if (!entry->tree) {
      const auto start = std::chrono::steady_clock::now();
      auto tree = std::make_shared<const Tree>(make());
      const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      std::lock_guard<std::mutex> fields(mutex_);
      entry->info.buildSeconds = seconds;
      entry->info.bytes = tree->bytes();
      entry->info.name = name;
      entry->volume = volume;
      entry->tree = tree;
    }
    return std::static_pointer_cast<const Tree>(entry->tree);
  }

  std::vector<AccelInfo> entries() const;
  uint64_t bytes() const;
  // Frees the trees of volumes that no longer exist.
  void purgeExpired();

 private:
  using Key = std::tuple<const void*, const void*, std::type_index, int>;
  struct Entry {
    std::mutex building;
    std::weak_ptr<const void> volume;  // the owner
    std::shared_ptr<const void> tree;
    AccelInfo info;
  };
  mutable std::mutex mutex_;
  std::map<Key, std::shared_ptr<Entry>> entries_;
};

}  // namespace rs
