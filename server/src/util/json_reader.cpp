#include "util/json_reader.h"

#include <iterator>

#include <cmath>

#include "util/error.h"

namespace rs {

std::string jsonSnippet(const nlohmann::json& j) {
  std::string s = j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  if (s.size() > 60) s = s.substr(0, 57) + "...";
  return s;
}

void checkJsonNesting(std::string_view text, int maxDepth) {
  int depth = 0;
  bool inString = false, escaped = false;
  for (const char c : text) {
    if (inString) {
      if (escaped) escaped = false;
      else if (c == '\\') escaped = true;
      else if (c == '"') inString = false;
    } else if (c == '"') {
      inString = true;
    } else if (c == '[' || c == '{') {
      if (++depth > maxDepth) throw errorf("JSON nested deeper than ", maxDepth, " levels");
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
}

nlohmann::json parseJsonStream(std::istream& in) {
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  checkJsonNesting(text);
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {  // syntax, and numbers beyond double (found by fuzz_raw)
    throw Error(e.what());
  }
}

JsonObject::JsonObject(const nlohmann::json& j, std::string path) : j_(&j), path_(std::move(path)) {
  if (!j.is_object())
    throw FieldError(path_.empty() ? "message" : path_, "expected a JSON object, got " + jsonSnippet(j));
}

void JsonObject::fail(const std::string& key, const std::string& what) const {
  throw FieldError(field(key), what);
}

bool JsonObject::has(const std::string& key) {
  known_.insert(key);
  return j_->contains(key);
}

const nlohmann::json& JsonObject::get(const std::string& key) {
  known_.insert(key);
  auto it = j_->find(key);
  if (it == j_->end()) fail(key, "is required");
  return *it;
}

const nlohmann::json& JsonObject::raw(const std::string& key) { return get(key); }

double JsonObject::number(const std::string& key, double lo, double hi) {
  const nlohmann::json& v = get(key);
  if (!v.is_number()) fail(key, "expected a number, got " + jsonSnippet(v));
  const double x = v.get<double>();
  if (!std::isfinite(x) || x < lo || x > hi)
    fail(key, "value " + jsonSnippet(v) + " is outside [" + jsonSnippet(lo) + ", " + jsonSnippet(hi) + "]");
  return x;
}

std::optional<double> JsonObject::optNumber(const std::string& key, double lo, double hi) {
  if (!has(key)) return std::nullopt;
  return number(key, lo, hi);
}

int64_t JsonObject::integer(const std::string& key, int64_t lo, int64_t hi) {
  const nlohmann::json& v = get(key);
  if (!v.is_number_integer()) fail(key, "expected an integer, got " + jsonSnippet(v));
  if (v.is_number_unsigned() && v.get<uint64_t>() > uint64_t(INT64_MAX))
    fail(key, "value " + jsonSnippet(v) + " is too large");
  const int64_t x = v.get<int64_t>();
  if (x < lo || x > hi)
    fail(key, "value " + std::to_string(x) + " is outside " + std::to_string(lo) + ".." + std::to_string(hi));
  return x;
}

std::optional<int64_t> JsonObject::optInteger(const std::string& key, int64_t lo, int64_t hi) {
  if (!has(key)) return std::nullopt;
  return integer(key, lo, hi);
}

std::string JsonObject::string(const std::string& key, size_t maxLength) {
  const nlohmann::json& v = get(key);
  if (!v.is_string()) fail(key, "expected a string, got " + jsonSnippet(v));
  std::string s = v.get<std::string>();
  if (s.size() > maxLength) fail(key, "string of " + std::to_string(s.size()) + " bytes is longer than " + std::to_string(maxLength));
  return s;
}

std::optional<std::string> JsonObject::optString(const std::string& key, size_t maxLength) {
  if (!has(key)) return std::nullopt;
  return string(key, maxLength);
}

std::optional<bool> JsonObject::optBool(const std::string& key) {
  if (!has(key)) return std::nullopt;
  const nlohmann::json& v = get(key);
  if (!v.is_boolean()) fail(key, "expected true or false, got " + jsonSnippet(v));
  return v.get<bool>();
}

std::vector<double> JsonObject::numbers(const std::string& key, size_t minCount, size_t maxCount,
                                        double lo, double hi) {
  const nlohmann::json& v = get(key);
  const std::string count = minCount == maxCount ? std::to_string(minCount)
                                                 : std::to_string(minCount) + ".." + std::to_string(maxCount);
  if (!v.is_array() || v.size() < minCount || v.size() > maxCount)
    fail(key, "expected an array of " + count + " numbers, got " + jsonSnippet(v));
  std::vector<double> out;
  out.reserve(v.size());
  for (size_t i = 0; i < v.size(); ++i) {
    if (!v[i].is_number()) fail(key, "element " + std::to_string(i) + " is not a number: " + jsonSnippet(v[i]));
    const double x = v[i].get<double>();
    if (!std::isfinite(x) || x < lo || x > hi)
      fail(key, "element " + std::to_string(i) + " (" + jsonSnippet(v[i]) + ") is outside [" +
                    jsonSnippet(lo) + ", " + jsonSnippet(hi) + "]");
    out.push_back(x);
  }
  return out;
}

std::optional<Vec3d> JsonObject::optVec3(const std::string& key, double lo, double hi) {
  if (!has(key)) return std::nullopt;
  const std::vector<double> v = numbers(key, 3, 3, lo, hi);
  return Vec3d(v[0], v[1], v[2]);
}

std::optional<Mat4d> JsonObject::optMat4(const std::string& key) {
  if (!has(key)) return std::nullopt;
  const std::vector<double> v = numbers(key, 16, 16);
  Mat4d m;
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) m[c][r] = v[size_t(c * 4 + r)];
  return m;
}

JsonObject JsonObject::object(const std::string& key) { return JsonObject(get(key), field(key)); }

std::optional<JsonObject> JsonObject::optObject(const std::string& key) {
  if (!has(key)) return std::nullopt;
  return object(key);
}

std::vector<JsonObject> JsonObject::objects(const std::string& key, size_t maxCount) {
  const nlohmann::json& v = get(key);
  if (!v.is_array()) fail(key, "expected an array of objects, got " + jsonSnippet(v));
  if (v.size() > maxCount) fail(key, "has " + std::to_string(v.size()) + " entries; at most " + std::to_string(maxCount));
  std::vector<JsonObject> out;
  for (size_t i = 0; i < v.size(); ++i) out.emplace_back(v[i], field(key) + "[" + std::to_string(i) + "]");
  return out;
}

void JsonObject::finish() const {
  for (auto it = j_->begin(); it != j_->end(); ++it) {
    if (known_.count(it.key())) continue;
    std::string list;
    for (const auto& k : known_) list += (list.empty() ? "" : ", ") + k;
    throw FieldError(field(it.key()), "unknown key (known here: " + list + ")");
  }
}

}  // namespace rs
