#include "data/loaders/elements.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <type_traits>

namespace rs {

size_t elementSize(ElementType t) {
  switch (t) {
    case ElementType::kInt8:
    case ElementType::kUint8: return 1;
    case ElementType::kInt16:
    case ElementType::kUint16: return 2;
    case ElementType::kInt32:
    case ElementType::kUint32:
    case ElementType::kFloat32: return 4;
    case ElementType::kInt64:
    case ElementType::kUint64:
    case ElementType::kFloat64: return 8;
  }
  return 1;
}

const char* elementName(ElementType t) {
  switch (t) {
    case ElementType::kInt8: return "int8";
    case ElementType::kUint8: return "uint8";
    case ElementType::kInt16: return "int16";
    case ElementType::kUint16: return "uint16";
    case ElementType::kInt32: return "int32";
    case ElementType::kUint32: return "uint32";
    case ElementType::kInt64: return "int64";
    case ElementType::kUint64: return "uint64";
    case ElementType::kFloat32: return "float32";
    case ElementType::kFloat64: return "float64";
  }
  return "?";
}

ScalarType storedType(ElementType t) {
  switch (t) {
    case ElementType::kUint8: return ScalarType::kUint8;
    case ElementType::kUint16: return ScalarType::kUint16;
    case ElementType::kInt8:
    case ElementType::kInt16: return ScalarType::kInt16;
    default: return ScalarType::kFloat32;
  }
}

std::string conversionNote(const std::string& field, ElementType t) {
  const ScalarType s = storedType(t);
  if (elementSize(t) == scalarSize(s) && t != ElementType::kInt32 && t != ElementType::kUint32) return "";
  return "field '" + field + "': " + elementName(t) + (t == ElementType::kInt8 ? " widened to " : " converted to ") +
         scalarName(s);
}

std::optional<NumpyType> parseNumpyType(std::string_view s) {
  if (s.size() < 3) return std::nullopt;
  const char order = s[0];
  if (order != '<' && order != '>' && order != '|' && order != '=') return std::nullopt;
  const char kind = s[1];
  const std::string_view size = s.substr(2);
  int bytes = 0;
  if (size == "1") bytes = 1;
  else if (size == "2") bytes = 2;
  else if (size == "4") bytes = 4;
  else if (size == "8") bytes = 8;
  else return std::nullopt;
  std::optional<ElementType> t;
  if (kind == 'u' || kind == 'b') {
    if (kind == 'b' && bytes != 1) return std::nullopt;
    t = bytes == 1 ? ElementType::kUint8 : bytes == 2 ? ElementType::kUint16 : bytes == 4 ? ElementType::kUint32 : ElementType::kUint64;
  } else if (kind == 'i') {
    t = bytes == 1 ? ElementType::kInt8 : bytes == 2 ? ElementType::kInt16 : bytes == 4 ? ElementType::kInt32 : ElementType::kInt64;
  } else if (kind == 'f') {
    if (bytes == 4) t = ElementType::kFloat32;
    else if (bytes == 8) t = ElementType::kFloat64;
    else return std::nullopt;  // float16
  } else {
    return std::nullopt;
  }
  return NumpyType{*t, bytes > 1 && order == '>'};
}

namespace {

template <typename S>
S loadElement(const uint8_t* p, bool swap) {
  uint8_t b[sizeof(S)];
  if (swap) {
    for (size_t i = 0; i < sizeof(S); ++i) b[i] = p[sizeof(S) - 1 - i];
  } else {
    std::memcpy(b, p, sizeof(S));
  }
  S v;
  std::memcpy(&v, b, sizeof(S));
  return v;
}

template <typename D, typename S>
D castElement(S v) {
  if constexpr (std::is_floating_point_v<D>) {
    return D(v);
  } else if constexpr (std::is_floating_point_v<S>) {
    if (!(v == v)) return D(0);
    return roundToScalar<D>(double(v));
  } else {
    // integer to integer: clamp to D's range
    using W = std::conditional_t<std::is_signed_v<S>, int64_t, uint64_t>;
    const W w = W(v);
    if constexpr (std::is_signed_v<S>) {
      if (w < int64_t(std::numeric_limits<D>::lowest())) return std::numeric_limits<D>::lowest();
      if (w > int64_t(std::numeric_limits<D>::max())) return std::numeric_limits<D>::max();
    } else {
      if (w > uint64_t(std::numeric_limits<D>::max())) return std::numeric_limits<D>::max();
    }
    return D(w);
  }
}

template <typename S, typename D>
void convertTyped(const uint8_t* src, bool swap, uint64_t count, uint8_t* dst) {
  if constexpr (std::is_same_v<S, D>) {
    if (!swap) {
      std::memcpy(dst, src, count * sizeof(S));
      return;
    }
  }
  for (uint64_t i = 0; i < count; ++i) {
    const D d = castElement<D>(loadElement<S>(src + i * sizeof(S), swap));
    std::memcpy(dst + i * sizeof(D), &d, sizeof(D));
  }
}

template <typename S>
void convertFrom(const uint8_t* src, bool swap, uint64_t count, ScalarType to, uint8_t* dst) {
  visitScalar(to, [&](auto tag) { convertTyped<S, decltype(tag)>(src, swap, count, dst); });
}

}  // namespace

void fillElements(FieldData& field, double value) {
  const size_t size = scalarSize(field.type());
  uint8_t one[8];
  convertElements(&value, ElementType::kFloat64, false, 1, field.type(), one);
  auto* p = static_cast<uint8_t*>(field.mutableData());
  for (uint64_t i = 0; i < field.count(); ++i) std::memcpy(p + i * size, one, size);
}

void convertElements(const void* src, ElementType from, bool swap, uint64_t count, ScalarType to, void* dst) {
  const auto* s = static_cast<const uint8_t*>(src);
  auto* d = static_cast<uint8_t*>(dst);
  switch (from) {
    case ElementType::kInt8: return convertFrom<int8_t>(s, swap, count, to, d);
    case ElementType::kUint8: return convertFrom<uint8_t>(s, swap, count, to, d);
    case ElementType::kInt16: return convertFrom<int16_t>(s, swap, count, to, d);
    case ElementType::kUint16: return convertFrom<uint16_t>(s, swap, count, to, d);
    case ElementType::kInt32: return convertFrom<int32_t>(s, swap, count, to, d);
    case ElementType::kUint32: return convertFrom<uint32_t>(s, swap, count, to, d);
    case ElementType::kInt64: return convertFrom<int64_t>(s, swap, count, to, d);
    case ElementType::kUint64: return convertFrom<uint64_t>(s, swap, count, to, d);
    case ElementType::kFloat32: return convertFrom<float>(s, swap, count, to, d);
    case ElementType::kFloat64: return convertFrom<double>(s, swap, count, to, d);
  }
}

}  // namespace rs
