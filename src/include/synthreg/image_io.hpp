#pragma once
// Image files: PNG (libpng) and EXR (OpenEXR), src/image_io.cpp. Buffers are raster order, channels interleaved.
// Every writer throws synthreg::Error naming the file if it cannot be written.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace synthreg {

void write_png_u8(const std::filesystem::path& path, int width, int height, int channels,
                  const std::vector<std::uint8_t>& pixels);
void write_png_u16(const std::filesystem::path& path, int width, int height, int channels,
                   const std::vector<std::uint16_t>& pixels);
/// float32 OpenEXR, ZIP compressed; `channel_names` gives the channel count.
void write_exr(const std::filesystem::path& path, int width, int height, const std::vector<std::string>& channel_names,
               const std::vector<float>& pixels);

template <class T>
struct ImageData {
  int width = 0;
  int height = 0;
  int channels = 0;
  std::vector<T> pixels;
};

[[nodiscard]] ImageData<std::uint8_t> read_image_u8(const std::filesystem::path& path);
[[nodiscard]] ImageData<std::uint16_t> read_image_u16(const std::filesystem::path& path);
[[nodiscard]] ImageData<float> read_image_float(const std::filesystem::path& path);

}  // namespace synthreg
