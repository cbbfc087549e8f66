// The acceleration data of the SIMD tetrahedral-mesh ray tracer (thesis ch. 4):
//
//   - a min/max skd-tree (4.5.1): two split planes per inner node, each tet referenced
//     once, importance bits per tet id and node, an all-important bit per leaf, leaf
//     boxes tightened by two clip planes, 13-bit min/max per inner node decoded with two
//     assignment bits, 16-byte nodes in 32-byte pairs in one aligned array;
//   - tets reordered by the tree (4.5.2): a leaf's tets are contiguous;
//   - 96-byte tet records (4.6.2): the four barycentric planes, neighbour ids, vertex
//     scalars, one aligned 32-byte block per record start.
//
// Everything is in the mesh's local float frame (world minus the bounds' low corner).
// Built once per (mesh, field); immutable afterwards except through deform(), which the
// owner calls while no renderer uses it.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "data/tet_mesh.h"
#include "math/types.h"
#include "util/aligned.h"

namespace rs {

// Barycentric coordinate of vertex i at local point p: b_i = n_i . p + c_i (1 at vertex
// i, 0 on the opposite face i). Scaled planes (thesis 4.6.1): a ray's b_i is linear in t.
struct alignas(32) TetRecord {
  float nx[4], ny[4], nz[4];
  float c[4];
  // The tet across face i: its reordered id | (the face of it we enter by) << 29; -1: the
  // mesh boundary. The entry face saves searching it at every step of the incremental
  // traversal (thesis 4.5.4); the importance of a tet is in ids() (see setImportance).
  int32_t neighbor[4];
  float s[4];           // the field at vertices 0..3
};
static_assert(sizeof(TetRecord) == 96, "tet records are 96 bytes (thesis 4.6.2)");

// 16 bytes; children of an inner node are the pair nodes[offset], nodes[offset + 1].
struct SkdNode {
  uint32_t info;
  uint32_t offset;  // inner: index of the children pair; leaf: first tet (reordered)
  float plane[2];   // inner: left child's max, right child's min along the axis;
                    // leaf: the two clip planes
};
static_assert(sizeof(SkdNode) == 16, "skd-tree nodes are 16 bytes (thesis 4.5.1.4)");

// info bits (thesis Fig. 4.4):
//   0-1  kind: 0, 1, 2 inner node split along x, y, z; 3 leaf
//   2    important (the subtree holds a tet of interest)
// leaf:
//   3    all important (every tet of the leaf is)
//   4-5  clip plane 0 axis, 6 its side (0: keep <= plane, 1: keep >= plane)
//   7-8  clip plane 1 axis, 9 its side
//   10-31 tet count
// inner:
//   4    the child that shares the node's min (0 left, 1 right); the other's is dmin
//   5    the child that shares the node's max; the other's is dmax
//   6-18 dmin, 19-31 dmax: 13-bit codes over the root's [min, max]
inline constexpr int kNeighborFaceShift = 29;
inline constexpr int32_t kNeighborIdMask = (1 << kNeighborFaceShift) - 1;
inline constexpr size_t kMaxTets = size_t(1) << kNeighborFaceShift;

namespace skd {
inline constexpr uint32_t kLeaf = 3;
inline constexpr uint32_t kImportant = 1u << 2;
inline constexpr uint32_t kAllImportant = 1u << 3;
inline constexpr int kCountShift = 10;
inline constexpr uint32_t kMaxLeafCount = (1u << 22) - 1;
inline constexpr int kCodeBits = 13;
inline constexpr uint32_t kCodeMax = (1u << kCodeBits) - 1;
inline constexpr uint32_t kIdImportant = 1u << 31;  // in ids[]: the tet is of interest
inline uint32_t kind(uint32_t info) { return info & 3u; }
inline uint32_t count(uint32_t info) { return info >> kCountShift; }
}  // namespace skd

struct TetAccelStats {
  size_t nodes = 0, leaves = 0, maxDepth = 0, maxLeafTets = 0, degenerate = 0, inverted = 0;
  double buildSeconds = 0.0, recordsSeconds = 0.0;
};

class TetAccel {
 public:
  static constexpr const char* kName = "skd-tree";

  // origin: the local frame's origin (world coordinates).
  static TetAccel build(const TetMesh& mesh, const MeshField& field, const Vec3d& origin);

  // Deformation (thesis 4.8.2.1): new vertex positions (same topology) update the
  // records and refit the tree's planes, leaf clip planes and boxes bottom-up, O(n),
  // without a rebuild. Returns the seconds it took.
  double deform(const TetMesh& mesh, const std::vector<Vec3d>& points);

  // Region-of-interest toggling (importance bits, thesis 4.5.1.1), O(n): tet t (original
  // id) is of interest when on(t). The tree's node bits follow. Call it on a copy to keep
  // the shared structure intact (copies share the records).
  template <typename On>
  void setImportance(On&& on) {
    for (uint32_t& id : ids_) id = on(id & ~skd::kIdImportant) ? (id | skd::kIdImportant) : (id & ~skd::kIdImportant);
    refreshImportance(0);
  }

  const SkdNode* nodeData() const { return nodes_.data(); }
  const TetRecord* records() const { return records_->data(); }
  const uint32_t* ids() const { return ids_.data(); }
  size_t tetCount() const { return ids_.size(); }
  Vec3d origin() const { return origin_; }
  // Local-frame bounds of the mesh (the root's box).
  const Vec3f& lo() const { return lo_; }
  const Vec3f& hi() const { return hi_; }
  float rootMin() const { return rootMin_; }
  float rootMax() const { return rootMax_; }
  // Decoded 13-bit min/max codes: conservative (rounded outwards).
  float decodeMin(uint32_t code) const { return rootMin_ + float(code) * codeStep_ - codeSlack_; }
  float decodeMax(uint32_t code) const { return rootMin_ + float(code) * codeStep_ + codeSlack_; }
  // Children's [min, max] from the node's own and its info bits.
  void childRanges(uint32_t info, float lo, float hi, float childLo[2], float childHi[2]) const {
    const uint32_t a = (info >> 4) & 1u, b = (info >> 5) & 1u;
    childLo[a] = lo;
    childLo[1 - a] = decodeMin((info >> 6) & skd::kCodeMax);
    childHi[b] = hi;
    childHi[1 - b] = decodeMax((info >> 19) & skd::kCodeMax);
  }
  const TetAccelStats& stats() const { return stats_; }
  uint64_t bytes() const;
  uint64_t ownBytes() const;  // nodes and ids only (what a copy adds)
  // Mean edge length of the tets (world units): the scale of "a tet's size".
  double meanEdge() const { return meanEdge_; }
  // The largest |nx| + |ny| + |nz| of the records' face planes: |n . d| <= it |d|_1 for
  // every face (kernels screen for faces parallel to a ray with it).
  float maxFaceNorm1() const { return maxFaceNorm1_; }

 private:
  void writeRecords(const TetMesh& mesh, const MeshField* field, const std::vector<Vec3d>& points);
  uint32_t refreshImportance(uint32_t node);
  void refit(const TetMesh& mesh, const std::vector<Vec3d>& points);

  Vec3d origin_{0.0};
  Vec3f lo_{0.0f}, hi_{0.0f};
  float rootMin_ = 0.0f, rootMax_ = 0.0f, codeStep_ = 0.0f, codeSlack_ = 0.0f;
  double meanEdge_ = 0.0;
  float maxFaceNorm1_ = 0.0f;
  // nodes_[0] the root, nodes_[1] unused, so that every children pair is 32-byte aligned.
  std::vector<SkdNode, AlignedAllocator<SkdNode, 32>> nodes_;
  std::vector<uint32_t> ids_;  // by reordered position: original tet id | kIdImportant
  // Shared by copies (a renderer with its own importance bits copies nodes and ids only).
  using Records = std::vector<TetRecord, AlignedAllocator<TetRecord, 32>>;
  std::shared_ptr<Records> records_;
  TetAccelStats stats_;
};

}  // namespace rs
