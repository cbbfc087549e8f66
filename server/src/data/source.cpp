#include "data/source.h"

#include <filesystem>

#include "data/generators/generators.h"
#include "data/label_table.h"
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
  if (out.volume) {
    // mricron's atlases carry their label colours and names beside them (aal.nii.lut, .txt).
    auto table = findLabelTable(spec);
    if (table) {
      auto v = std::const_pointer_cast<Volume>(out.volume);
      v->labelTable = std::move(table);
      v->notes.push_back("label table: " + std::string(v->labelTable->colors.empty() ? "" : "colours") +
                         (v->labelTable->colors.empty() || v->labelTable->names.empty() ? "" : " and ") +
                         (v->labelTable->names.empty() ? "" : std::to_string(v->labelTable->names.size()) + " names") +
                         " from the files beside it");
    }
  }
  return out;
}

}  // namespace rs
