// libFuzzer targets for the file loaders, one binary per format (RS_FUZZ_FORMAT):
//   nifti  .nii (.nii.gz when the input starts with the gzip magic), through VTK's reader
//   vtk    legacy .vtk and XML .vti / .vtr / .vtu, the extension sniffed from the content
//   raw    raw + JSON sidecar: the sidecar text, a NUL byte, then the raw bytes
//   surface  triangle surfaces: .ply ('ply' first), .vtp (<VTKFile), legacy .vtk (# vtk), .obj
//            (a line starting 'v '), else .stl (binary or ASCII)
//   zarr     a Zarr v2 array folder: the .zarray text, a NUL byte, then chunk 0.0.0's bytes (at
//            0/0/0 when the text asks for "/" separators); other chunks are absent (fill value)
//   itk      the image readers: .nrrd ('NRRD' first) and .mha (MetaImage keys) through ITK, else
//            .tif through OpenImageIO
//   vdb      OpenVDB .vdb (long runs only: OpenVDB's tree payload reading trusts the file)
// A loader must answer bad input with rs::Error (nothing else may escape, nothing may
// crash or allocate beyond the budget), and what it returns must pass checkLoaded.
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <string_view>

#include "data/source.h"
#include "fuzz_util.h"
#include "util/error.h"

namespace {

constexpr uint64_t kBudget = 64ull << 20;

std::string writeInput(std::string_view in) {
  using rs::fuzz::writeFile;
#if RS_FUZZ_FORMAT_NIFTI
  const bool gz = in.size() >= 2 && uint8_t(in[0]) == 0x1f && uint8_t(in[1]) == 0x8b;
  return writeFile(gz ? "in.nii.gz" : "in.nii", in);
#elif RS_FUZZ_FORMAT_VTK
  const std::string_view head = in.substr(0, 512);
  const char* ext = ".vtk";
  if (head.find("<VTKFile") != std::string_view::npos) {
    if (head.find("RectilinearGrid") != std::string_view::npos) ext = ".vtr";
    else if (head.find("UnstructuredGrid") != std::string_view::npos) ext = ".vtu";
    else ext = ".vti";
  }
  return writeFile(std::string("in") + ext, in);
#elif RS_FUZZ_FORMAT_RAW
  const size_t nul = in.find('\0');
  const std::string_view sidecar = in.substr(0, nul);
  const std::string_view raw = nul == std::string_view::npos ? std::string_view() : in.substr(nul + 1);
  writeFile("in.raw", raw);
  return writeFile("in.raw.json", sidecar);
#elif RS_FUZZ_FORMAT_SURFACE
  const std::string_view head = in.substr(0, 512);
  const char* ext = ".stl";
  if (head.starts_with("ply")) ext = ".ply";
  else if (head.find("<VTKFile") != std::string_view::npos) ext = ".vtp";
  else if (head.starts_with("# vtk")) ext = ".vtk";
  else if (head.starts_with("v ") || head.find("\nv ") != std::string_view::npos) ext = ".obj";
  return writeFile(std::string("in") + ext, in);
#elif RS_FUZZ_FORMAT_ZARR
  const size_t nul = in.find('\0');
  const std::string_view meta = in.substr(0, nul);
  const std::string_view c0 = nul == std::string_view::npos ? std::string_view() : in.substr(nul + 1);
  std::error_code ec;
  std::filesystem::remove_all(rs::fuzz::scratch() / "in.zarr", ec);
  std::filesystem::create_directories(rs::fuzz::scratch() / "in.zarr" / "0" / "0", ec);
  writeFile("in.zarr/.zarray", meta);
  const bool nested = meta.find("\"/\"") != std::string_view::npos;
  writeFile(nested ? "in.zarr/0/0/0" : "in.zarr/0.0.0", c0);
  return (rs::fuzz::scratch() / "in.zarr").string();
#elif RS_FUZZ_FORMAT_ITK
  const std::string_view head = in.substr(0, 256);
  const char* ext = ".tif";
  if (head.starts_with("NRRD")) ext = ".nrrd";
  else if (head.find("NDims") != std::string_view::npos || head.find("ObjectType") != std::string_view::npos) ext = ".mha";
  return writeFile(std::string("in") + ext, in);
#elif RS_FUZZ_FORMAT_VDB
  return writeFile("in.vdb", in);
#else
#error "define RS_FUZZ_FORMAT_NIFTI, VTK, RAW, SURFACE, ZARR, ITK or VDB"
#endif
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = writeInput(std::string_view(reinterpret_cast<const char*>(data), size));
  rs::DataSet d;
  try {
    d = rs::openData(path, rs::LoadOptions{kBudget});
  } catch (const rs::Error&) {
    return 0;  // the expected answer to bad input
  }
  rs::fuzz::checkLoaded(d, kBudget);
  return 0;
}
