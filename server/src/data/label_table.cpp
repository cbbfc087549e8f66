#include "data/label_table.h"

#include <filesystem>
#include <fstream>
#include <sstream>

#include "util/error.h"

namespace rs {

namespace {

constexpr uint64_t kMaxTableBytes = 16ull << 20;

bool isNumber(const std::string& w, double& v) {
  if (w.empty()) return false;
  char* end = nullptr;
  v = std::strtod(w.c_str(), &end);
  return end && *end == '\0';
}

}  // namespace

std::string readTableFile(const std::string& path) {
  const std::filesystem::path p(path);
  std::error_code ec;
  const auto size = std::filesystem::file_size(p, ec);
  if (ec) throw errorf("'", p.string(), "': ", ec.message());
  if (size > kMaxTableBytes) throw errorf("'", p.string(), "': ", size, " bytes; a colour table or label list has at most 16 MiB");
  std::ifstream in(p, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (!in.good() && !in.eof()) throw errorf("'", p.string(), "': cannot be read");
  return bytes;
}

std::vector<Vec3f> parseLutColors(const std::string& bytes, const std::string& what) {
  std::vector<Vec3f> c(256, Vec3f(0.0f));
  if (bytes.size() == 768) {
    for (size_t i = 0; i < 256; ++i)
      c[i] = Vec3f(float(uint8_t(bytes[i])), float(uint8_t(bytes[256 + i])), float(uint8_t(bytes[512 + i]))) / 255.0f;
    return c;
  }
  if (bytes.size() > kMaxTableBytes) throw errorf(what, ": ", bytes.size(), " bytes; a colour table has at most 16 MiB");
  std::istringstream in(bytes);
  int rows = 0, line = 0;
  for (std::string text; std::getline(in, text);) {
    ++line;
    const size_t first = text.find_first_not_of(" \t\r");
    if (first == std::string::npos || text[first] == '*' || text[first] == '#') continue;
    std::vector<double> v;
    std::istringstream words(text);
    for (std::string w; words >> w;) {
      double d;
      if (isNumber(w, d)) v.push_back(d);
    }
    if (v.size() < 3) continue;  // a header such as "index red green blue"
    const size_t n = v.size();
    for (size_t k = n - 3; k < n; ++k)
      if (!(v[k] >= 0.0 && v[k] <= 255.0)) throw errorf(what, ": line ", line, ": colour values must be 0..255");
    const double index = n >= 4 ? v[n - 4] : double(rows);
    if (!(index >= 0.0 && index <= 255.0) || index != std::floor(index))
      throw errorf(what, ": line ", line, ": index ", index, " is not an integer in 0..255");
    c[size_t(index)] = Vec3f(float(v[n - 3]), float(v[n - 2]), float(v[n - 1])) / 255.0f;
    ++rows;
  }
  if (rows < 2) throw errorf(what, ": not a colour table (768 bytes of planar RGB, or text lines of red green blue)");
  return c;
}

std::map<int64_t, std::string> parseLabelNames(const std::string& text, const std::string& what) {
  if (text.size() > kMaxTableBytes) throw errorf(what, ": ", text.size(), " bytes; a label list has at most 16 MiB");
  std::map<int64_t, std::string> names;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    std::istringstream words(line);
    std::string id, name;
    if (!(words >> id >> name)) continue;
    double v;
    if (!isNumber(id, v) || v != std::floor(v) || std::abs(v) > 1e15) continue;
    while (!name.empty() && (name.back() == '\r' || name.back() == '\n')) name.pop_back();
    if (name.size() > 256) name.resize(256);
    names[int64_t(v)] = name;
  }
  return names;
}

std::shared_ptr<const LabelTable> findLabelTable(const std::string& dataPath) {
  namespace fs = std::filesystem;
  const fs::path p(dataPath);
  std::string base = p.filename().string();
  if (base.ends_with(".gz")) base.resize(base.size() - 3);
  std::vector<std::string> stems{base};
  if (const size_t dot = base.find_last_of('.'); dot != std::string::npos && dot > 0) stems.push_back(base.substr(0, dot));
  const auto find = [&](const char* ext) -> fs::path {
    for (const std::string& s : stems) {
      const fs::path c = p.parent_path() / (s + ext);
      std::error_code ec;
      if (fs::is_regular_file(c, ec)) return c;
    }
    return {};
  };
  const fs::path lut = find(".lut"), txt = find(".txt");
  if (lut.empty() && txt.empty()) return nullptr;
  auto t = std::make_shared<LabelTable>();
  if (!lut.empty()) {
    t->colors = parseLutColors(readTableFile(lut.string()), "label colours '" + lut.filename().string() + "'");
    t->colorsSource = lut.string();
  }
  if (!txt.empty()) {
    t->names = parseLabelNames(readTableFile(txt.string()), "label names '" + txt.filename().string() + "'");
    t->namesSource = txt.string();
  }
  return t;
}

}  // namespace rs
