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

#include <cstdint>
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

// The tree of a field step: mapped from volume.treeDir when stored there, else built (and
// then stored when the volume has a tree folder that can be written). `loaded` tells which.
template <typename Tree>
Tree storedOrBuiltTree(const Volume& volume, const FieldData& field, bool* loaded = nullptr) {
  using Key = typename Tree::Key;
  if (loaded) *loaded = false;
  if (volume.treeDir.empty()) return Tree(volume, field);
  const uint64_t fp = fieldFingerprint(field);
  const std::string path = treeFilePath(volume.treeDir, Tree::kName, field.type(), fp);
  if (auto f = loadTreeFile(path, Tree::kName, sizeof(Key), fp, cellDims(volume))) {
    if (loaded) *loaded = true;
    return Tree(StoredTree<Key>{f->cells, f->padded,
                                PodBuffer<Key>::borrowed(static_cast<const Key*>(f->keys), size_t(f->keyCount), f->owner)});
  }
  Tree tree(volume, field);
  try {
    const StoredTreeView<Key> v = tree.stored();
    saveTreeFile(path, Tree::kName, sizeof(Key), fp, v.cells, v.padded, v.keys, v.count);
  } catch (const Error&) {
    // a read-only folder: the tree still serves this process
  }
  return tree;
}

}  // namespace rs
