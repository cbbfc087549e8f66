// Shared pieces of the libFuzzer targets (tests/fuzz): a private scratch folder per
// process, files written from fuzz input, and checks that trap on a broken invariant
// (a trap is a finding; an rs::Error is the expected answer to bad input).
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>

#include "data/data_set.h"
#include "data/summary.h"

namespace rs::fuzz {

// A folder of its own below $TMPDIR, removed at exit.
inline const std::filesystem::path& scratch() {
  static const std::filesystem::path dir = [] {
    const char* tmp = std::getenv("TMPDIR");
    std::string tmpl = std::string(tmp && *tmp ? tmp : "/tmp") + "/raystream-fuzz-XXXXXX";
    if (!mkdtemp(tmpl.data())) {
      std::perror("mkdtemp");
      std::abort();
    }
    static const std::string keep = tmpl;
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(keep, ec);
    });
    return std::filesystem::path(tmpl);
  }();
  return dir;
}

inline std::string writeFile(const std::string& name, std::string_view bytes) {
  const std::string path = (scratch() / name).string();
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), std::streamsize(bytes.size()));
  if (!out) std::abort();
  return path;
}

#define RS_FUZZ_CHECK(cond)                                                   \
  do {                                                                        \
    if (!(cond)) {                                                            \
      std::fprintf(stderr, "fuzz invariant broken: %s (%s:%d)\n", #cond,      \
                   __FILE__, __LINE__);                                       \
      __builtin_trap();                                                       \
    }                                                                         \
  } while (0)

// What a loader hands out must be usable: valid by its own checks, within the budget,
// every value readable (ranges and histograms touch each one).
template <typename T>
void mustValidate(const T& data, const char* what) {
  try {
    data.validate();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "loaded %s fails validate(): %s\n", what, e.what());
    __builtin_trap();
  }
}

inline void checkLoaded(const DataSet& d, uint64_t budget) {
  RS_FUZZ_CHECK(int(d.isVolume()) + int(d.isMesh()) + int(d.isSurface()) == 1);
  RS_FUZZ_CHECK(d.memory().total() <= budget);
  if (d.isVolume()) {
    const Volume& v = *d.volume;
    mustValidate(v, "volume");
    for (const Field& f : v.fields) {
      RS_FUZZ_CHECK(!f.steps.empty());
      for (const FieldData& s : f.steps) {
        RS_FUZZ_CHECK(int64_t(s.count()) == v.pointCount());
        (void)s.range();
      }
      (void)summarizeGridField(v, f.steps.front(), 8);
    }
  } else if (d.isSurface()) {
    const TriMesh& m = *d.surface;
    mustValidate(m, "surface");
    RS_FUZZ_CHECK(m.degenerateCount() <= m.triangles.size());
    for (const MeshField& f : m.fields) (void)summarizeValues(f.values);
  } else {
    const TetMesh& m = *d.mesh;
    mustValidate(m, "mesh");
    for (const MeshField& f : m.fields) (void)summarizeValues(f.values);
    for (const auto& n : m.neighbors)
      for (int32_t t : n) RS_FUZZ_CHECK(t >= -1 && t < int64_t(m.tets.size()));
  }
}

}  // namespace rs::fuzz
