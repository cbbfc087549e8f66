// Scalar types a grid field keeps in its native form.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <optional>
#include <string>
#include <string_view>

namespace rs {

enum class ScalarType : uint8_t { kUint8, kUint16, kInt16, kFloat32 };

inline size_t scalarSize(ScalarType t) {
  switch (t) {
    case ScalarType::kUint8: return 1;
    case ScalarType::kUint16:
    case ScalarType::kInt16: return 2;
    case ScalarType::kFloat32: return 4;
  }
  return 0;
}

inline const char* scalarName(ScalarType t) {
  switch (t) {
    case ScalarType::kUint8: return "uint8";
    case ScalarType::kUint16: return "uint16";
    case ScalarType::kInt16: return "int16";
    case ScalarType::kFloat32: return "float32";
  }
  return "?";
}

inline std::optional<ScalarType> parseScalarType(std::string_view name) {
  if (name == "uint8") return ScalarType::kUint8;
  if (name == "uint16") return ScalarType::kUint16;
  if (name == "int16") return ScalarType::kInt16;
  if (name == "float32" || name == "float") return ScalarType::kFloat32;
  return std::nullopt;
}

inline constexpr const char* kScalarTypeNames = "uint8, uint16, int16, float32";

// v stored as a T: floats as they are, integers rounded (halves away from zero) and
// clamped to the type's range (resampled and filtered values).
template <typename T>
T roundToScalar(double v) {
  if constexpr (std::is_floating_point_v<T>) {
    return T(v);
  } else {
    const double lo = double(std::numeric_limits<T>::lowest()), hi = double(std::numeric_limits<T>::max());
    return T(std::clamp(std::round(v), lo, hi));
  }
}

// The ScalarType of a C++ type (the inverse of visitScalar).
template <typename T>
constexpr ScalarType scalarTypeOf() {
  if constexpr (std::is_same_v<T, uint8_t>) return ScalarType::kUint8;
  else if constexpr (std::is_same_v<T, uint16_t>) return ScalarType::kUint16;
  else if constexpr (std::is_same_v<T, int16_t>) return ScalarType::kInt16;
  else return ScalarType::kFloat32;
}

// Calls f(T{}) with T the C++ type of t: visitScalar(t, [&](auto tag) { using T = ...; }).
template <typename F>
decltype(auto) visitScalar(ScalarType t, F&& f) {
  switch (t) {
    case ScalarType::kUint8: return f(uint8_t{});
    case ScalarType::kUint16: return f(uint16_t{});
    case ScalarType::kInt16: return f(int16_t{});
    case ScalarType::kFloat32: return f(float{});
  }
  return f(float{});
}

}  // namespace rs
