#pragma once
#include <filesystem>
#include <string>

namespace synthreg {

/// Lower-case hex SHA-256 of a file's bytes; throws synthreg::Error if it cannot be read.
[[nodiscard]] std::string sha256_file(const std::filesystem::path& path);

}  // namespace synthreg
