#include "accel/tet/tet_accel.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>

#include <tbb/combinable.h>
#include <tbb/parallel_for.h>
#include <tbb/task_group.h>

#include "util/error.h"

namespace rs {
namespace {

using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// Nodes of the subtree over n tets: leaves hold at most two tets (thesis 4.5.1.2), inner
// nodes split at the median, so the shape depends on n alone and every subtree's place in
// the array is known before it is built (subtrees build in parallel).
struct ShapeCounts {
  std::map<size_t, size_t> memo;
  size_t nodes(size_t n) {
    if (n <= 2) return 1;
    auto it = memo.find(n);
    if (it != memo.end()) return it->second;
    const size_t r = 1 + nodes(n / 2) + nodes(n - n / 2);
    memo[n] = r;
    return r;
  }
};

struct TetBox {
  Vec3f lo, hi;
};

struct Builder {
  std::vector<SkdNode, AlignedAllocator<SkdNode, 32>>& nodes;
  std::vector<uint32_t>& order;  // original tet ids, permuted into leaf order
  const std::vector<TetBox>& boxes;
  const std::vector<Vec3f>& centroids;
  const std::vector<float>& tetMin;
  const std::vector<float>& tetMax;
  std::map<size_t, size_t> counts;  // read-only copy of the shape counts
  std::vector<float> nodeMin, nodeMax;  // per node, for the codes of the parent
  std::atomic<size_t> leaves{0}, maxLeaf{0}, maxDepth{0};

  size_t subtreeNodes(size_t n) const { return n <= 2 ? 1 : counts.at(n); }

  static void atomicMax(std::atomic<size_t>& a, size_t v) {
    size_t cur = a.load();
    while (v > cur && !a.compare_exchange_weak(cur, v)) {
    }
  }

  // Builds the subtree of tets [b, e) at node index `node` whose children pairs start at
  // `pairs`; box: the node's implicit box (ancestors' planes).
  void build(size_t b, size_t e, size_t node, size_t pairs, TetBox box, size_t depth) {
    const size_t n = e - b;
    Vec3f clo(kInfF), chi(-kInfF);
    for (size_t i = b; i < e; ++i) {
      clo = glm::min(clo, centroids[order[i]]);
      chi = glm::max(chi, centroids[order[i]]);
    }
    const Vec3f extent = chi - clo;
    if (n <= 2) {
      makeLeaf(b, e, node, box, depth);
      return;
    }
    int axis = extent.x >= extent.y ? (extent.x >= extent.z ? 0 : 2) : (extent.y >= extent.z ? 1 : 2);
    const size_t mid = b + n / 2;
    std::nth_element(order.begin() + int64_t(b), order.begin() + int64_t(mid), order.begin() + int64_t(e),
                     [&](uint32_t x, uint32_t y) {
                       const float cx = centroids[x][axis], cy = centroids[y][axis];
                       return cx != cy ? cx < cy : x < y;  // ties by id: deterministic
                     });
    float leftHi = -kInfF, rightLo = kInfF;
    for (size_t i = b; i < mid; ++i) leftHi = std::max(leftHi, boxes[order[i]].hi[axis]);
    for (size_t i = mid; i < e; ++i) rightLo = std::min(rightLo, boxes[order[i]].lo[axis]);
    SkdNode& nd = nodes[node];
    nd.info = uint32_t(axis) | skd::kImportant;
    nd.offset = uint32_t(pairs);
    nd.plane[0] = leftHi;
    nd.plane[1] = rightLo;
    TetBox lbox = box, rbox = box;
    lbox.hi[axis] = std::min(lbox.hi[axis], leftHi);
    rbox.lo[axis] = std::max(rbox.lo[axis], rightLo);
    const size_t leftBelow = subtreeNodes(n / 2) - 1;
    const size_t lpairs = pairs + 2, rpairs = pairs + 2 + leftBelow;
    if (n > 50000) {
      tbb::task_group g;
      g.run([&] { build(b, mid, pairs, lpairs, lbox, depth + 1); });
      build(mid, e, pairs + 1, rpairs, rbox, depth + 1);
      g.wait();
    } else {
      build(b, mid, pairs, lpairs, lbox, depth + 1);
      build(mid, e, pairs + 1, rpairs, rbox, depth + 1);
    }
    nodeMin[node] = std::fmin(nodeMin[pairs], nodeMin[pairs + 1]);
    nodeMax[node] = std::fmax(nodeMax[pairs], nodeMax[pairs + 1]);
  }

  void makeLeaf(size_t b, size_t e, size_t node, const TetBox& box, size_t depth) {
    TetBox tight{Vec3f(kInfF), Vec3f(-kInfF)};
    float lo = kInfF, hi = -kInfF;
    for (size_t i = b; i < e; ++i) {
      tight.lo = glm::min(tight.lo, boxes[order[i]].lo);
      tight.hi = glm::max(tight.hi, boxes[order[i]].hi);
      lo = std::fmin(lo, tetMin[order[i]]);
      hi = std::fmax(hi, tetMax[order[i]]);
    }
    nodeMin[node] = lo;
    nodeMax[node] = hi;
    SkdNode& nd = nodes[node];
    nd.offset = uint32_t(b);
    nd.info = skd::kLeaf | skd::kImportant | skd::kAllImportant | (uint32_t(e - b) << skd::kCountShift);
    // Leaf box minimization (thesis 4.5.1.2): the two faces where the implicit box and
    // the tets' box differ most become clip planes.
    struct Gap {
      float gap;
      int axis, side;
    };
    Gap gaps[6];
    for (int a = 0; a < 3; ++a) {
      gaps[2 * a] = {tight.lo[a] - box.lo[a], a, 1};      // keep >= tight.lo
      gaps[2 * a + 1] = {box.hi[a] - tight.hi[a], a, 0};  // keep <= tight.hi
    }
    std::sort(std::begin(gaps), std::end(gaps), [](const Gap& x, const Gap& y) { return x.gap > y.gap; });
    for (int k = 0; k < 2; ++k) {
      const Gap& g = gaps[k];
      nd.info |= uint32_t(g.axis) << (4 + 3 * k) | uint32_t(g.side) << (6 + 3 * k);
      nd.plane[k] = g.side ? tight.lo[g.axis] : tight.hi[g.axis];
    }
    ++leaves;
    atomicMax(maxLeaf, e - b);
    atomicMax(maxDepth, depth);
  }
};

}  // namespace

TetAccel TetAccel::build(const TetMesh& mesh, const MeshField& field, const Vec3d& origin) {
  const auto start = Clock::now();
  const size_t n = mesh.tets.size();
  if (n == 0) throw errorf("mesh '", mesh.source, "' has no tetrahedra");
  if (n >= kMaxTets) throw errorf("mesh '", mesh.source, "': more than 2^29 tets are not supported");
  TetAccel acc;
  acc.origin_ = origin;
  std::vector<TetBox> boxes(n);
  std::vector<Vec3f> centroids(n);
  std::vector<float> tetMin(n), tetMax(n);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, n), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t t = r.begin(); t != r.end(); ++t) {
      TetBox b{Vec3f(kInfF), Vec3f(-kInfF)};
      Vec3d c(0.0);
      float lo = kInfF, hi = -kInfF;
      bool finite = true;
      for (int32_t v : mesh.tets[t]) {
        const Vec3f p(mesh.points[size_t(v)] - origin);
        b.lo = glm::min(b.lo, p);
        b.hi = glm::max(b.hi, p);
        c += mesh.points[size_t(v)] - origin;
        lo = std::fmin(lo, field.values[size_t(v)]);
        hi = std::fmax(hi, field.values[size_t(v)]);
        finite = finite && std::isfinite(field.values[size_t(v)]);
      }
      boxes[t] = b;
      centroids[t] = Vec3f(0.25 * c);
      // A tet with a non-finite vertex value is empty (see writeRecords): no range, so that
      // an Inf does not make the root's range, and with it every 13-bit code, infinite.
      tetMin[t] = finite ? lo : kInfF;
      tetMax[t] = finite ? hi : -kInfF;
    }
  });
  acc.lo_ = Vec3f(kInfF);
  acc.hi_ = Vec3f(-kInfF);
  for (const TetBox& b : boxes) {
    acc.lo_ = glm::min(acc.lo_, b.lo);
    acc.hi_ = glm::max(acc.hi_, b.hi);
  }

  ShapeCounts shape;
  const size_t total = shape.nodes(n);
  acc.nodes_.assign(total + 1, SkdNode{0, 0, {0.0f, 0.0f}});
  std::vector<uint32_t> order(n);
  for (size_t t = 0; t < n; ++t) order[t] = uint32_t(t);
  Builder builder{acc.nodes_, order, boxes, centroids, tetMin, tetMax, shape.memo, {}, {}};
  builder.nodeMin.assign(acc.nodes_.size(), kInfF);
  builder.nodeMax.assign(acc.nodes_.size(), -kInfF);
  builder.build(0, n, 0, 2, TetBox{acc.lo_, acc.hi_}, 0);

  // Min/max codes (thesis 4.5.1.3): each inner node stores the child ranges that differ
  // from its own, as 13-bit codes over the root's range, rounded outwards.
  acc.rootMin_ = builder.nodeMin[0];
  acc.rootMax_ = builder.nodeMax[0];
  if (!(acc.rootMin_ <= acc.rootMax_)) acc.rootMin_ = acc.rootMax_ = 0.0f;  // no finite value
  const float range = acc.rootMax_ - acc.rootMin_;
  acc.codeStep_ = range / float(skd::kCodeMax);
  // Float rounding of decode() is far below a code step; the slack covers it.
  acc.codeSlack_ = std::max({acc.codeStep_ * 1e-3f, 1e-6f * (std::abs(acc.rootMin_) + std::abs(acc.rootMax_)), 1e-30f});
  auto code = [&](float v, bool up) -> uint32_t {
    if (!(range > 0.0f) || !std::isfinite(v)) return up ? skd::kCodeMax : 0u;
    const double x = (double(v) - acc.rootMin_) / double(acc.codeStep_);
    const double q = up ? std::ceil(x) : std::floor(x);
    return uint32_t(std::clamp(q, 0.0, double(skd::kCodeMax)));
  };
  for (size_t i = 0; i < acc.nodes_.size(); ++i) {
    SkdNode& nd = acc.nodes_[i];
    if (i == 1 || skd::kind(nd.info) == skd::kLeaf) continue;
    const size_t l = nd.offset, r = nd.offset + 1;
    const uint32_t minChild = builder.nodeMin[l] <= builder.nodeMin[r] ? 0u : 1u;  // shares the min
    const uint32_t maxChild = builder.nodeMax[l] >= builder.nodeMax[r] ? 0u : 1u;
    const float otherMin = builder.nodeMin[minChild ? l : r], otherMax = builder.nodeMax[maxChild ? l : r];
    nd.info |= minChild << 4 | maxChild << 5 | code(otherMin, false) << 6 | code(otherMax, true) << 19;
  }

  acc.ids_.resize(n);
  for (size_t i = 0; i < n; ++i) acc.ids_[i] = order[i] | skd::kIdImportant;
  acc.stats_.nodes = total;
  acc.stats_.leaves = builder.leaves;
  acc.stats_.maxLeafTets = builder.maxLeaf;
  acc.stats_.maxDepth = builder.maxDepth;
  acc.stats_.buildSeconds = secondsSince(start);

  const auto recStart = Clock::now();
  acc.writeRecords(mesh, &field, mesh.points);
  acc.stats_.recordsSeconds = secondsSince(recStart);
  double edges = 0.0;
  const size_t sample = std::min<size_t>(n, 4096);
  for (size_t k = 0; k < sample; ++k) {
    const auto& t = mesh.tets[k * n / sample];
    edges += glm::length(mesh.points[size_t(t[0])] - mesh.points[size_t(t[1])]) +
             glm::length(mesh.points[size_t(t[2])] - mesh.points[size_t(t[3])]);
  }
  acc.meanEdge_ = edges / double(2 * sample);
  return acc;
}

void TetAccel::writeRecords(const TetMesh& mesh, const MeshField* field, const std::vector<Vec3d>& points) {
  const size_t n = ids_.size();
  const bool fresh = !records_;
  if (fresh) records_ = std::make_shared<Records>(n);
  std::vector<int32_t> position;
  if (fresh) {
    position.resize(n);
    for (size_t i = 0; i < n; ++i) position[ids_[i] & ~skd::kIdImportant] = int32_t(i);
  }
  std::atomic<size_t> degenerate{0}, inverted{0};
  tbb::combinable<float> maxNorm1([] { return 0.0f; });
  tbb::parallel_for(tbb::blocked_range<size_t>(0, n), [&](const tbb::blocked_range<size_t>& range) {
    float& localMax = maxNorm1.local();
    for (size_t i = range.begin(); i != range.end(); ++i) {
      const uint32_t orig = ids_[i] & ~skd::kIdImportant;
      const auto& tv = mesh.tets[orig];
      TetRecord& rec = (*records_)[i];
      Vec3d v[4];
      for (int k = 0; k < 4; ++k) v[k] = points[size_t(tv[size_t(k)])] - origin_;
      const double vol6 = glm::dot(glm::cross(v[1] - v[0], v[2] - v[0]), v[3] - v[0]);
      // A tet is flat when its float planes cannot hold it: b_i = n_i . p + c_i with |n_i|
      // = 1 / height_i carries an error of about 6e-8 |p| / height_i, so heights below
      // 2^-17 of the vertices' distance from the origin (b errors above ~1 %) count as
      // zero. Flat tets are never hit (all b_i = -1); rays step over them (volume modes:
      // a re-entry search), losing at most their thickness.
      double reach = 0.0, maxCross = 0.0;
      for (int k = 0; k < 4; ++k) reach = std::max(reach, glm::length(v[k]));
      for (int f = 0; f < 4; ++f) {
        const Vec3d& a = v[(f + 1) % 4];
        maxCross = std::max(maxCross, glm::length(glm::cross(v[(f + 2) % 4] - a, v[(f + 3) % 4] - a)));
      }
      for (int k = 1; k < 4; ++k) reach = std::max(reach, glm::length(v[k] - v[0]));
      const double minHeight = maxCross > 0.0 ? std::abs(vol6) / maxCross : 0.0;
      const bool thin = !(minHeight > 0x1p-17 * reach) || !std::isfinite(vol6);
      if (thin) ++degenerate;
      // A tet with a NaN or +-Inf vertex value is empty, like a grid cell with a non-finite
      // corner: its record is made flat, so no mode draws or integrates it and volume rays
      // step over it to the tets behind (hard case: non-finite fields; they were drawn and
      // integrated as NaN). The reference skips such tets (reference_tets.cpp).
      bool finite = true;
      for (int k = 0; k < 4; ++k)
        finite = finite && std::isfinite(field ? field->values[size_t(tv[size_t(k)])] : rec.s[k]);
      const bool flat = thin || !finite;
      if (vol6 < 0.0) ++inverted;
      for (int f = 0; f < 4; ++f) {
        const Vec3d& a = v[(f + 1) % 4];
        const Vec3d cr = glm::cross(v[(f + 2) % 4] - a, v[(f + 3) % 4] - a);
        const double h = glm::dot(cr, v[f] - a);  // signed: inverted tets need no reordering
        const Vec3d nrm = flat ? Vec3d(0.0) : cr / h;
        rec.nx[f] = float(nrm.x);
        rec.ny[f] = float(nrm.y);
        rec.nz[f] = float(nrm.z);
        rec.c[f] = flat ? -1.0f : float(-glm::dot(nrm, a));
        localMax = std::max(localMax, std::abs(rec.nx[f]) + std::abs(rec.ny[f]) + std::abs(rec.nz[f]));
        if (fresh) {
          const int32_t nb = mesh.neighbors.empty() ? -1 : mesh.neighbors[orig][size_t(f)];
          int back = 0;
          if (nb >= 0)
            for (int k = 0; k < 4; ++k)
              if (mesh.neighbors[size_t(nb)][size_t(k)] == int32_t(orig)) back = k;
          rec.neighbor[f] = nb < 0 ? -1 : (position[size_t(nb)] | back << kNeighborFaceShift);
        }
        if (field) rec.s[f] = field->values[size_t(tv[size_t(f)])];
      }
    }
  });
  stats_.degenerate = degenerate;
  stats_.inverted = inverted;
  maxFaceNorm1_ = maxNorm1.combine([](float a, float b) { return std::max(a, b); });
}

uint32_t TetAccel::refreshImportance(uint32_t node) {
  SkdNode& nd = nodes_[node];
  bool any = false;
  if (skd::kind(nd.info) == skd::kLeaf) {
    bool all = true;
    for (uint32_t i = nd.offset; i < nd.offset + skd::count(nd.info); ++i) {
      const bool on = (ids_[i] & skd::kIdImportant) != 0;
      any |= on;
      all &= on;
    }
    nd.info = (nd.info & ~(skd::kImportant | skd::kAllImportant)) | (any ? skd::kImportant : 0u) |
              (all ? skd::kAllImportant : 0u);
  } else {
    const bool l = refreshImportance(nd.offset) != 0, r = refreshImportance(nd.offset + 1) != 0;
    any = l || r;
    nd.info = (nd.info & ~skd::kImportant) | (any ? skd::kImportant : 0u);
  }
  return any ? 1u : 0u;
}

void TetAccel::refit(const TetMesh& mesh, const std::vector<Vec3d>& points) {
  // Bottom-up in reverse array order: children pairs always follow their parent.
  std::vector<TetBox> box(nodes_.size(), TetBox{Vec3f(kInfF), Vec3f(-kInfF)});
  for (size_t i = nodes_.size(); i-- > 0;) {
    if (i == 1) continue;
    SkdNode& nd = nodes_[i];
    if (skd::kind(nd.info) == skd::kLeaf) {
      TetBox b{Vec3f(kInfF), Vec3f(-kInfF)};
      for (uint32_t k = nd.offset; k < nd.offset + skd::count(nd.info); ++k)
        for (int32_t v : mesh.tets[ids_[k] & ~skd::kIdImportant]) {
          const Vec3f p(points[size_t(v)] - origin_);
          b.lo = glm::min(b.lo, p);
          b.hi = glm::max(b.hi, p);
        }
      box[i] = b;
      for (int k = 0; k < 2; ++k) {
        const int axis = int((nd.info >> (4 + 3 * k)) & 3u), side = int((nd.info >> (6 + 3 * k)) & 1u);
        nd.plane[k] = side ? b.lo[axis] : b.hi[axis];
      }
    } else {
      const int axis = int(skd::kind(nd.info));
      const TetBox& l = box[nd.offset];
      const TetBox& r = box[nd.offset + 1];
      nd.plane[0] = l.hi[axis];
      nd.plane[1] = r.lo[axis];
      box[i] = TetBox{glm::min(l.lo, r.lo), glm::max(l.hi, r.hi)};
    }
  }
  lo_ = box[0].lo;
  hi_ = box[0].hi;
}

double TetAccel::deform(const TetMesh& mesh, const std::vector<Vec3d>& points) {
  const auto start = Clock::now();
  if (points.size() != mesh.points.size())
    throw errorf("deform: ", points.size(), " points for a mesh of ", mesh.points.size());
  writeRecords(mesh, nullptr, points);  // planes only: scalars and neighbours stay
  refit(mesh, points);
  return secondsSince(start);
}

uint64_t TetAccel::ownBytes() const { return nodes_.size() * sizeof(SkdNode) + ids_.size() * sizeof(uint32_t); }

uint64_t TetAccel::bytes() const { return ownBytes() + (records_ ? records_->size() * sizeof(TetRecord) : 0); }

}  // namespace rs
