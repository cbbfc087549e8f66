// The element types of files (HDF5, Zarr, ITK's formats, OpenVDB) and how they become the
// fields' stored types (data/scalar_type.h): uint8, uint16, int16 and float32 stay as they
// are; int8 widens to int16; 32- and 64-bit integers and float64 become float32 (a note says
// so, since values beyond 2^24 lose digits).
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "data/field_data.h"
#include "data/scalar_type.h"

namespace rs {

enum class ElementType : uint8_t { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kInt64, kUint64, kFloat32, kFloat64 };

size_t elementSize(ElementType t);
const char* elementName(ElementType t);  // "uint16", "float64", ...
// The stored type of a field read from elements of type t.
ScalarType storedType(ElementType t);
// "" when t is stored as it is, else "field 'NAME': float64 converted to float32".
std::string conversionNote(const std::string& field, ElementType t);

// NumPy's type strings as Zarr writes them: "<u2", ">f4", "|u1", "|b1" (bool is uint8), with
// the byte order; nullopt for anything else (complex, strings, structured, datetimes).
struct NumpyType {
  ElementType type;
  bool bigEndian;  // false also for one-byte types
};
std::optional<NumpyType> parseNumpyType(std::string_view s);

// Converts count elements of type `from` (byte-swapped first when `swap`) to `to`, written to
// dst: integers to a narrower or signed integer type are clamped, values to float rounded to
// nearest. src and dst need no alignment.
void convertElements(const void* src, ElementType from, bool swap, uint64_t count, ScalarType to, void* dst);

// Sets every value of a freshly allocated field to `value` in its stored type (a fill value).
void fillElements(FieldData& field, double value);

// True when elements of this machine are little-endian (x86, ARM: always here).
constexpr bool kLittleEndianHost = true;

}  // namespace rs
