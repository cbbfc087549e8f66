#include "accel/tree_store.h"

#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "data/mapped_file.h"
#include "util/error.h"

namespace rs {

namespace {

constexpr char kMagic[8] = {'R', 'S', 'T', 'R', 'E', 'E', '\0', '\1'};
constexpr uint32_t kVersion = 1;
constexpr size_t kHeaderBytes = 4096;

struct Header {
  char magic[8];
  uint32_t version;
  uint32_t keyBytes;
  char kind[48];
  int32_t cells[3];
  int32_t padded[3];
  uint64_t keyCount;
  uint64_t fingerprint;
};
static_assert(sizeof(Header) <= kHeaderBytes);

uint64_t fnv(uint64_t h, const uint8_t* p, size_t n) {
  for (size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211ull;
  return h;
}

}  // namespace

BuildProgress*& currentBuildProgress() {
  thread_local BuildProgress* p = nullptr;
  return p;
}

uint64_t fieldFingerprint(const FieldData& field) {
  uint64_t h = 14695981039346656037ull;
  const uint64_t count = field.count();
  const uint8_t type = uint8_t(field.type());
  h = fnv(h, reinterpret_cast<const uint8_t*>(&count), sizeof count);
  h = fnv(h, &type, 1);
  const auto* p = static_cast<const uint8_t*>(field.data());
  const uint64_t bytes = field.bytes();
  constexpr uint64_t kWindow = 4096, kWindows = 256;
  if (bytes <= kWindow * kWindows) return fnv(h, p, size_t(bytes));
  for (uint64_t w = 0; w < kWindows; ++w) {
    const uint64_t at = (bytes - kWindow) * w / (kWindows - 1);
    h = fnv(h, p + at, kWindow);
  }
  return h;
}

std::string treeFilePath(const std::string& dir, const char* kind, ScalarType type, uint64_t fingerprint) {
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(fingerprint));
  return (std::filesystem::path(dir) / (std::string(kind) + "-" + scalarName(type) + "-" + hex + ".tree")).string();
}

std::optional<TreeFile> loadTreeFile(const std::string& path, const char* kind, uint32_t keyBytes, uint64_t fingerprint,
                                     const std::array<int32_t, 3>& cells, std::string* why) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    if (why) *why = "absent";
    return std::nullopt;
  }
  std::shared_ptr<const MappedFile> file;
  try {
    file = MappedFile::open(path);
  } catch (const Error& e) {
    if (why) *why = e.what();
    return std::nullopt;
  }
  const auto bad = [&](const char* w) -> std::optional<TreeFile> {
    if (why) *why = w;
    return std::nullopt;
  };
  if (file->size() < kHeaderBytes) return bad("shorter than its header");
  Header h;
  std::memcpy(&h, file->data(), sizeof h);
  if (std::memcmp(h.magic, kMagic, 8) != 0 || h.version != kVersion) return bad("not a stored tree of this version");
  h.kind[sizeof h.kind - 1] = '\0';
  if (std::strcmp(h.kind, kind) != 0 || h.keyBytes != keyBytes) return bad("another kind of tree");
  if (h.fingerprint != fingerprint) return bad("built for other data");
  for (int a = 0; a < 3; ++a) {
    if (h.cells[a] != cells[size_t(a)]) return bad("built for another grid");
    if (h.padded[a] < h.cells[a]) return bad("damaged (padded cells)");
  }
  if (h.keyCount > (file->size() - kHeaderBytes) / keyBytes || kHeaderBytes + h.keyCount * keyBytes != file->size())
    return bad("truncated or damaged (its size does not match its keys)");
  TreeFile t;
  for (int a = 0; a < 3; ++a) {
    t.cells[size_t(a)] = h.cells[a];
    t.padded[size_t(a)] = h.padded[a];
  }
  t.keyCount = h.keyCount;
  t.keys = file->data() + kHeaderBytes;
  t.owner = file;
  return t;
}

void saveTreeFile(const std::string& path, const char* kind, uint32_t keyBytes, uint64_t fingerprint,
                  const std::array<int32_t, 3>& cells, const std::array<int32_t, 3>& padded, const void* keys,
                  uint64_t keyCount) {
  std::error_code ec;
  std::filesystem::create_directories(std::filesystem::path(path).parent_path(), ec);
  const std::string tmp = path + ".tmp" + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw errorf("cannot write the stored tree '", tmp, "'");
    std::vector<char> header(kHeaderBytes, 0);
    Header h{};
    std::memcpy(h.magic, kMagic, 8);
    h.version = kVersion;
    h.keyBytes = keyBytes;
    std::snprintf(h.kind, sizeof h.kind, "%s", kind);
    for (int a = 0; a < 3; ++a) {
      h.cells[a] = cells[size_t(a)];
      h.padded[a] = padded[size_t(a)];
    }
    h.keyCount = keyCount;
    h.fingerprint = fingerprint;
    std::memcpy(header.data(), &h, sizeof h);
    out.write(header.data(), std::streamsize(header.size()));
    const auto* p = static_cast<const char*>(keys);
    const uint64_t bytes = keyCount * keyBytes;
    constexpr uint64_t kBlock = 64ull << 20;
    for (uint64_t at = 0; at < bytes; at += kBlock) out.write(p + at, std::streamsize(std::min(kBlock, bytes - at)));
    out.close();
    if (!out) {
      std::filesystem::remove(tmp, ec);
      throw errorf("cannot write the stored tree '", tmp, "' (disk full?)");
    }
  }
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw errorf("cannot store the tree as '", path, "'");
  }
}

}  // namespace rs
