#include "data/point_set.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <numeric>
#include <sstream>

#include <nlohmann/json.hpp>

#include "data/loaders/vtk_loader.h"
#include "util/error.h"
#include "util/format.h"
#include "util/json_reader.h"

namespace rs {

const char* const kPointSetFormats = ".csv, .txt, .vtp, .vtp.series, .h5, .hdf5";

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string joinNames(const std::vector<PointAttribute>& a) {
  std::string s;
  for (const PointAttribute& x : a) s += (s.empty() ? "" : ", ") + x.name + (x.components == 3 ? " (vector)" : "");
  return s.empty() ? "none" : s;
}

// A fixed pseudo-random permutation of 0..n-1 (Fisher-Yates on splitmix64): the same file
// always gets the same order, so levels of detail are stable across sessions and restarts.
std::vector<uint32_t> levelOrder(uint32_t n) {
  std::vector<uint32_t> p(n);
  std::iota(p.begin(), p.end(), 0u);
  uint64_t s = 0x9e3779b97f4a7c15ull;
  for (uint32_t i = n; i > 1; --i) {
    s += 0x9e3779b97f4a7c15ull;
    uint64_t z = s;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    z ^= z >> 31;
    std::swap(p[i - 1], p[size_t(z % i)]);
  }
  return p;
}

}  // namespace

uint64_t PointSet::present(int step) const {
  const float* p = stepPositions(step);
  uint64_t n = 0;
  for (uint32_t i = 0; i < count; ++i) n += std::isfinite(p[3 * size_t(i)]) ? 1 : 0;
  return n;
}

const PointAttribute& PointSet::attribute(const std::string& name) const {
  for (const PointAttribute& a : attributes)
    if (a.name == name) return a;
  throw errorf("'", source, "' has no attribute '", name, "' (it has: ", joinNames(attributes), ")");
}

namespace {

// "v[1]" -> ("v", 1); otherwise (spec, -1).
std::pair<std::string, int> splitComponent(const std::string& spec) {
  if (spec.size() > 3 && spec.back() == ']' && spec[spec.size() - 3] == '[') {
    const char c = spec[spec.size() - 2];
    if (c >= '0' && c <= '2') return {spec.substr(0, spec.size() - 3), c - '0'};
  }
  return {spec, -1};
}

}  // namespace

std::vector<float> PointSet::channel(const std::string& spec, int step) const {
  if (spec.empty()) return {};
  if (step < 0 || step >= steps) throw errorf("'", source, "': step ", step, " does not exist (", steps, " steps)");
  auto [name, component] = splitComponent(spec);
  const PointAttribute* a = nullptr;
  for (const PointAttribute& x : attributes)
    if (x.name == spec) a = &x, component = -1;
  if (!a) {
    a = &attribute(name);
    if (component >= 0 && a->components != 3) throw errorf("'", source, "': attribute '", name, "' is a scalar, not a vector");
  }
  std::vector<float> out(count);
  const float* v = a->values.data() + size_t(step) * count * size_t(a->components);
  if (a->components == 1) {
    std::copy(v, v + count, out.begin());
  } else if (component >= 0) {
    for (uint32_t i = 0; i < count; ++i) out[i] = v[3 * size_t(i) + size_t(component)];
  } else {
    for (uint32_t i = 0; i < count; ++i) {
      const float* x = v + 3 * size_t(i);
      out[i] = std::sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
    }
  }
  return out;
}

std::pair<double, double> PointSet::channelRange(const std::string& spec) const {
  if (spec.empty()) return {0.0, 0.0};
  const auto [name, component] = splitComponent(spec);
  for (const PointAttribute& x : attributes)
    if (x.name == spec) return {x.lo, x.hi};
  if (component < 0) {
    const PointAttribute& a = attribute(name);
    return {a.lo, a.hi};
  }
  double lo = kInf, hi = -kInf;
  for (int s = 0; s < steps; ++s)
    for (float v : channel(spec, s))
      if (std::isfinite(v)) lo = std::min(lo, double(v)), hi = std::max(hi, double(v));
  return lo <= hi ? std::pair{lo, hi} : std::pair{0.0, 0.0};
}

void PointSet::validate() const {
  if (count == 0) throw errorf("'", source, "' has no particles");
  if (steps < 1 || size_t(steps) != times.size()) throw errorf("'", source, "': ", times.size(), " times for ", steps, " steps");
  if (positions.size() != size_t(steps) * count * 3) throw errorf("'", source, "': positions of the wrong size");
  for (size_t s = 0; s < times.size(); ++s) {
    if (!std::isfinite(times[s])) throw errorf("'", source, "': the time of step ", s, " is not finite");
    if (s > 0 && !(times[s] > times[s - 1])) throw errorf("'", source, "': the times of steps ", s - 1, " and ", s, " do not increase");
  }
  for (const PointAttribute& a : attributes)
    if ((a.components != 1 && a.components != 3) || a.values.size() != size_t(steps) * count * size_t(a.components))
      throw errorf("'", source, "': attribute '", a.name, "' has ", a.values.size(), " values for ", steps, " steps of ",
                   count, " particles");
  if (bounds_.empty()) throw errorf("'", source, "': no particle has a finite position");
}

MemoryReport PointSet::memory() const {
  uint64_t b = positions.size() * 4 + times.size() * 8;
  for (const PointAttribute& a : attributes) b += a.values.size() * 4;
  return {b, 0};
}

void PointSet::finish() {
  bounds_ = Box3d{};
  for (size_t i = 0; i + 2 < positions.size(); i += 3)
    if (std::isfinite(positions[i]) && std::isfinite(positions[i + 1]) && std::isfinite(positions[i + 2]))
      bounds_.extend(Vec3d(positions[i], positions[i + 1], positions[i + 2]));
  for (PointAttribute& a : attributes) {
    double lo = kInf, hi = -kInf;
    const size_t n = a.values.size() / size_t(a.components);
    for (size_t i = 0; i < n; ++i) {
      const float* v = a.values.data() + i * size_t(a.components);
      const double x = a.components == 1 ? double(v[0]) : std::sqrt(double(v[0]) * v[0] + double(v[1]) * v[1] + double(v[2]) * v[2]);
      if (std::isfinite(x)) lo = std::min(lo, x), hi = std::max(hi, x);
    }
    a.lo = lo <= hi ? lo : 0.0;
    a.hi = lo <= hi ? hi : 0.0;
  }
}

PointSet assemblePointSet(const std::string& source, std::vector<PointStep> steps, std::vector<std::string> notes) {
  if (steps.empty()) throw errorf("'", source, "' has no particles");
  if (steps.size() > size_t(PointSet::kMaxSteps))
    throw errorf("'", source, "': ", steps.size(), " time steps, more than ", PointSet::kMaxSteps);
  std::stable_sort(steps.begin(), steps.end(), [](const PointStep& a, const PointStep& b) { return a.time < b.time; });
  const PointStep& first = steps.front();
  const bool ids = !first.ids.empty();
  for (size_t s = 0; s < steps.size(); ++s) {
    const PointStep& st = steps[s];
    if (st.xyz.size() % 3 != 0) throw errorf("'", source, "': step ", s, ": positions are not x, y, z triples");
    const size_t n = st.xyz.size() / 3;
    if (!std::isfinite(st.time)) throw errorf("'", source, "': step ", s, " has a time that is not finite");
    if (s > 0 && st.time == steps[s - 1].time) throw errorf("'", source, "': two steps have the time ", st.time);
    if (ids != !st.ids.empty() && n > 0) throw errorf("'", source, "': step ", s, (ids ? " has no" : " has"), " particle ids (every step or none)");
    if (ids && st.ids.size() != n) throw errorf("'", source, "': step ", s, " has ", st.ids.size(), " ids for ", n, " particles");
    if (st.attributes.size() != first.attributes.size())
      throw errorf("'", source, "': step ", s, " has the attributes ", joinNames(st.attributes), ", step 0 ",
                   joinNames(first.attributes));
    for (size_t a = 0; a < st.attributes.size(); ++a) {
      const PointAttribute& x = st.attributes[a];
      if (x.name != first.attributes[a].name || x.components != first.attributes[a].components)
        throw errorf("'", source, "': step ", s, " has the attributes ", joinNames(st.attributes), ", step 0 ",
                     joinNames(first.attributes));
      if (x.values.size() != n * size_t(x.components))
        throw errorf("'", source, "': step ", s, ": attribute '", x.name, "' has ", x.values.size(), " values for ", n,
                     " particles");
    }
  }
  // The union of the ids (sorted), or the largest step.
  std::vector<int64_t> all;
  size_t count = 0;
  if (ids) {
    for (size_t s = 0; s < steps.size(); ++s) {
      std::vector<int64_t> sorted = steps[s].ids;
      std::sort(sorted.begin(), sorted.end());
      const auto dup = std::adjacent_find(sorted.begin(), sorted.end());
      if (dup != sorted.end()) throw errorf("'", source, "': particle id ", *dup, " appears twice in step ", s);
      std::vector<int64_t> merged;
      std::set_union(all.begin(), all.end(), sorted.begin(), sorted.end(), std::back_inserter(merged));
      all.swap(merged);
    }
    count = all.size();
  } else {
    for (const PointStep& st : steps) count = std::max(count, st.xyz.size() / 3);
    size_t padded = 0;
    for (const PointStep& st : steps) padded += st.xyz.size() / 3 != count ? 1 : 0;
    if (padded && steps.size() > 1)
      notes.push_back(std::to_string(padded) + " of " + std::to_string(steps.size()) +
                      " steps have fewer particles and no ids: matched by order, the missing ones hidden");
  }
  if (count == 0) throw errorf("'", source, "' has no particles");
  if (count > PointSet::kMaxCount) throw errorf("'", source, "': ", count, " particles, more than ", PointSet::kMaxCount);

  PointSet p;
  p.source = source;
  p.count = uint32_t(count);
  p.steps = int(steps.size());
  p.matchedById = ids;
  p.notes = std::move(notes);
  const std::vector<uint32_t> order = levelOrder(p.count);  // order[k]: the file's particle shown k-th
  std::vector<uint32_t> slot(count);                          // the file's particle -> its place
  for (uint32_t k = 0; k < p.count; ++k) slot[order[k]] = k;
  p.positions.assign(steps.size() * count * 3, kNaN);
  for (const PointAttribute& a : first.attributes)
    p.attributes.push_back({a.name, a.components, std::vector<float>(steps.size() * count * size_t(a.components), kNaN)});
  for (size_t s = 0; s < steps.size(); ++s) {
    PointStep& st = steps[s];
    p.times.push_back(st.time);
    const size_t n = st.xyz.size() / 3;
    for (size_t i = 0; i < n; ++i) {
      const size_t u = ids ? size_t(std::lower_bound(all.begin(), all.end(), st.ids[i]) - all.begin()) : i;
      const size_t k = slot[u];
      float* dst = p.positions.data() + (s * count + k) * 3;
      std::copy_n(st.xyz.data() + 3 * i, 3, dst);
      for (size_t a = 0; a < st.attributes.size(); ++a) {
        const size_t c = size_t(st.attributes[a].components);
        std::copy_n(st.attributes[a].values.data() + i * c, c, p.attributes[a].values.data() + (s * count + k) * c);
      }
    }
    st = PointStep{};  // frees the step as it is copied
  }
  p.finish();
  p.validate();
  return p;
}

// ---------------------------------------------------------------------------------------
// CSV

namespace {

struct CsvColumns {
  std::vector<std::string> names;
  int x = -1, y = -1, z = -1, time = -1, id = -1;
  struct Attr {
    std::string name;
    std::array<int, 3> cols{-1, -1, -1};
    int components = 1;
  };
  std::vector<Attr> attrs;
};

std::string trimCell(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  if (s.size() >= 2 && s.front() == '"' && s.back() == '"') s = s.substr(1, s.size() - 2);
  return std::string(s);
}

void splitLine(std::string_view line, char sep, std::vector<std::string_view>& out) {
  out.clear();
  size_t at = 0;
  while (true) {
    const size_t next = line.find(sep, at);
    out.push_back(line.substr(at, next == std::string_view::npos ? std::string_view::npos : next - at));
    if (next == std::string_view::npos) break;
    at = next + 1;
  }
}

// "name:0" / "name_x" / "name[0]" -> (name, 0); otherwise ("", -1).
std::pair<std::string, int> vectorPart(const std::string& col) {
  const size_t n = col.size();
  if (n > 2 && col[n - 2] == ':' && col[n - 1] >= '0' && col[n - 1] <= '2') return {col.substr(0, n - 2), col[n - 1] - '0'};
  if (n > 3 && col[n - 3] == '[' && col[n - 1] == ']' && col[n - 2] >= '0' && col[n - 2] <= '2')
    return {col.substr(0, n - 3), col[n - 2] - '0'};
  if (n > 2 && col[n - 2] == '_') {
    const char c = char(std::tolower(static_cast<unsigned char>(col[n - 1])));
    if (c >= 'x' && c <= 'z') return {col.substr(0, n - 2), c - 'x'};
  }
  return {"", -1};
}

CsvColumns csvColumns(const std::vector<std::string>& names, const PointSetOptions& options, const std::string& source) {
  CsvColumns c;
  c.names = names;
  const auto find = [&](const std::string& want) {
    for (size_t i = 0; i < names.size(); ++i)
      if (names[i] == want) return int(i);
    return -1;
  };
  std::vector<bool> used(names.size(), false);
  for (size_t i = 0; i < names.size(); ++i) {
    if (names[i].empty()) throw errorf("'", source, "': column ", i + 1, " of the header has no name");
    for (size_t k = 0; k < i; ++k)
      if (names[k] == names[i]) throw errorf("'", source, "': the header names column '", names[i], "' twice");
  }
  if (!options.positions.empty()) {
    std::vector<std::string> want;
    std::stringstream ss(options.positions);
    for (std::string part; std::getline(ss, part, ',');) want.push_back(trimCell(part));
    if (want.size() != 3) throw errorf("positions: '", options.positions, "' must name three columns (x,y,z)");
    int* axes[3] = {&c.x, &c.y, &c.z};
    for (int a = 0; a < 3; ++a) {
      *axes[a] = find(want[size_t(a)]);
      if (*axes[a] < 0) throw errorf("'", source, "' has no column '", want[size_t(a)], "' (positions)");
    }
  } else {
    // x, y, z in any case; else a position triple (Points:0..2, position_x, ...).
    for (size_t i = 0; i < names.size(); ++i) {
      const std::string l = lower(names[i]);
      if (l == "x") c.x = int(i);
      if (l == "y") c.y = int(i);
      if (l == "z") c.z = int(i);
    }
    if (c.x < 0 || c.y < 0 || c.z < 0) {
      c.x = c.y = c.z = -1;
      for (size_t i = 0; i < names.size(); ++i) {
        const auto [base, comp] = vectorPart(names[i]);
        const std::string l = lower(base);
        if (comp >= 0 && (l == "points" || l == "point" || l == "position" || l == "positions" || l == "pos" || l == "coords"))
          (comp == 0 ? c.x : comp == 1 ? c.y : c.z) = int(i);
      }
    }
    if (c.x < 0 || c.y < 0 || c.z < 0)
      throw errorf("'", source, "': no position columns (x, y, z, or Points:0..2; or name them with 'positions')");
  }
  used[size_t(c.x)] = used[size_t(c.y)] = used[size_t(c.z)] = true;
  for (size_t i = 0; i < names.size(); ++i) {
    if (used[i]) continue;
    const std::string l = lower(names[i]);
    if (c.time < 0 && (l == "time" || l == "t" || l == "step" || l == "timestep" || l == "time_step" || l == "frame")) {
      c.time = int(i), used[i] = true;
    } else if (c.id < 0 && (l == "id" || l == "ids" || l == "particle_id" || l == "pid" || l == "track" || l == "track_id")) {
      c.id = int(i), used[i] = true;
    }
  }
  // Vector triples, then scalars, in header order.
  std::map<std::string, std::array<int, 3>> triples;
  for (size_t i = 0; i < names.size(); ++i) {
    if (used[i]) continue;
    const auto [base, comp] = vectorPart(names[i]);
    if (comp < 0 || base.empty()) continue;
    auto& t = triples.try_emplace(base, std::array<int, 3>{-1, -1, -1}).first->second;
    t[size_t(comp)] = int(i);
  }
  for (size_t i = 0; i < names.size(); ++i) {
    if (used[i]) continue;
    const auto [base, comp] = vectorPart(names[i]);
    const auto t = comp >= 0 ? triples.find(base) : triples.end();
    if (t != triples.end() && t->second[0] >= 0 && t->second[1] >= 0 && t->second[2] >= 0) {
      // The triple's first column in header order: the vector takes all three.
      for (int k = 0; k < 3; ++k) used[size_t(t->second[size_t(k)])] = true;
      c.attrs.push_back({base, t->second, 3});
      continue;
    }
    used[i] = true;
    c.attrs.push_back({names[i], {int(i), -1, -1}, 1});
  }
  return c;
}

bool parseCell(std::string_view s, double& v) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  if (s.size() >= 2 && s.front() == '"' && s.back() == '"') s = s.substr(1, s.size() - 2);
  if (s.empty()) {
    v = std::numeric_limits<double>::quiet_NaN();
    return true;
  }
  if (s.front() == '+') s.remove_prefix(1);
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

}  // namespace

PointSet readPointCsv(const std::string& text, const std::string& source, const PointSetOptions& options,
                      const LoadOptions& load) {
  std::string_view rest(text);
  // Skips blank lines and lines starting with '#'.
  size_t lineNo = 0;
  const auto nextLine = [&](std::string_view& line) {
    while (!rest.empty()) {
      const size_t nl = rest.find('\n');
      line = rest.substr(0, nl);
      rest = nl == std::string_view::npos ? std::string_view() : rest.substr(nl + 1);
      ++lineNo;
      if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
      size_t k = 0;
      while (k < line.size() && (line[k] == ' ' || line[k] == '\t')) ++k;
      if (k == line.size() || line[k] == '#') continue;
      return true;
    }
    return false;
  };
  std::string_view header;
  if (!nextLine(header)) throw errorf("'", source, "' is empty (a CSV file needs a header row)");
  if (header.size() >= 3 && header.substr(0, 3) == "\xEF\xBB\xBF") header.remove_prefix(3);  // UTF-8 BOM
  const auto countOf = [&](char c) { return std::count(header.begin(), header.end(), c); };
  const char sep = countOf(',') > 0 ? ',' : countOf(';') > 0 ? ';' : countOf('\t') > 0 ? '\t' : ',';
  std::vector<std::string_view> cells;
  splitLine(header, sep, cells);
  std::vector<std::string> names;
  for (std::string_view c : cells) names.push_back(trimCell(c));
  {
    double probe = 0.0;
    if (!names.empty() && parseCell(cells[0], probe) && !names[0].empty())
      throw errorf("'", source, "': the first row is numbers; a CSV point file needs a header row (x,y,z,...)");
  }
  if (names.size() > 4096) throw errorf("'", source, "': ", names.size(), " columns, more than 4096");
  const CsvColumns cols = csvColumns(names, options, source);
  // Rows: one pass into columns of doubles (rows are counted from the text's size first, so
  // the budget is checked before the columns grow).
  const uint64_t budget = load.budget();
  const uint64_t bytesPerRow = names.size() * 8;
  std::vector<std::vector<double>> columns(names.size());
  std::string_view line;
  uint64_t rows = 0;
  std::vector<double> row(names.size());
  while (nextLine(line)) {
    splitLine(line, sep, cells);
    if (cells.size() != names.size())
      throw errorf("'", source, "' line ", lineNo, ": ", cells.size(), " cells, the header has ", names.size(), " columns");
    for (size_t c = 0; c < cells.size(); ++c)
      if (!parseCell(cells[c], row[c]))
        throw errorf("'", source, "' line ", lineNo, ", column '", names[c], "': '", trimCell(cells[c]).substr(0, 40),
                     "' is not a number");
    if ((rows + 1) * bytesPerRow * 2 > budget)
      throw BudgetError(errorf("'", source, "': more rows than the memory budget of ", formatBytes(budget), " holds").what());
    if (rows >= uint64_t(PointSet::kMaxCount) * 4)
      throw errorf("'", source, "': more than ", uint64_t(PointSet::kMaxCount) * 4, " rows");
    for (size_t c = 0; c < cells.size(); ++c) columns[c].push_back(row[c]);
    ++rows;
  }
  if (rows == 0) throw errorf("'", source, "' has a header and no rows");
  // Rows to steps by the time column (sorted times), else one step.
  std::vector<double> times;
  if (cols.time >= 0) {
    times = columns[size_t(cols.time)];
    for (size_t r = 0; r < times.size(); ++r)
      if (!std::isfinite(times[r])) throw errorf("'", source, "': row ", r + 1, " has no finite '", names[size_t(cols.time)], "'");
    std::sort(times.begin(), times.end());
    times.erase(std::unique(times.begin(), times.end()), times.end());
    if (times.size() > size_t(PointSet::kMaxSteps))
      throw errorf("'", source, "': ", times.size(), " distinct times, more than ", PointSet::kMaxSteps);
  } else {
    times = {0.0};
  }
  std::vector<PointStep> steps(times.size());
  for (size_t s = 0; s < steps.size(); ++s) {
    steps[s].time = times[s];
    for (const auto& a : cols.attrs) steps[s].attributes.push_back({a.name, a.components, {}});
  }
  for (size_t r = 0; r < rows; ++r) {
    const size_t s = cols.time < 0 ? 0
                                   : size_t(std::lower_bound(times.begin(), times.end(), columns[size_t(cols.time)][r]) - times.begin());
    PointStep& st = steps[s];
    st.xyz.push_back(float(columns[size_t(cols.x)][r]));
    st.xyz.push_back(float(columns[size_t(cols.y)][r]));
    st.xyz.push_back(float(columns[size_t(cols.z)][r]));
    if (cols.id >= 0) {
      const double id = columns[size_t(cols.id)][r];
      if (!(id == std::floor(id)) || std::abs(id) > 9e15)
        throw errorf("'", source, "': row ", r + 1, ": '", names[size_t(cols.id)], "' ", id, " is not an integer id");
      st.ids.push_back(int64_t(id));
    }
    for (size_t a = 0; a < cols.attrs.size(); ++a)
      for (int k = 0; k < cols.attrs[a].components; ++k)
        st.attributes[a].values.push_back(float(columns[size_t(cols.attrs[a].cols[size_t(k)])][r]));
  }
  columns.clear();
  for (const PointStep& st : steps)
    for (size_t i = 0; i < st.xyz.size(); ++i)
      if (std::isinf(st.xyz[i])) throw errorf("'", source, "': a position is infinite (time ", st.time, ")");
  std::vector<std::string> notes;
  if (cols.time >= 0) notes.push_back("steps from column '" + names[size_t(cols.time)] + "'");
  if (cols.id >= 0) notes.push_back("particles matched by column '" + names[size_t(cols.id)] + "'");
  return assemblePointSet(source, std::move(steps), std::move(notes));
}

// ---------------------------------------------------------------------------------------
// Files

namespace {

std::string readText(const std::string& path, const LoadOptions& load) {
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) throw errorf("cannot open '", path, "': ", ec.message());
  if (size * 2 > load.budget())
    throw BudgetError(errorf("'", path, "': ", formatBytes(size), " of text, over the memory budget of ",
                             formatBytes(load.budget()))
                          .what());
  std::ifstream in(path, std::ios::binary);
  if (!in) throw errorf("cannot open '", path, "'");
  std::string text(size, '\0');
  in.read(text.data(), std::streamsize(size));
  if (!in) throw errorf("'", path, "': read failed");
  return text;
}

// ParaView's file series: {"file-series-version": "1.0", "files": [{"name": "a.vtp", "time": 0}, ...]}.
PointSet readVtpSeries(const std::string& path, const LoadOptions& load) {
  nlohmann::json j;
  try {
    const std::string text = readText(path, load);
    checkJsonNesting(text);
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw errorf("'", path, "' is not valid JSON: ", e.what());
  }
  JsonObject root(j, "");
  root.optString("file-series-version", 16);
  std::vector<PointStep> steps;
  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  std::error_code ec;
  const std::filesystem::path dirCanon = std::filesystem::canonical(dir.empty() ? "." : dir, ec);
  std::vector<std::string> notes;
  uint64_t bytes = 0;
  try {
    for (JsonObject& f : root.objects("files", size_t(PointSet::kMaxSteps))) {
      const std::string name = f.string("name", 1024);
      const double time = f.number("time");
      f.finish();
      // Members lie beside the series or below it: no absolute paths, no "..", no symlink out.
      const std::filesystem::path rel(name);
      if (rel.is_absolute() || name.find("..") != std::string::npos)
        throw errorf("'", path, "': file '", name, "' must lie beside the series (a relative name without '..')");
      const std::filesystem::path full = std::filesystem::weakly_canonical(dir / rel, ec);
      if (ec || full.string().rfind(dirCanon.string() + "/", 0) != 0)
        throw errorf("'", path, "': file '", name, "' leads out of the series' folder");
      if (!full.string().ends_with(".vtp")) throw errorf("'", path, "': file '", name, "' is not a .vtp file");
      PointStep st = readVtkPointStep(full.string(), load);
      st.time = time;
      bytes += st.xyz.size() * 4;
      for (const PointAttribute& a : st.attributes) bytes += a.values.size() * 4;
      if (bytes * 2 > load.budget())
        throw BudgetError(errorf("'", path, "': the steps need more than the memory budget of ", formatBytes(load.budget())).what());
      steps.push_back(std::move(st));
    }
    root.finish();
  } catch (const FieldError& e) {
    throw errorf("'", path, "': ", e.what());
  }
  if (steps.empty()) throw errorf("'", path, "': the series lists no files");
  notes.push_back(std::to_string(steps.size()) + " files of a series");
  return assemblePointSet(path, std::move(steps), std::move(notes));
}

}  // namespace

std::shared_ptr<const PointSet> openPointSet(const std::string& path, const PointSetOptions& options, const LoadOptions& load) {
  const std::string l = lower(path);
  const auto ends = [&](const char* e) { return l.ends_with(e); };
  if (ends(".csv") || ends(".txt")) return std::make_shared<PointSet>(readPointCsv(readText(path, load), path, options, load));
  if (ends(".h5") || ends(".hdf5")) return std::make_shared<PointSet>(readPointHdf5(path, options, load));
  if (ends(".vtp.series")) return std::make_shared<PointSet>(readVtpSeries(path, load));
  if (ends(".vtp")) {
    PointStep st = readVtkPointStep(path, load);
    return std::make_shared<PointSet>(assemblePointSet(path, {std::move(st)}, {}));
  }
  throw errorf("'", path, "': not a point set file (", kPointSetFormats, ")");
}

}  // namespace rs
