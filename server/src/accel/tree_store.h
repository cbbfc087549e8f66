// Key trees stored in files beside a converted volume (`raystream convert IN OUT.json`), so
// that a restart, or a second server on the same files, maps them instead of building them
// again. A volume names its tree folder in Volume::treeDir (the raw sidecar's "trees" key).
//
// A stored tree is one file per (tree kind, key type, field step): a 4 KiB header (magic,
// version, kind, cell counts, key count, the field's fingerprint) and the keys, memory-mapped
// read-only (pages are read on first touch; the kernel may drop them again). The file is
// named by the field's fingerprint, so a changed field never meets an old tree: a file whose
// header does not match is ignored (and replaced when the folder is writable).
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <optional>
#include <string>

#include "accel/grid/grid_trees.h"
#include "data/volume.h"
#include "util/error.h"

namespace rs {

// A hash of a field step's count, type and 256 windows of 4 KiB spread over its bytes (the
// whole field when smaller): cheap on huge mapped fields, and different for any other data
// set in practice.
uint64_t fieldFingerprint(const FieldData& field);

struct TreeFile {
  std::array<int32_t, 3> cells{}, padded{};
  uint64_t keyCount = 0;
  const void* keys = nullptr;
  std::shared_ptr<const void> owner;  // the mapping
};

std::string treeFilePath(const std::string& dir, const char* kind, ScalarType type, uint64_t fingerprint);
// The mapped tree, or nullopt when the file is absent or does not match (why says what).
std::optional<TreeFile> loadTreeFile(const std::string& path, const char* kind, uint32_t keyBytes, uint64_t fingerprint,
                                     const std::array<int32_t, 3>& cells, std::string* why = nullptr);
// Writes the file (a temporary, then renamed). Throws rs::Error naming the file.
void saveTreeFile(const std::string& path, const char* kind, uint32_t keyBytes, uint64_t fingerprint,
                  const std::array<int32_t, 3>& cells, const std::array<int32_t, 3>& padded, const void* keys,
                  uint64_t keyCount);

// What the tree builds of one thread report while they run (a session sends it as progress
// messages, net/session.cpp): set for the calling thread with BuildProgressScope; every
// storedOrBuiltTree on that thread counts its trees and hands the cell counter to its build.
struct BuildProgress {
  std::atomic<uint64_t> doneCells{0}, totalCells{0};
  std::atomic<int> built{0}, mapped{0};
  std::atomic<int64_t> startNs{0};  // of the build running, steady clock
  std::mutex mutex;
  std::string name;  // of the build running
};
// The calling thread's reporter (null: none). Defined in tree_store.cpp, not inline: the kernel
// objects built per ISA may not define globals (server/cmake/isa_object.cmake).
BuildProgress*& currentBuildProgress();
class BuildProgressScope {
 public:
  explicit BuildProgressScope(BuildProgress* p) : old_(currentBuildProgress()) { currentBuildProgress() = p; }
  ~BuildProgressScope() { currentBuildProgress() = old_; }
  BuildProgressScope(const BuildProgressScope&) = delete;
  BuildProgressScope& operator=(const BuildProgressScope&) = delete;

 private:
  BuildProgress* old_;
};

template <typename Tree>
Tree buildTreeReporting(const Volume& volume, const FieldData& field) {
  BuildProgress* p = currentBuildProgress();
  if (!p) return Tree(volume, field);
  {
    std::lock_guard<std::mutex> lock(p->mutex);
    p->name = std::string(Tree::kName) + " tree of " + std::to_string(volume.cellCount()) + " cells";
  }
  p->doneCells = 0;
  p->totalCells = uint64_t(volume.cellCount());
  p->startNs = std::chrono::steady_clock::now().time_since_epoch().count();
  TreeBuildOptions options;
  options.doneCells = &p->doneCells;
  Tree t(volume, field, options);
  p->totalCells = 0;
  ++p->built;
  return t;
}

// The tree of a field step: mapped from volume.treeDir when stored there, else built (and
// then stored when the volume has a tree folder that can be written). `loaded` tells which.
template <typename Tree>
Tree storedOrBuiltTree(const Volume& volume, const FieldData& field, bool* loaded = nullptr) {
  using Key = typename Tree::Key;
  if (loaded) *loaded = false;
  if (volume.treeDir.empty()) return buildTreeReporting<Tree>(volume, field);
  const uint64_t fp = fieldFingerprint(field);
  const std::string path = treeFilePath(volume.treeDir, Tree::kName, field.type(), fp);
  if (auto f = loadTreeFile(path, Tree::kName, sizeof(Key), fp, cellDims(volume))) {
    if (loaded) *loaded = true;
    if (BuildProgress* p = currentBuildProgress()) ++p->mapped;
    return Tree(StoredTree<Key>{f->cells, f->padded,
                                PodBuffer<Key>::borrowed(static_cast<const Key*>(f->keys), size_t(f->keyCount), f->owner)});
  }
  Tree tree = buildTreeReporting<Tree>(volume, field);
  try {
    const StoredTreeView<Key> v = tree.stored();
    saveTreeFile(path, Tree::kName, sizeof(Key), fp, v.cells, v.padded, v.keys, v.count);
  } catch (const Error&) {
    // a read-only folder: the tree still serves this process
  }
  return tree;
}

}  // namespace rs
