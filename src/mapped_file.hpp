#pragma once
// A read-only memory map of a whole file (POSIX mmap), so that a large scene is parsed where it
// lies instead of being copied into memory first. Internal to synthreg_core.
#include <cstddef>
#include <filesystem>
#include <string_view>

namespace synthreg {

class MappedFile {
 public:
  /// Maps `path`; throws synthreg::Error naming it when it cannot be opened or mapped.
  explicit MappedFile(const std::filesystem::path& path);
  ~MappedFile();
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;

  [[nodiscard]] std::string_view bytes() const { return {static_cast<const char*>(data_), size_}; }

 private:
  void* data_ = nullptr;
  std::size_t size_ = 0;
};

}  // namespace synthreg
