// Read-only memory mapping of a whole file (POSIX mmap). Pages are read on first touch,
// so mapping a multi-GB volume costs no I/O until it is rendered.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

namespace rs {

class MappedFile {
 public:
  // Throws rs::Error naming the file and the OS error.
  static std::shared_ptr<const MappedFile> open(const std::string& path);
  ~MappedFile();
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;

  const uint8_t* data() const { return data_; }
  uint64_t size() const { return size_; }

 private:
  MappedFile() = default;
  const uint8_t* data_ = nullptr;
  uint64_t size_ = 0;
};

uint64_t fileSize(const std::string& path);  // throws rs::Error when it cannot stat
uint64_t physicalMemoryBytes();

}  // namespace rs
