#include "data/loaders/itk_loader.h"

// Debian generated ITK's compiler detection for GCC only ("Unsupported compiler" under clang,
// which the fuzz build uses): clang passes as GCC 12 while that header is read.
#if defined(__clang__)
#pragma clang diagnostic push
#pragma clang diagnostic ignored "-Wbuiltin-macro-redefined"
#pragma push_macro("__clang__")
#pragma push_macro("__GNUC__")
#pragma push_macro("__GNUC_MINOR__")
#undef __clang__
#undef __GNUC__
#undef __GNUC_MINOR__
#define __GNUC__ 12
#define __GNUC_MINOR__ 2
#include <itk_compiler_detection.h>
#pragma pop_macro("__GNUC_MINOR__")
#pragma pop_macro("__GNUC__")
#pragma pop_macro("__clang__")
#pragma clang diagnostic pop
#endif

#include <gdcmTrace.h>
#include <itkGDCMImageIO.h>
#include <itkGDCMSeriesFileNames.h>
#include <itkImage.h>
#include <itkImageSeriesReader.h>
#include <itkMetaImageIO.h>
#include <itkNrrdImageIO.h>
#include <itkVersion.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <mutex>
#include <optional>

#include "data/loaders/elements.h"
#include "data/loaders/tiff_loader.h"
#include "data/volume.h"
#include "util/error.h"
#include "util/format.h"

namespace rs {

namespace fs = std::filesystem;

namespace {

using itk::IOComponentEnum;

std::optional<ElementType> elementOf(IOComponentEnum c) {
  switch (c) {
    case IOComponentEnum::UCHAR: return ElementType::kUint8;
    case IOComponentEnum::CHAR: return ElementType::kInt8;
    case IOComponentEnum::USHORT: return ElementType::kUint16;
    case IOComponentEnum::SHORT: return ElementType::kInt16;
    case IOComponentEnum::UINT: return ElementType::kUint32;
    case IOComponentEnum::INT: return ElementType::kInt32;
    case IOComponentEnum::ULONG:
    case IOComponentEnum::ULONGLONG: return ElementType::kUint64;
    case IOComponentEnum::LONG:
    case IOComponentEnum::LONGLONG: return ElementType::kInt64;
    case IOComponentEnum::FLOAT: return ElementType::kFloat32;
    case IOComponentEnum::DOUBLE: return ElementType::kFloat64;
    default: return std::nullopt;
  }
}

void quietItk() {
  static std::once_flag once;
  std::call_once(once, [] {
    itk::Object::GlobalWarningDisplayOff();
    gdcm::Trace::SetError(false);  // GDCM prints its own errors and warnings otherwise
    gdcm::Trace::SetWarning(false);
    gdcm::Trace::SetDebug(false);
  });
}

std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// The world transform of an ITK image: ITK's LPS frame turned into RAS (x, y negated).
void place(Volume& vol, const std::array<int64_t, 3>& dims, const double spacing[3], const double origin[3],
           const double direction[3][3], bool medical, const std::string& where) {
  Vec3d s;
  for (int a = 0; a < 3; ++a) {
    if (!(spacing[a] > 0) || !std::isfinite(spacing[a]))
      throw errorf(where, ": spacing along ", "xyz"[a], " is ", spacing[a], "; it must be positive");
    if (!std::isfinite(origin[a])) throw errorf(where, ": the origin is not finite");
    s[a] = spacing[a];
  }
  if (!medical) {
    vol.setRegularGrid(dims, Vec3d(origin[0], origin[1], origin[2]), s);
    return;
  }
  vol.setRegularGrid(dims, Vec3d(0.0), s);
  Mat3d d;  // columns: the index axes' directions, in RAS
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 3; ++r) {
      if (!std::isfinite(direction[r][c])) throw errorf(where, ": the direction matrix is not finite");
      d[c][r] = (r < 2 ? -1.0 : 1.0) * direction[r][c];
    }
  std::string note;
  vol.worldFromGrid = rigidTransform(d, Vec3d(-origin[0], -origin[1], origin[2]), note);
  vol.space = "RAS";
  vol.unit = "mm";
  vol.notes.push_back("placed by its origin and direction (LPS, turned into RAS millimetres)" + note);
}

itk::ImageIOBase::Pointer ioFor(const std::string& path) {
  const std::string l = lower(path);
  if (l.ends_with(".nrrd") || l.ends_with(".nhdr")) return itk::NrrdImageIO::New().GetPointer();
  if (l.ends_with(".mha") || l.ends_with(".mhd")) return itk::MetaImageIO::New().GetPointer();
  if (l.ends_with(".dcm")) return itk::GDCMImageIO::New().GetPointer();
  return nullptr;
}

// Runs fn with ITK's exceptions turned into rs::Error. MetaIO and parts of ITK print their
// complaints to std::cerr: that text is caught while fn runs (one reader at a time) and becomes
// part of the error instead of the server's log.
std::mutex& cerrLock() {
  static std::mutex m;
  return m;
}

template <typename Fn>
auto guarded(const std::string& where, Fn&& fn) {
  std::lock_guard<std::mutex> lock(cerrLock());
  std::ostringstream captured;
  std::streambuf* old = std::cerr.rdbuf(captured.rdbuf());
  struct Restore {
    std::streambuf* old;
    ~Restore() { std::cerr.rdbuf(old); }
  } restore{old};
  const auto printed = [&] {
    std::string t = captured.str(), line;
    for (char c : t) line += c == '\n' ? ' ' : c;
    while (!line.empty() && line.back() == ' ') line.pop_back();
    return line.size() > 300 ? line.substr(0, 300) + "..." : line;
  };
  try {
    return fn();
  } catch (const itk::ExceptionObject& e) {
    // One line: ITK's descriptions may span several and start with "ITK ERROR: Class(0x...): ".
    std::string d;
    for (char c : std::string(e.GetDescription())) d += c == '\n' ? ' ' : c;
    const size_t tag = d.find("): ");
    if (d.starts_with("ITK ERROR: ") && tag != std::string::npos) d = d.substr(tag + 3);
    while (!d.empty() && d.back() == ' ') d.pop_back();
    const std::string p = printed();
    throw errorf(where, ": ", d.empty() ? "ITK could not read it" : d, p.empty() ? "" : " (" + p + ")");
  } catch (const std::bad_alloc&) {
    throw errorf(where, ": out of memory while reading it");
  } catch (const Error& e) {
    const std::string p = printed();
    if (p.empty()) throw;
    throw Error(std::string(e.what()) + " (" + p + ")");
  }
}

// A series (DICOM files in position order, or TIFF slices) read by ITK's series reader.
template <typename T>
Volume readSeries(const std::vector<std::string>& names, itk::ImageIOBase* io, bool medical, const std::string& where) {
  using Image = itk::Image<T, 3>;
  auto reader = itk::ImageSeriesReader<Image>::New();
  reader->SetImageIO(io);
  reader->SetFileNames(names);
  reader->Update();
  Image* img = reader->GetOutput();
  const auto size = img->GetLargestPossibleRegion().GetSize();
  std::array<int64_t, 3> dims{};
  for (int a = 0; a < 3; ++a) {
    if (size[a] < 2) throw errorf(where, ": the series has ", size[a], " points along ", "xyz"[a], " (at least 2 needed)");
    dims[size_t(a)] = int64_t(size[a]);
  }
  double spacing[3], origin[3], direction[3][3];
  for (int a = 0; a < 3; ++a) {
    spacing[a] = img->GetSpacing()[a];
    origin[a] = img->GetOrigin()[a];
    for (int b = 0; b < 3; ++b) direction[a][b] = img->GetDirection()[a][b];
  }
  Volume vol;
  place(vol, dims, spacing, origin, direction, medical, where);
  constexpr ElementType kType = std::is_same_v<T, uint8_t> ? ElementType::kUint8
                                : std::is_same_v<T, uint16_t> ? ElementType::kUint16
                                : std::is_same_v<T, int16_t> ? ElementType::kInt16 : ElementType::kFloat32;
  const uint64_t points = uint64_t(dims[0]) * uint64_t(dims[1]) * uint64_t(dims[2]);
  FieldData data = FieldData::allocate(storedType(kType), points);
  std::memcpy(data.mutableData(), img->GetBufferPointer(), data.bytes());
  vol.fields.push_back({"intensity", data.type(), {data}});
  return vol;
}

// The natural order of slice names: "s2.tif" before "s10.tif".
bool naturalLess(const std::string& a, const std::string& b) {
  size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    if (std::isdigit(static_cast<unsigned char>(a[i])) && std::isdigit(static_cast<unsigned char>(b[j]))) {
      size_t ie = i, je = j;
      while (ie < a.size() && std::isdigit(static_cast<unsigned char>(a[ie]))) ++ie;
      while (je < b.size() && std::isdigit(static_cast<unsigned char>(b[je]))) ++je;
      std::string na = a.substr(i, ie - i), nb = b.substr(j, je - j);
      na.erase(0, std::min(na.find_first_not_of('0'), na.size()));
      nb.erase(0, std::min(nb.find_first_not_of('0'), nb.size()));
      if (na.size() != nb.size()) return na.size() < nb.size();
      if (na != nb) return na < nb;
      i = ie;
      j = je;
    } else {
      if (a[i] != b[j]) return a[i] < b[j];
      ++i;
      ++j;
    }
  }
  return a.size() - i < b.size() - j;
}

bool hasDicomPreamble(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  char buf[132];
  return in.read(buf, 132) && std::memcmp(buf + 128, "DICM", 4) == 0;
}

constexpr size_t kMaxFolderFiles = 100000;

// A detached header's data file must lie in the header's folder or below it: a header inside
// the server's data root must not read files outside it ("data file: /etc/shadow",
// "ElementDataFile = ../../secret.raw").
void checkDetachedPath(const std::string& value, const char* key, const std::string& where) {
  std::string file = value;
  const size_t space = file.find_first_of(" \t");
  if (space != std::string::npos) file = file.substr(0, space);  // "name%03d.raw 1 10 1"
  if (file == "LOCAL" || file == "LIST") return;
  const std::filesystem::path p(file);
  bool up = false;
  for (const auto& part : p) up = up || part == "..";
  if (p.is_absolute() || up)
    throw errorf(where, ": its ", key, " '", file, "' lies outside the header's folder (only files beside it or below are read)");
}

// NRRD's "data file:" (a detached header, .nhdr) checked before ITK opens it.
void checkNrrdHeader(const std::string& path, const std::string& where) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  size_t read = 0;
  while (read < 64 * 1024 && std::getline(in, line)) {
    read += line.size() + 1;
    if (line.empty() || line == "\r") break;  // the end of the header
    for (const char* key : {"data file:", "datafile:"})
      if (line.rfind(key, 0) == 0) {
        std::string v = line.substr(std::strlen(key));
        while (!v.empty() && std::isspace(static_cast<unsigned char>(v.front()))) v.erase(0, 1);
        while (!v.empty() && std::isspace(static_cast<unsigned char>(v.back()))) v.pop_back();
        checkDetachedPath(v, "data file", where);
      }
  }
}

// MetaIO trusts its header: with CompressedData = True and no usable CompressedDataSize or
// ElementDataFile it asked for 2^63 bytes, NDims = -3 made it read numbers forever, and a long
// key overran a buffer (all found by fuzz_itk). The header's keys are checked here first (text lines "Key = Value" up
// to ElementDataFile).
void checkMetaImageHeader(const std::string& path, const std::string& where) {
  std::ifstream in(path, std::ios::binary);
  std::string line, dataFile;
  bool compressed = false;
  std::optional<uint64_t> compressedSize;
  size_t read = 0;
  while (read < 64 * 1024 && std::getline(in, line)) {
    read += line.size() + 1;
    // MetaIO copies keys and values into fixed buffers of 255 bytes (a 256-byte key overran one:
    // fuzz_itk): every header line must be a short "Key = Value" with a plain key.
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;  // blank
    if (line.size() > 200) throw errorf(where, ": a MetaImage header line of ", line.size(), " characters (at most 200)");
    const size_t eq = line.find('=');
    if (eq == std::string::npos) throw errorf(where, ": MetaImage header line '", line.substr(0, 40), "' is not 'Key = Value'");
    for (size_t i = 0; i < eq; ++i) {
      const unsigned char ch = static_cast<unsigned char>(line[i]);
      if (!std::isalnum(ch) && ch != '_' && ch != ' ' && ch != '\t')
        throw errorf(where, ": the MetaImage header has a key with a character ", int(ch), " (keys are letters, digits, _)");
    }
    auto trim = [](std::string t) {
      while (!t.empty() && std::isspace(static_cast<unsigned char>(t.back()))) t.pop_back();
      size_t b = 0;
      while (b < t.size() && std::isspace(static_cast<unsigned char>(t[b]))) ++b;
      return t.substr(b);
    };
    const std::string key = trim(line.substr(0, eq)), value = trim(line.substr(eq + 1));
    for (char c : value)
      if (static_cast<unsigned char>(c) < 0x20 && c != '\t') throw errorf(where, ": the MetaImage header's ", key, " holds control characters");
    if (key == "CompressedData") compressed = !value.empty() && (value[0] == 'T' || value[0] == 't' || value[0] == '1');  // as MetaIO reads it
    if (key == "NDims" && value != "3" && value != "4")  // MetaIO loops over NDims values: -3 never ended (fuzz_itk)
      throw errorf(where, ": NDims = ", value, "; volumes have 3 dimensions (or 4: time steps)");
    if (key == "CompressedDataSize") {
      char* end = nullptr;
      const unsigned long long n = std::strtoull(value.c_str(), &end, 10);
      if (end == value.c_str() || *end != '\0') throw errorf(where, ": CompressedDataSize '", value, "' is not a number");
      compressedSize = n;
    }
    if (key == "ElementDataFile") {
      dataFile = value;
      break;
    }
  }
  if (dataFile.empty()) throw errorf(where, ": the MetaImage header has no ElementDataFile");
  checkDetachedPath(dataFile, "ElementDataFile", where);
  if (compressed) {
    std::error_code ec;
    const std::filesystem::path data = dataFile == "LOCAL" ? std::filesystem::path(path)
                                                           : std::filesystem::path(path).parent_path() / dataFile;
    const uintmax_t size = std::filesystem::file_size(data, ec);
    if (ec) throw errorf(where, ": cannot read its data file '", data.string(), "'");
    if (compressedSize && *compressedSize > size)
      throw errorf(where, ": CompressedDataSize ", *compressedSize, " is larger than the data file (", size, " bytes)");
  }
}

}  // namespace

Volume loadItkImage(const std::string& path, const LoadOptions& options) {
  quietItk();
  const std::string where = "'" + path + "'";
  itk::ImageIOBase::Pointer io = ioFor(path);
  if (!io) throw errorf(where, ": not an ITK image file (.nrrd, .nhdr, .mha, .mhd, .dcm)");
  const bool medical = true;
  if (lower(path).ends_with(".mha") || lower(path).ends_with(".mhd")) checkMetaImageHeader(path, where);
  if (lower(path).ends_with(".nrrd") || lower(path).ends_with(".nhdr")) checkNrrdHeader(path, where);
  return guarded(where, [&] {
    if (!io->CanReadFile(path.c_str())) throw errorf(where, ": ITK's ", io->GetNameOfClass(), " cannot read it");
    io->SetFileName(path);
    io->ReadImageInformation();
    const unsigned n = io->GetNumberOfDimensions();
    if (n < 3 || n > 4) throw errorf(where, ": a ", n, "D image; volumes have 3 dimensions (or 4: time steps)");
    const auto type = elementOf(io->GetComponentType());
    if (!type) throw errorf(where, ": component type ", itk::ImageIOBase::GetComponentTypeAsString(io->GetComponentType()), " is not read");
    const unsigned comps = io->GetNumberOfComponents();
    if (comps < 1 || comps > 16) throw errorf(where, ": ", comps, " components per pixel");
    std::array<int64_t, 3> dims{};
    for (unsigned a = 0; a < 3; ++a) {
      const auto d = io->GetDimensions(a);
      if (d < 2 || d > (1u << 31)) throw errorf(where, ": ", d, " points along ", "xyz"[a], " (2 to 2^31 needed)");
      dims[a] = int64_t(d);
    }
    const uint64_t steps = n == 4 ? io->GetDimensions(3) : 1;
    if (steps < 1 || steps > 100000) throw errorf(where, ": ", steps, " time steps");
    const uint64_t points = uint64_t(dims[0]) * uint64_t(dims[1]) * uint64_t(dims[2]);
    const ScalarType stored = storedType(*type);
    const uint64_t raw = points * steps * comps * elementSize(*type);
    const uint64_t total = points * steps * comps * scalarSize(stored);
    if (points > (1ull << 40) || total > options.budget() || raw > options.budget())
      throw BudgetError(where + ": the volume needs " + formatBytes(total) + ", over the memory budget of " + formatBytes(options.budget()));
    double spacing[3], origin[3], direction[3][3];
    for (unsigned a = 0; a < 3; ++a) {
      spacing[a] = io->GetSpacing(a);
      origin[a] = io->GetOrigin(a);
      const std::vector<double> col = io->GetDirection(a);
      for (unsigned r = 0; r < 3; ++r) direction[r][a] = r < col.size() ? col[r] : 0.0;
    }
    Volume vol;
    vol.source = path;
    place(vol, dims, spacing, origin, direction, medical, where);
    itk::ImageIORegion region(n);
    for (unsigned a = 0; a < n; ++a) {
      region.SetIndex(a, 0);
      region.SetSize(a, io->GetDimensions(a));
    }
    io->SetIORegion(region);
    std::vector<uint8_t> buffer(static_cast<size_t>(raw));
    io->Read(buffer.data());
    const size_t esize = elementSize(*type);
    for (unsigned c = 0; c < comps; ++c) {
      const std::string name = comps == 1 ? "intensity" : "intensity[" + std::to_string(c) + "]";
      Field f{name, stored, {}};
      for (uint64_t t = 0; t < steps; ++t) {
        FieldData data = FieldData::allocate(stored, points);
        const uint8_t* src = buffer.data() + t * points * comps * esize;
        auto* dst = static_cast<uint8_t*>(data.mutableData());
        if (comps == 1) {
          convertElements(src, *type, false, points, stored, dst);
        } else {
          for (uint64_t i = 0; i < points; ++i)
            convertElements(src + (i * comps + c) * esize, *type, false, 1, stored, dst + i * scalarSize(stored));
        }
        f.steps.push_back(std::move(data));
      }
      vol.fields.push_back(std::move(f));
    }
    const std::string note = conversionNote("intensity", *type);
    if (!note.empty()) vol.notes.push_back(note);
    vol.notes.push_back(std::string("read by ITK's ") + io->GetNameOfClass());
    vol.validate();
    return vol;
  });
}

bool isImageFolder(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return false;
  size_t looked = 0;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (++looked > 64) break;
    if (!e.is_regular_file(ec)) continue;
    const std::string l = lower(e.path().filename().string());
    if (l.ends_with(".tif") || l.ends_with(".tiff") || l.ends_with(".dcm") || hasDicomPreamble(e.path())) return true;
  }
  return false;
}

Volume loadImageFolder(const std::string& dir, const LoadOptions& options) {
  quietItk();
  const std::string where = "'" + dir + "'";
  std::vector<std::string> tiffs;
  bool dicom = false;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (!e.is_regular_file(ec)) continue;
    if (tiffs.size() > kMaxFolderFiles) throw errorf(where, ": more than ", kMaxFolderFiles, " files");
    const std::string l = lower(e.path().filename().string());
    if (l.ends_with(".tif") || l.ends_with(".tiff")) tiffs.push_back(e.path().string());
    else if (!dicom && (l.ends_with(".dcm") || hasDicomPreamble(e.path()))) dicom = true;
  }
  if (ec) throw errorf("cannot list ", where, ": ", ec.message());
  return guarded(where, [&]() -> Volume {
    std::vector<std::string> names;
    itk::ImageIOBase::Pointer io;
    std::vector<std::string> notes;
    if (dicom) {
      auto series = itk::GDCMSeriesFileNames::New();
      series->SetUseSeriesDetails(true);
      series->SetDirectory(dir);
      const std::vector<std::string>& uids = series->GetSeriesUIDs();
      if (uids.empty()) throw errorf(where, ": no DICOM series GDCM can read");
      names = series->GetFileNames(uids.front());
      size_t dicomFiles = 0;
      for (const auto& e : fs::directory_iterator(dir, ec))
        if (e.is_regular_file(ec) && (lower(e.path().filename().string()).ends_with(".dcm") || hasDicomPreamble(e.path()))) ++dicomFiles;
      if (uids.size() == 1 && dicomFiles > names.size())
        notes.push_back(std::to_string(dicomFiles - names.size()) + " DICOM file(s) in the folder not read (unreadable or not of the series)");
      if (uids.size() > 1)
        notes.push_back(std::to_string(uids.size()) + " DICOM series in the folder; the first (" + uids.front() + ") opened");
      notes.push_back("DICOM series of " + std::to_string(names.size()) + " files, sorted by position (GDCM)");
      io = itk::GDCMImageIO::New().GetPointer();
    } else {
      if (tiffs.empty()) throw errorf(where, ": no DICOM or .tif files in the folder");
      std::sort(tiffs.begin(), tiffs.end(), naturalLess);
      Volume vol = loadTiffStack(tiffs, where, options);
      vol.source = dir;
      vol.validate();
      return vol;
    }
    if (names.size() < 2) throw errorf(where, ": ", names.size(), " slice; a volume needs at least 2");
    io->SetFileName(names.front());
    io->ReadImageInformation();
    const auto type = elementOf(io->GetComponentType());
    if (!type) throw errorf(where, ": component type ", itk::ImageIOBase::GetComponentTypeAsString(io->GetComponentType()), " is not read");
    uint64_t slice = 1;
    for (unsigned a = 0; a < std::min(2u, io->GetNumberOfDimensions()); ++a) slice *= io->GetDimensions(a);
    const ScalarType stored = storedType(*type);
    const uint64_t total = slice * names.size() * scalarSize(stored);
    if (total * 2 > options.budget())
      throw BudgetError(where + ": the volume needs " + formatBytes(total) + ", over the memory budget of " + formatBytes(options.budget()));
    if (io->GetNumberOfComponents() > 1) notes.push_back(std::to_string(io->GetNumberOfComponents()) + " components per pixel: read as their luminance");
    const bool medical = true;
    Volume vol;
    switch (stored) {
      case ScalarType::kUint8: vol = readSeries<uint8_t>(names, io, medical, where); break;
      case ScalarType::kUint16: vol = readSeries<uint16_t>(names, io, medical, where); break;
      case ScalarType::kInt16: vol = readSeries<int16_t>(names, io, medical, where); break;
      case ScalarType::kFloat32: vol = readSeries<float>(names, io, medical, where); break;
    }
    vol.source = dir;
    std::string note = conversionNote("intensity", *type);
    if (dicom && (*type == ElementType::kInt32 || *type == ElementType::kUint32)) {
      // GDCM widens rescaled pixels to 32 bits (CT: stored - 1024 Hounsfield units); when the
      // values are whole and fit 16 bits they are kept in 16 bits: half the memory of float32.
      FieldData& f = vol.fields.front().steps.front();
      const float* src = f.as<float>();
      bool whole = true;
      float lo = 0, hi = 0;
      for (uint64_t i = 0; i < f.count() && whole; ++i) {
        whole = src[i] == std::floor(src[i]);
        lo = i ? std::min(lo, src[i]) : src[i];
        hi = i ? std::max(hi, src[i]) : src[i];
      }
      const std::optional<ScalarType> narrow = !whole ? std::nullopt
                                               : lo >= -32768 && hi <= 32767 ? std::optional(ScalarType::kInt16)
                                               : lo >= 0 && hi <= 65535 ? std::optional(ScalarType::kUint16)
                                                                          : std::nullopt;
      if (narrow) {
        FieldData n = FieldData::allocate(*narrow, f.count());
        convertElements(src, ElementType::kFloat32, false, f.count(), *narrow, n.mutableData());
        vol.fields.front() = {vol.fields.front().name, *narrow, {n}};
        note = std::string("rescaled values are whole numbers in ") + formatNumber(lo) + " .. " + formatNumber(hi) +
               ": stored as " + scalarName(*narrow);
      }
    }
    if (!note.empty()) notes.push_back(note);
    vol.notes.insert(vol.notes.end(), notes.begin(), notes.end());
    vol.validate();
    return vol;
  });
}

std::string itkVersion() { return itk::Version::GetITKVersion(); }

}  // namespace rs
