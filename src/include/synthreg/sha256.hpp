#pragma once
#include <filesystem>
#include <string>
#include <string_view>

namespace synthreg {

/// Lower-case hex SHA-256 of a file's bytes; throws synthreg::Error if it cannot be read.
[[nodiscard]] std::string sha256_file(const std::filesystem::path& path);
/// SHA-256 of `bytes`, 64 lower-case hex digits (as sha256_file).
[[nodiscard]] std::string sha256_text(std::string_view bytes);

}  // namespace synthreg
