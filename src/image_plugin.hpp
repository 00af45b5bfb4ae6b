#pragma once
// Internal to synthreg_core: decoding a texture through the image plugin (image_plugin_abi.h),
// loaded with dlopen on first use from, in order: $SYNTHREG_PLUGIN_DIR, the folder
// SYNTHREG_PLUGIN_RELATIVE_DIR beside the running program (build tree and install tree alike),
// then the install tree's library folder.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace synthreg::detail {

struct DecodedImage {
  int width = 0, height = 0, channels = 0;
  bool is_float = false;
  std::vector<std::uint8_t> bytes;  ///< is_float: floats (native order); else 8-bit values
  [[nodiscard]] const float* floats() const { return reinterpret_cast<const float*>(bytes.data()); }
};

/// Decodes a file (`data` null) or memory; nullopt with `reason` on failure, including a missing plugin.
[[nodiscard]] std::optional<DecodedImage> decode_image(const std::filesystem::path& path, const std::uint8_t* data,
                                                       std::size_t size, const std::string& extension, int max_side,
                                                       std::size_t max_pixels, std::string& reason);

}  // namespace synthreg::detail
