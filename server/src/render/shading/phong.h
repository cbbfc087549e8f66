// Phong shading with two-sided normals, shared by the fast kernels (float) and the
// reference renderer (double).
#pragma once

#include <cmath>
#include <vector>

#include "render/scene.h"

namespace rs {

// n: unit normal, toEye: unit vector from the point to the viewer, base: surface colour.
// The normal is flipped to face the viewer, so both sides of a surface are lit alike.
// shadowed (optional): per light, 1 when a shadow ray found the light blocked.
template <typename Real>
glm::vec<3, Real> shadePhong(const Material& m, const std::vector<Light>& lights,
                             glm::vec<3, Real> n, const glm::vec<3, Real>& toEye,
                             const glm::vec<3, Real>& base, const uint8_t* shadowed = nullptr) {
  using V = glm::vec<3, Real>;
  if (glm::dot(n, toEye) < Real(0)) n = -n;
  V color = Real(m.ambient) * base;
  for (size_t i = 0; i < lights.size(); ++i) {
    const Light& light = lights[i];
    if (shadowed && shadowed[i]) continue;
    const V l = light.type == Light::Type::kHeadlight ? toEye
                                                      : -glm::normalize(V(light.direction));
    const Real ndl = glm::dot(n, l);
    if (ndl <= Real(0)) continue;
    const V r = Real(2) * ndl * n - l;  // l mirrored about n
    const Real rdv = glm::dot(r, toEye);
    const Real spec = rdv > Real(0) ? Real(m.specular) * std::pow(rdv, Real(m.shininess)) : Real(0);
    color += Real(light.intensity) * V(light.color) * (Real(m.diffuse) * ndl * base + V(spec));
  }
  return color;
}

// The same model split into the part that scales the base colour and the part that adds to
// it: shading = base * k + s (componentwise). For kernels that keep a surface's lighting and
// colour it later (the casting mold's cached first pass).
template <typename Real>
void phongTerms(const Material& m, const std::vector<Light>& lights, glm::vec<3, Real> n,
                const glm::vec<3, Real>& toEye, glm::vec<3, Real>& k, glm::vec<3, Real>& s) {
  using V = glm::vec<3, Real>;
  if (glm::dot(n, toEye) < Real(0)) n = -n;
  k = V(Real(m.ambient));
  s = V(Real(0));
  for (const Light& light : lights) {
    const V l = light.type == Light::Type::kHeadlight ? toEye : -glm::normalize(V(light.direction));
    const Real ndl = glm::dot(n, l);
    if (ndl <= Real(0)) continue;
    const V r = Real(2) * ndl * n - l;
    const Real rdv = glm::dot(r, toEye);
    const Real spec = rdv > Real(0) ? Real(m.specular) * std::pow(rdv, Real(m.shininess)) : Real(0);
    const V lc = Real(light.intensity) * V(light.color);
    k += lc * (Real(m.diffuse) * ndl);
    s += lc * spec;
  }
}

}  // namespace rs
