#include "data/source.h"

#include <filesystem>

#include "data/generators/generators.h"
#include "data/loaders/raw_loader.h"
#include "data/loaders/vtk_loader.h"
#include "data/mapped_file.h"
#include "util/error.h"

namespace rs {

const char* const kSupportedSources =
    "gen:NAME:SIZE, .nii, .nii.gz, .vti, .vtr, .vtu, .vtk (legacy), raw + JSON sidecar (.json); "
    "triangle surfaces .stl, .obj, .ply, .vtp";

uint64_t LoadOptions::budget() const {
  return maxBytes ? maxBytes : physicalMemoryBytes() / 4 * 3;
}

DataSet openData(const std::string& spec, const LoadOptions& options) {
  if (spec.empty()) throw Error("empty data source name");
  if (isGeneratorSpec(spec)) return generate(spec, options);

  const auto ends = [&](const char* ext) { return spec.ends_with(ext); };
  std::error_code ec;
  if (!std::filesystem::exists(spec, ec))
    throw errorf("data file '", spec, "' does not exist");
  if (!std::filesystem::is_regular_file(spec, ec))
    throw errorf("data source '", spec, "' is not a regular file");

  DataSet out;
  if (ends(".nii") || ends(".nii.gz")) {
    out.volume = std::make_shared<Volume>(loadNifti(spec, options));
  } else if (ends(".vti") || ends(".vtr") || ends(".vtu") || ends(".vtk") || ends(".vtp")) {
    out = loadVtkFile(spec, options);
  } else if (ends(".stl") || ends(".STL") || ends(".obj") || ends(".ply")) {
    out = loadSurfaceFile(spec, options);
  } else if (ends(".json")) {
    out.volume = std::make_shared<Volume>(loadRawVolume(spec, options));
  } else if (std::filesystem::exists(spec + ".json", ec)) {
    out.volume = std::make_shared<Volume>(loadRawVolume(spec + ".json", options));
  } else {
    throw errorf("'", spec, "': unknown file type (supported: ", kSupportedSources,
                 "; a raw file needs a sidecar '", spec, ".json')");
  }
  return out;
}

}  // namespace rs
