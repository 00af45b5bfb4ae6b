#include "synthreg/jpeg.hpp"

#include <cstring>
#include <string>

#include "synthreg/error.hpp"

// stb's implementations, private to this file (static), so they cannot meet tinygltf's copy.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wconversion"
#pragma GCC diagnostic ignored "-Wsign-conversion"
#pragma GCC diagnostic ignored "-Wdouble-promotion"
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wcast-qual"
#pragma GCC diagnostic ignored "-Wold-style-cast"
#pragma GCC diagnostic ignored "-Wpedantic"
#define STB_IMAGE_STATIC
#define STB_IMAGE_IMPLEMENTATION
#define STBI_ONLY_JPEG
#define STBI_NO_STDIO
#include <stb/stb_image.h>
#define STB_IMAGE_WRITE_STATIC
#define STB_IMAGE_WRITE_IMPLEMENTATION
#define STBI_WRITE_NO_STDIO
#include <stb/stb_image_write.h>
#pragma GCC diagnostic pop

namespace synthreg {

namespace {

void append(void* context, void* data, int size) {
  auto* out = static_cast<std::vector<std::uint8_t>*>(context);
  const auto* bytes = static_cast<const std::uint8_t*>(data);
  out->insert(out->end(), bytes, bytes + size);
}

}  // namespace

std::vector<std::uint8_t> jpeg_round_trip(const std::vector<std::uint8_t>& rgb, int w, int h, int quality) {
  if (w <= 0 || h <= 0 || rgb.size() != 3 * static_cast<std::size_t>(w) * static_cast<std::size_t>(h))
    throw Error("jpeg: " + std::to_string(rgb.size()) + " bytes for a " + std::to_string(w) + "x" + std::to_string(h) + " RGB image");
  if (quality < 1 || quality > 100) throw Error("jpeg: quality " + std::to_string(quality) + " is not in 1..100");
  std::vector<std::uint8_t> encoded;
  if (!stbi_write_jpg_to_func(append, &encoded, w, h, 3, rgb.data(), quality)) throw Error("jpeg: encoding failed");
  int dw = 0, dh = 0, channels = 0;
  stbi_uc* decoded = stbi_load_from_memory(encoded.data(), static_cast<int>(encoded.size()), &dw, &dh, &channels, 3);
  if (!decoded || dw != w || dh != h) {
    stbi_image_free(decoded);
    throw Error("jpeg: decoding the encoded image failed");
  }
  std::vector<std::uint8_t> out(rgb.size());
  std::memcpy(out.data(), decoded, out.size());
  stbi_image_free(decoded);
  return out;
}

}  // namespace synthreg
