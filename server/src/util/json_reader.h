// Strict reading of JSON objects at the config / protocol edge.
//
// Every getter names the full path of the field in its error ("objects[0].iso.value: expected
// a number in [-1e30, 1e30], got \"high\""), and finish() rejects keys nobody asked for,
// which catches typos. Errors are rs::Error.
#pragma once

#include <array>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <istream>
#include <vector>

#include <nlohmann/json.hpp>

#include "math/types.h"

namespace rs {

// JSON text nested deeper than this is refused before parsing (a message of 300 000 '['
// overflowed the stack: found by the bad-input catalogue, tests/integration/test_bad_input.py).
inline constexpr int kMaxJsonDepth = 64;
// Throws rs::Error when arrays / objects nest deeper than maxDepth (strings are skipped).
void checkJsonNesting(std::string_view text, int maxDepth = kMaxJsonDepth);
// Reads a whole stream and parses it (nesting checked); throws rs::Error with the parser's
// message (syntax errors, numbers beyond double, nesting).
nlohmann::json parseJsonStream(std::istream& in);

class JsonObject {
 public:
  JsonObject(const nlohmann::json& j, std::string path);

  const std::string& path() const { return path_; }
  bool has(const std::string& key);  // registers the key as known

  double number(const std::string& key, double lo = -1e30, double hi = 1e30);
  std::optional<double> optNumber(const std::string& key, double lo = -1e30, double hi = 1e30);
  int64_t integer(const std::string& key, int64_t lo, int64_t hi);
  std::optional<int64_t> optInteger(const std::string& key, int64_t lo, int64_t hi);
  std::string string(const std::string& key, size_t maxLength = 4096);
  std::optional<std::string> optString(const std::string& key, size_t maxLength = 4096);
  std::optional<bool> optBool(const std::string& key);
  std::optional<Vec3d> optVec3(const std::string& key, double lo = -1e30, double hi = 1e30);
  std::vector<double> numbers(const std::string& key, size_t minCount, size_t maxCount,
                              double lo = -1e30, double hi = 1e30);
  std::optional<Mat4d> optMat4(const std::string& key);  // 16 numbers, column-major
  JsonObject object(const std::string& key);
  std::optional<JsonObject> optObject(const std::string& key);
  std::vector<JsonObject> objects(const std::string& key, size_t maxCount = 1024);
  const nlohmann::json& raw(const std::string& key);  // registered, must exist

  // Throws naming the first key that no getter asked for.
  void finish() const;

  [[noreturn]] void fail(const std::string& key, const std::string& what) const;

 private:
  const nlohmann::json& get(const std::string& key);
  std::string field(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

  const nlohmann::json* j_;
  std::string path_;
  std::set<std::string> known_;
};

// Short rendering of a JSON value for error messages (long values are cut).
std::string jsonSnippet(const nlohmann::json& j);

}  // namespace rs
