// Embree's packet calls for the surface kernels: rays of a packet as structure of arrays
// (Lanes), traced through rtcIntersect1/4/8 and rtcOccluded1/4/8 by the packet's width.
#pragma once

#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>

#include "render/object_renderer.h"
#include "render/ray_packet.h"

namespace rs::surface {

// The clip box in the object's local frame.
struct LocalBox {
  Vec3f lo{0.0f}, hi{0.0f};
};

// Pixel (x, y)'s ray in the local frame (denormal direction components 0, as makePacket) and
// its interval: the near plane and the far plane or the client's bound, cut to the clip box
// (slabs; a ray parallel to a slab outside it gets an empty interval).
inline void pixelRay(const RayGen& gen, int x, int y, const TileFragments& out, const std::optional<LocalBox>& clip,
                     Vec3f& o, Vec3f& d, float& t0, float& t1) {
  gen.ray(x, y, o, d);
  for (int a = 0; a < 3; ++a)
    if (std::abs(d[a]) < std::numeric_limits<float>::min()) d[a] = 0.0f;
  t0 = std::max(gen.tNear, 0.0f);
  t1 = gen.tFar;
  if (out.tFarLimit) t1 = std::min(t1, out.tFarLimit[out.index(x, y)]);
  if (!clip) return;
  for (int a = 0; a < 3; ++a) {
    if (d[a] == 0.0f) {
      if (o[a] < clip->lo[a] || o[a] > clip->hi[a]) t1 = -std::numeric_limits<float>::infinity();
      continue;
    }
    float ta = (clip->lo[a] - o[a]) / d[a], tb = (clip->hi[a] - o[a]) / d[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
}

inline constexpr int kMaxLanes = 8;
inline constexpr size_t kMaxLights = 8;  // shadow rays for the first eight lights (as the tet kernels)

// Rays of one packet, structure of arrays, in the object's local frame; results written
// back by trace(): tfar (the hit's t, unchanged when nothing was hit), prim (-1: none), u, v,
// the geometric normal.
struct Lanes {
  int n = 0;  // 1, 4 or 8
  alignas(32) int valid[kMaxLanes];
  float ox[kMaxLanes], oy[kMaxLanes], oz[kMaxLanes], dx[kMaxLanes], dy[kMaxLanes], dz[kMaxLanes];
  float tnear[kMaxLanes], tfar[kMaxLanes];
  int prim[kMaxLanes];
  float u[kMaxLanes], v[kMaxLanes], ngx[kMaxLanes], ngy[kMaxLanes], ngz[kMaxLanes];
};

template <typename Ray>
inline void fillRays(const Lanes& l, Ray& r) {
  for (int i = 0; i < l.n; ++i) {
    r.org_x[i] = l.ox[i];
    r.org_y[i] = l.oy[i];
    r.org_z[i] = l.oz[i];
    r.dir_x[i] = l.dx[i];
    r.dir_y[i] = l.dy[i];
    r.dir_z[i] = l.dz[i];
    r.tnear[i] = l.tnear[i];
    r.tfar[i] = l.tfar[i];
    r.time[i] = 0.0f;
    r.mask[i] = ~0u;  // Debian's Embree tests ray masks (EMBREE_RAY_MASK)
    r.id[i] = unsigned(i);
    r.flags[i] = 0;
  }
}

template <typename RayHit>
inline void readHits(const RayHit& rh, Lanes& l) {
  for (int i = 0; i < l.n; ++i) {
    const bool hit = l.valid[i] && rh.hit.geomID[i] != RTC_INVALID_GEOMETRY_ID;
    l.prim[i] = hit ? int(rh.hit.primID[i]) : -1;
    if (!hit) continue;
    l.tfar[i] = rh.ray.tfar[i];
    l.u[i] = rh.hit.u[i];
    l.v[i] = rh.hit.v[i];
    l.ngx[i] = rh.hit.Ng_x[i];
    l.ngy[i] = rh.hit.Ng_y[i];
    l.ngz[i] = rh.hit.Ng_z[i];
  }
}

template <typename RayHit>
inline void intersectPacket(RTCScene scene, RTCIntersectContext& ctx, Lanes& l,
                     void (*call)(const int*, RTCScene, RTCIntersectContext*, RayHit*)) {
  alignas(64) RayHit rh;
  fillRays(l, rh.ray);
  for (int i = 0; i < l.n; ++i) {
    rh.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0][i] = RTC_INVALID_GEOMETRY_ID;
  }
  call(l.valid, scene, &ctx, &rh);
  readHits(rh, l);
}

inline void intersect(RTCScene scene, Lanes& l) {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;  // primary rays of neighbouring pixels
  if (l.n == 8) return intersectPacket<RTCRayHit8>(scene, ctx, l, rtcIntersect8);
  if (l.n == 4) return intersectPacket<RTCRayHit4>(scene, ctx, l, rtcIntersect4);
  RTCRayHit rh;
  rh.ray.org_x = l.ox[0];
  rh.ray.org_y = l.oy[0];
  rh.ray.org_z = l.oz[0];
  rh.ray.dir_x = l.dx[0];
  rh.ray.dir_y = l.dy[0];
  rh.ray.dir_z = l.dz[0];
  rh.ray.tnear = l.tnear[0];
  rh.ray.tfar = l.tfar[0];
  rh.ray.time = 0.0f;
  rh.ray.mask = ~0u;
  rh.ray.id = 0;
  rh.ray.flags = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  if (l.valid[0]) rtcIntersect1(scene, &ctx, &rh);
  const bool hit = l.valid[0] && rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
  l.prim[0] = hit ? int(rh.hit.primID) : -1;
  if (hit) {
    l.tfar[0] = rh.ray.tfar;
    l.u[0] = rh.hit.u;
    l.v[0] = rh.hit.v;
    l.ngx[0] = rh.hit.Ng_x;
    l.ngy[0] = rh.hit.Ng_y;
    l.ngz[0] = rh.hit.Ng_z;
  }
}

// Occlusion of the valid lanes; blocked[i] = 1 where something lies in [tnear, tfar].
template <typename Ray>
inline void occludedPacket(RTCScene scene, RTCIntersectContext& ctx, const Lanes& l, uint8_t* blocked,
                    void (*call)(const int*, RTCScene, RTCIntersectContext*, Ray*)) {
  alignas(64) Ray r;
  fillRays(l, r);
  call(l.valid, scene, &ctx, &r);
  for (int i = 0; i < l.n; ++i) blocked[i] = l.valid[i] && r.tfar[i] < 0.0f;  // Embree sets tfar = -inf
}

inline void occluded(RTCScene scene, const Lanes& l, uint8_t* blocked) {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  if (l.n == 8) return occludedPacket<RTCRay8>(scene, ctx, l, blocked, rtcOccluded8);
  if (l.n == 4) return occludedPacket<RTCRay4>(scene, ctx, l, blocked, rtcOccluded4);
  RTCRay r;
  r.org_x = l.ox[0];
  r.org_y = l.oy[0];
  r.org_z = l.oz[0];
  r.dir_x = l.dx[0];
  r.dir_y = l.dy[0];
  r.dir_z = l.dz[0];
  r.tnear = l.tnear[0];
  r.tfar = l.tfar[0];
  r.time = 0.0f;
  r.mask = ~0u;
  r.id = 0;
  r.flags = 0;
  blocked[0] = 0;
  if (!l.valid[0]) return;
  rtcOccluded1(scene, &ctx, &r);
  blocked[0] = r.tfar < 0.0f;
}

}  // namespace rs::surface
