#include "data/source.h"

#include <cctype>
#include <filesystem>

#include "data/generators/generators.h"
#include "data/label_table.h"
#include "data/loaders/hdf5_volume.h"
#include "data/loaders/itk_loader.h"
#include "data/loaders/raw_loader.h"
#include "data/loaders/tiff_loader.h"
#include "data/loaders/vdb_loader.h"
#include "data/loaders/zarr_loader.h"
#include "data/loaders/vtk_loader.h"
#include "data/mapped_file.h"
#include "util/error.h"

namespace rs {

const char* const kSupportedSources =
    "gen:NAME:SIZE, .nii, .nii.gz, .nrrd, .nhdr, .mha, .mhd, .tif / .tiff (multi-page), .h5 / .hdf5, .vdb, "
    ".vti, .vtr, .vtu, .vtk (legacy), raw + JSON sidecar (.json); folders: Zarr v2 / OME-Zarr (.zarr), "
    "DICOM series, .tif slices; triangle surfaces .stl, .obj, .ply, .vtp";

uint64_t LoadOptions::budget() const {
  return maxBytes ? maxBytes : physicalMemoryBytes() / 4 * 3;
}

DataSet openData(const std::string& spec, const LoadOptions& options) {
  if (spec.empty()) throw Error("empty data source name");
  if (isGeneratorSpec(spec)) return generate(spec, options);

  std::string lower = spec;
  for (char& c : lower) c = char(std::tolower(static_cast<unsigned char>(c)));
  const auto ends = [&](const char* ext) { return lower.ends_with(ext); };
  std::error_code ec;
  if (!std::filesystem::exists(spec, ec))
    throw errorf("data file '", spec, "' does not exist");
  DataSet out;
  if (std::filesystem::is_directory(spec, ec)) {
    if (isZarrFolder(spec)) out.volume = std::make_shared<Volume>(loadZarr(spec, options));
    else if (isImageFolder(spec)) out.volume = std::make_shared<Volume>(loadImageFolder(spec, options));
    else
      throw errorf("folder '", spec, "' is neither a Zarr store (.zarray / .zgroup) nor a folder of DICOM or .tif files");
  } else if (!std::filesystem::is_regular_file(spec, ec)) {
    throw errorf("data source '", spec, "' is not a regular file");
  } else if (ends(".nrrd") || ends(".nhdr") || ends(".mha") || ends(".mhd") || ends(".dcm")) {
    out.volume = std::make_shared<Volume>(loadItkImage(spec, options));
  } else if (ends(".tif") || ends(".tiff")) {
    Volume v = loadTiffStack({spec}, "'" + spec + "'", options);
    v.source = spec;
    v.validate();
    out.volume = std::make_shared<Volume>(std::move(v));
  } else if (ends(".h5") || ends(".hdf5")) {
    out.volume = std::make_shared<Volume>(loadHdf5Volume(spec, options));
  } else if (ends(".vdb")) {
    out.volume = std::make_shared<Volume>(loadVdb(spec, options));
  } else if (ends(".nii") || ends(".nii.gz")) {
    out.volume = std::make_shared<Volume>(loadNifti(spec, options));
  } else if (ends(".vti") || ends(".vtr") || ends(".vtu") || ends(".vtk") || ends(".vtp")) {
    out = loadVtkFile(spec, options);
  } else if (ends(".stl") || ends(".STL") || ends(".obj") || ends(".ply")) {
    out = loadSurfaceFile(spec, options);
  } else if (ends(".json")) {
    out.volume = std::make_shared<Volume>(loadRawVolume(spec, options, &out.bricked));
  } else if (std::filesystem::exists(spec + ".json", ec)) {
    out.volume = std::make_shared<Volume>(loadRawVolume(spec + ".json", options, &out.bricked));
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

std::string readerLibraryVersions() {
  return "ITK " + itkVersion() + ", OpenVDB " + openvdbVersion() + ", HDF5 " + hdf5Version() + ", " + zarrCodecVersions();
}

}  // namespace rs
