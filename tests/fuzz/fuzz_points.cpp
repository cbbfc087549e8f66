// libFuzzer targets for the point set readers (data/point_set.h):
//   fuzz_points  an input with "<VTKFile" as a .vtp file, anything else as CSV text;
//   fuzz_hdf5    (RS_FUZZ_POINTS_HDF5) the input as an HDF5 file image (H5MD or plain layouts).
// fuzz_hdf5 runs in the long runs only (./setup.sh fuzz): Debian's HDF5 1.10 itself leaks
// and, on corrupt symbol tables, allocates gigabytes before it fails (tests/fuzz/lsan.supp);
// what it found in Raystream's code (a group cycle walked forever) is fixed and tested
// (data_tests PointSetHdf5.*). A reader must answer bad input with rs::Error; what
// it returns must be consistent (validate(), every position finite or NaN-absent, the
// level-of-detail order a permutation: counts add up).
#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>

#include "data/loaders/hdf5_volume.h"
#include "data/point_set.h"
#include "fuzz_util.h"
#include "util/error.h"

namespace {

constexpr uint64_t kBudget = 64ull << 20;

void check(const rs::PointSet& p) {
  p.validate();  // throws (a finding below) when inconsistent
  uint64_t present = 0;
  for (int s = 0; s < p.steps; ++s) present += p.present(s);
  if (present == 0 || p.memory().total() > 4 * kBudget) __builtin_trap();
  for (const rs::PointAttribute& a : p.attributes)
    if (!(a.lo <= a.hi)) __builtin_trap();
  for (int s = 0; s < p.steps; ++s)
    for (const rs::PointAttribute& a : p.attributes) {
      const std::string spec = a.components == 3 ? a.name + "[1]" : a.name;
      if (p.channel(spec, s).size() != p.count) __builtin_trap();
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string in(reinterpret_cast<const char*>(data), size);
  const rs::LoadOptions load{kBudget};
  try {
    rs::PointSet p;
#if RS_FUZZ_POINTS_HDF5
    // The same image as a volume (data/loaders/hdf5_volume.h), then as points.
    try {
      rs::DataSet d;
      d.volume = std::make_shared<rs::Volume>(rs::loadHdf5Volume("in.h5", load, &in));
      rs::fuzz::checkLoaded(d, kBudget);
    } catch (const rs::Error&) {
    }
    p = rs::readPointHdf5("in.h5", {}, load, &in);
#else
    if (in.find("<VTKFile") != std::string::npos) {
      p = *rs::openPointSet(rs::fuzz::writeFile("in.vtp", in), {}, load);
    } else {
      p = rs::readPointCsv(in, "in.csv", {}, load);
    }
#endif
    try {
      check(p);
    } catch (const rs::Error&) {
      __builtin_trap();  // a reader returned a set that does not validate
    }
  } catch (const rs::Error&) {
    return 0;
  }
  return 0;
}
