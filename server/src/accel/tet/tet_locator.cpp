#include "accel/tet/tet_locator.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace rs {

bool tetBarycentric(const Vec3d& a, const Vec3d& b, const Vec3d& c, const Vec3d& d, const Vec3d& p,
                    std::array<double, 4>& bary) {
  // Volumes of the tets with p in place of each vertex, over the whole.
  const auto vol = [](const Vec3d& q0, const Vec3d& q1, const Vec3d& q2, const Vec3d& q3) {
    return glm::dot(q1 - q0, glm::cross(q2 - q0, q3 - q0));
  };
  const double v = vol(a, b, c, d);
  const double scale = glm::length(b - a) * glm::length(c - a) * glm::length(d - a);
  if (!(std::abs(v) > 1e-14 * scale)) return false;
  bary[0] = vol(p, b, c, d) / v;
  bary[1] = vol(a, p, c, d) / v;
  bary[2] = vol(a, b, p, d) / v;
  bary[3] = 1.0 - bary[0] - bary[1] - bary[2];
  return true;
}

TetLocator TetLocator::build(std::shared_ptr<const TetMesh> mesh) {
  TetLocator l;
  l.mesh_ = std::move(mesh);
  const TetMesh& m = *l.mesh_;
  l.bounds_ = m.bounds();
  const Vec3d size = glm::max(l.bounds_.hi - l.bounds_.lo, Vec3d(1e-300));
  // About two tets per bin, the bins as cubic as the box allows.
  const double target = std::max(1.0, double(m.tetCount()) / 2.0);
  const double cell = std::cbrt(size.x * size.y * size.z / target);
  for (int a = 0; a < 3; ++a) {
    l.bins_[a] = std::clamp(int(std::ceil(size[a] / std::max(cell, 1e-300))), 1, 1024);
    l.invBin_[a] = double(l.bins_[a]) / size[a];
  }
  const size_t nb = size_t(l.bins_[0]) * size_t(l.bins_[1]) * size_t(l.bins_[2]);
  // Two passes: counts, then tets (CSR).
  std::vector<uint32_t> count(nb + 1, 0);
  auto range = [&](size_t t, int lo[3], int hi[3]) {
    Box3d b;
    for (int32_t v : m.tets[t]) b.extend(m.points[size_t(v)]);
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::clamp(int(std::floor((b.lo[a] - l.bounds_.lo[a]) * l.invBin_[a])), 0, l.bins_[a] - 1);
      hi[a] = std::clamp(int(std::floor((b.hi[a] - l.bounds_.lo[a]) * l.invBin_[a])), 0, l.bins_[a] - 1);
    }
  };
  auto index = [&](int i, int j, int k) { return size_t(i) + size_t(l.bins_[0]) * (size_t(j) + size_t(l.bins_[1]) * size_t(k)); };
  for (int pass = 0; pass < 2; ++pass) {
    if (pass == 1) {
      l.start_.assign(nb + 1, 0);
      for (size_t b = 0; b < nb; ++b) l.start_[b + 1] = l.start_[b] + count[b];
      l.tets_.assign(l.start_[nb], -1);
      std::fill(count.begin(), count.end(), 0);
    }
    for (size_t t = 0; t < m.tetCount(); ++t) {
      if (m.signedVolume(t) == 0.0) continue;
      int lo[3], hi[3];
      range(t, lo, hi);
      for (int k = lo[2]; k <= hi[2]; ++k)
        for (int j = lo[1]; j <= hi[1]; ++j)
          for (int i = lo[0]; i <= hi[0]; ++i) {
            const size_t b = index(i, j, k);
            if (pass == 1) l.tets_[l.start_[b] + count[b]] = int32_t(t);
            ++count[b];
          }
    }
  }
  return l;
}

bool TetLocator::binOf(const Vec3d& p, int b[3]) const {
  for (int a = 0; a < 3; ++a) {
    const double pad = kBoundsPad * (bounds_.hi[a] - bounds_.lo[a]);
    if (!(p[a] >= bounds_.lo[a] - pad && p[a] <= bounds_.hi[a] + pad)) return false;
    b[a] = std::clamp(int(std::floor((p[a] - bounds_.lo[a]) * invBin_[a])), 0, bins_[a] - 1);
  }
  return true;
}

bool TetLocator::barycentric(int32_t t, const Vec3d& p, std::array<double, 4>& w) const {
  const TetMesh& m = *mesh_;
  const auto& v = m.tets[size_t(t)];
  return tetBarycentric(m.points[size_t(v[0])], m.points[size_t(v[1])], m.points[size_t(v[2])], m.points[size_t(v[3])],
                        p, w);
}

void TetLocator::clampInside(std::array<double, 4>& w) {
  double sum = 0.0;
  for (double& x : w) sum += (x = std::max(x, 0.0));
  for (double& x : w) x /= sum;
}

bool TetLocator::locate(const Vec3d& p, int32_t& tet, std::array<double, 4>& bary, int32_t hint) const {
  const TetMesh& m = *mesh_;
  // The walk from the hint: inside, done; at the boundary within the slack, the clamped
  // point of that tet; else the bins decide.
  if (hint >= 0 && size_t(hint) < m.tetCount() && m.neighbors.size() == m.tetCount()) {
    int32_t t = hint;
    for (int step = 0; step < kWalk && t >= 0; ++step) {
      std::array<double, 4> w;
      if (!barycentric(t, p, w)) break;
      const int k = int(std::min_element(w.begin(), w.end()) - w.begin());
      if (w[size_t(k)] >= 0.0) {
        tet = t;
        bary = w;
        return true;
      }
      const int32_t next = m.neighbors[size_t(t)][size_t(k)];
      if (next < 0) {
        if (w[size_t(k)] >= -kOutside && std::count_if(w.begin(), w.end(), [](double x) { return x < 0.0; }) == 1) {
          tet = t;
          bary = w;
          clampInside(bary);
          return true;
        }
        break;
      }
      t = next;
    }
  }
  int b[3];
  if (!binOf(p, b)) return false;
  const size_t bin = size_t(b[0]) + size_t(bins_[0]) * (size_t(b[1]) + size_t(bins_[1]) * size_t(b[2]));
  double best = -std::numeric_limits<double>::infinity();
  tet = -1;
  for (uint32_t i = start_[bin]; i < start_[bin + 1]; ++i) {
    std::array<double, 4> w;
    if (!barycentric(tets_[i], p, w)) continue;
    const double worst = std::min({w[0], w[1], w[2], w[3]});
    if (worst > best) {
      best = worst;
      tet = tets_[i];
      bary = w;
      if (worst >= 0.0) break;  // inside (ties on shared faces give the same value)
    }
  }
  if (!(tet >= 0 && best >= -kOutside)) return false;
  if (best < 0.0) clampInside(bary);  // a rounding outside: the nearest point of the tet
  return true;
}

double TetLocator::sample(const MeshField& field, const Vec3d& p, bool nearest, int32_t* hint) const {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  int32_t t;
  std::array<double, 4> w;
  if (!locate(p, t, w, hint ? *hint : -1)) return kNaN;
  if (hint) *hint = t;
  const auto& v = mesh_->tets[size_t(t)];
  if (nearest) {
    const int k = int(std::max_element(w.begin(), w.end()) - w.begin());
    const double x = field.values[size_t(v[size_t(k)])];
    return std::isfinite(x) ? x : kNaN;
  }
  double sum = 0.0;
  for (int k = 0; k < 4; ++k) {
    const double x = field.values[size_t(v[size_t(k)])];
    if (!std::isfinite(x)) return kNaN;
    sum += w[size_t(k)] * x;
  }
  return sum;
}

uint64_t TetLocator::bytes() const { return start_.capacity() * sizeof(uint32_t) + tets_.capacity() * sizeof(int32_t); }

}  // namespace rs
