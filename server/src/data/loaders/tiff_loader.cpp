#include "data/loaders/tiff_loader.h"

#include <OpenImageIO/imageio.h>

#include <cstring>

#include "data/loaders/elements.h"
#include "data/volume.h"
#include "util/error.h"
#include "util/format.h"

namespace rs {

namespace {

std::optional<ElementType> elementOf(OIIO::TypeDesc t) {
  switch (t.basetype) {
    case OIIO::TypeDesc::UINT8: return ElementType::kUint8;
    case OIIO::TypeDesc::INT8: return ElementType::kInt8;
    case OIIO::TypeDesc::UINT16: return ElementType::kUint16;
    case OIIO::TypeDesc::INT16: return ElementType::kInt16;
    case OIIO::TypeDesc::UINT32: return ElementType::kUint32;
    case OIIO::TypeDesc::INT32: return ElementType::kInt32;
    case OIIO::TypeDesc::FLOAT: return ElementType::kFloat32;
    case OIIO::TypeDesc::DOUBLE: return ElementType::kFloat64;
    default: return std::nullopt;  // half, 64-bit integers
  }
}

struct Page {
  std::string file;
  int subimage;
};

}  // namespace

Volume loadTiffStack(const std::vector<std::string>& files, const std::string& where, const LoadOptions& options) {
  if (files.empty()) throw errorf(where, ": no TIFF files");
  // The pages: every subimage of a single file, or the first of each slice file.
  std::vector<Page> pages;
  OIIO::ImageSpec first;
  OIIO::ImageSpec noThumbnails;
  noThumbnails.attribute("oiio:UnassociatedAlpha", 1);
  {
    auto in = OIIO::ImageInput::open(files.front(), &noThumbnails);
    if (!in) throw errorf(where, ": ", OIIO::geterror());
    first = in->spec();
    if (files.size() == 1) {
      for (int s = 0; s < 1000000 && in->seek_subimage(s, 0); ++s) pages.push_back({files.front(), s});
    }
  }
  if (files.size() > 1)
    for (const std::string& f : files) pages.push_back({f, 0});
  if (first.width < 2 || first.height < 2) throw errorf(where, ": pages of ", first.width, " x ", first.height, " pixels (at least 2 x 2 needed)");
  if (first.depth > 1) throw errorf(where, ": volumetric TIFF pages (depth ", first.depth, ") are not read");
  if (pages.size() < 2)
    throw errorf(where, ": ", pages.size(), " page; a volume needs at least 2 (a multi-page file or a folder of slices)");
  const auto type = elementOf(first.format);
  if (!type) throw errorf(where, ": pixels of type ", first.format.c_str(), " are not read");
  const int channels = first.nchannels;
  if (channels < 1 || channels > 16) throw errorf(where, ": ", channels, " channels");
  const std::array<int64_t, 3> dims{first.width, first.height, int64_t(pages.size())};
  const uint64_t slice = uint64_t(dims[0]) * uint64_t(dims[1]);
  const uint64_t points = slice * uint64_t(dims[2]);
  const ScalarType stored = storedType(*type);
  const uint64_t total = points * uint64_t(channels) * scalarSize(stored);
  if (total > options.budget())
    throw BudgetError(where + ": the volume needs " + formatBytes(total) + ", over the memory budget of " + formatBytes(options.budget()));

  Volume vol;
  vol.setRegularGrid(dims, Vec3d(0.0), Vec3d(1.0));
  std::vector<FieldData> data;
  for (int c = 0; c < channels; ++c) data.push_back(FieldData::allocate(stored, points));
  const size_t esize = elementSize(*type);
  std::vector<uint8_t> buf(size_t(slice * uint64_t(channels) * esize));
  std::unique_ptr<OIIO::ImageInput> in;
  std::string openFile;
  for (size_t z = 0; z < pages.size(); ++z) {
    const Page& p = pages[z];
    if (!in || openFile != p.file) {
      in = OIIO::ImageInput::open(p.file, &noThumbnails);
      if (!in) throw errorf(where, ": ", OIIO::geterror());
      openFile = p.file;
    }
    if (!in->seek_subimage(p.subimage, 0)) throw errorf(where, ": cannot read page ", p.subimage, " of '", p.file, "'");
    const OIIO::ImageSpec& s = in->spec();
    if (s.width != first.width || s.height != first.height || s.nchannels != channels || s.format != first.format || s.depth > 1)
      throw errorf(where, ": page ", z, " ('", p.file, "') is ", s.width, " x ", s.height, " x ", s.nchannels, " ", s.format.c_str(),
                   "; the first is ", first.width, " x ", first.height, " x ", channels, " ", first.format.c_str());
    if (!in->read_image(p.subimage, 0, 0, channels, first.format, buf.data()))
      throw errorf(where, ": page ", z, " ('", p.file, "'): ", in->geterror());
    for (int c = 0; c < channels; ++c) {
      auto* dst = static_cast<uint8_t*>(data[size_t(c)].mutableData()) + z * slice * scalarSize(stored);
      if (channels == 1) {
        convertElements(buf.data(), *type, false, slice, stored, dst);
      } else {
        for (uint64_t i = 0; i < slice; ++i)
          convertElements(buf.data() + (i * uint64_t(channels) + uint64_t(c)) * esize, *type, false, 1, stored, dst + i * scalarSize(stored));
      }
    }
  }
  for (int c = 0; c < channels; ++c) {
    const std::string name = channels == 1 ? "intensity" : "intensity[" + std::to_string(c) + "]";
    vol.fields.push_back({name, stored, {data[size_t(c)]}});
  }
  const std::string note = conversionNote("intensity", *type);
  if (!note.empty()) vol.notes.push_back(note);
  vol.notes.push_back(files.size() == 1 ? "multi-page TIFF of " + std::to_string(pages.size()) + " pages (OpenImageIO)"
                                        : "TIFF stack of " + std::to_string(pages.size()) + " slices, in name order (OpenImageIO)");
  return vol;
}

}  // namespace rs
