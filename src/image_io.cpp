// PNG through libpng and EXR through OpenEXR, directly: OpenImageIO, which used them underneath,
// costs every process that links it 0.2 s of start-up (docs/performance.md "Start-up"). The
// files are byte for byte what OpenImageIO 2.4 wrote: the same libpng settings (compression
// level 3, default filters, an oFFs and a fixed tIME chunk) and the same OpenEXR header
// (ZIP, a fixed capDate), so datasets did not change.
#include "synthreg/image_io.hpp"

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfIO.h>
#include <ImfInputFile.h>
#include <ImfOutputFile.h>
#include <ImfStringAttribute.h>
#include <png.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <limits>
#include <new>
#include <stdexcept>

#include "synthreg/error.hpp"
#include "synthreg/file_write.hpp"

namespace synthreg {

namespace fs = std::filesystem;

namespace {

constexpr int kMaxSide = 1 << 20;  // beyond any image we write
constexpr double kMaxPngBytes = 4.0 * (1ull << 30);  // decoded size: keeps a bad header from asking for terabytes

std::vector<std::uint8_t> file_bytes(const fs::path& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw Error(path.string() + ": cannot read image: " + std::strerror(errno));
  std::vector<std::uint8_t> bytes;
  std::uint8_t buffer[1 << 16];
  for (std::size_t n; (n = std::fread(buffer, 1, sizeof buffer, f)) > 0;) bytes.insert(bytes.end(), buffer, buffer + n);
  const bool failed = std::ferror(f) != 0;
  std::fclose(f);
  if (failed) throw Error(path.string() + ": cannot read image: read failed");
  return bytes;
}

// ---- PNG ------------------------------------------------------------------------------------
// libpng reports errors by longjmp: the functions that call it keep only trivially destructible
// locals between setjmp and the calls, and turn the message into an Error afterwards.

struct PngMessage {
  char text[256] = "";
};

void png_error_to_message(png_structp png, png_const_charp message) {
  auto* m = static_cast<PngMessage*>(png_get_error_ptr(png));
  std::snprintf(m->text, sizeof m->text, "%s", message);
  png_longjmp(png, 1);
}
void png_ignore_warning(png_structp, png_const_charp) {}

void png_append(png_structp png, png_bytep data, png_size_t size) {
  auto* out = static_cast<std::vector<std::uint8_t>*>(png_get_io_ptr(png));
  try {
    out->insert(out->end(), data, data + size);
  } catch (const std::bad_alloc&) {  // no exception may cross libpng's C frames
    png_error(png, "out of memory");
  }
}
void png_no_flush(png_structp) {}

struct PngSource {
  const std::uint8_t* data;
  std::size_t size, at;
};
void png_take(png_structp png, png_bytep out, png_size_t size) {
  auto* s = static_cast<PngSource*>(png_get_io_ptr(png));
  if (size > s->size - s->at) png_error(png, "file is truncated");
  std::memcpy(out, s->data + s->at, size);
  s->at += size;
}

// Encodes rows of `bytes_per_sample` (1 or 2, native-endian) samples into `out`; false with `m` on error.
bool encode_png(int width, int height, int channels, int bytes_per_sample, const std::uint8_t* pixels,
                std::vector<std::uint8_t>* out, PngMessage* m) {
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, m, png_error_to_message, png_ignore_warning);
  if (!png) return false;
  png_infop info = png_create_info_struct(png);
  if (!info || setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return false;
  }
  png_set_write_fn(png, out, png_append, png_no_flush);
  static constexpr int kColorType[] = {PNG_COLOR_TYPE_GRAY, PNG_COLOR_TYPE_GRAY_ALPHA, PNG_COLOR_TYPE_RGB, PNG_COLOR_TYPE_RGB_ALPHA};
  png_set_IHDR(png, info, static_cast<png_uint_32>(width), static_cast<png_uint_32>(height), 8 * bytes_per_sample,
               kColorType[channels - 1], PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_set_oFFs(png, info, 0, 0, PNG_OFFSET_PIXEL);
  png_time stamp{2000, 1, 1, 0, 0, 0};  // a fixed date: the same pixels give the same bytes
  png_set_tIME(png, info, &stamp);
  png_set_compression_level(png, 3);
  png_write_info(png, info);
  if (bytes_per_sample == 2 && std::endian::native == std::endian::little) png_set_swap(png);  // PNG: big-endian
  const std::size_t row = static_cast<std::size_t>(width) * static_cast<std::size_t>(channels * bytes_per_sample);
  for (int y = 0; y < height; ++y) png_write_row(png, pixels + row * static_cast<std::size_t>(y));
  png_write_end(png, info);
  png_destroy_write_struct(&png, &info);
  return true;
}

struct PngImage {
  png_uint_32 width = 0, height = 0;
  int channels = 0, bytes_per_sample = 0;
};

// Decodes `src` into `pixels` (resized by `resize`), expanding palettes, low bit depths and tRNS
// as OpenImageIO did; 16-bit samples native-endian.
template <class Resize>
bool decode_png(PngSource* src, PngImage* image, Resize* resize, PngMessage* m) {
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, m, png_error_to_message, png_ignore_warning);
  if (!png) return false;
  png_infop info = png_create_info_struct(png);
  if (!info || setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    return false;
  }
  png_set_read_fn(png, src, png_take);
  png_set_user_limits(png, kMaxSide, kMaxSide);
  png_read_info(png, info);
  png_set_expand(png);  // palette to RGB, grey below 8 bits to 8, tRNS to alpha
  if (png_get_bit_depth(png, info) == 16 && std::endian::native == std::endian::little) png_set_swap(png);
  png_set_interlace_handling(png);
  png_read_update_info(png, info);
  image->width = png_get_image_width(png, info);
  image->height = png_get_image_height(png, info);
  image->channels = png_get_channels(png, info);
  image->bytes_per_sample = png_get_bit_depth(png, info) / 8;
  const png_size_t row = png_get_rowbytes(png, info);
  if (static_cast<double>(row) * image->height > kMaxPngBytes) png_error(png, "image too large");
  std::uint8_t* pixels = (*resize)(row * image->height);
  if (!pixels) png_error(png, "out of memory");
  for (png_uint_32 y = 0; y < image->height; ++y) png_read_row(png, pixels + row * y, nullptr);
  png_read_end(png, nullptr);
  png_destroy_read_struct(&png, &info, nullptr);
  return true;
}

void check_buffer(const fs::path& path, int width, int height, int channels, std::size_t values) {
  if (width <= 0 || height <= 0 || channels < 1 || channels > 4 ||
      values != static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * static_cast<std::size_t>(channels))
    throw Error(path.string() + ": image buffer does not match " + std::to_string(width) + "x" + std::to_string(height) + "x" +
                std::to_string(channels));
}

void write_png(const fs::path& path, int width, int height, int channels, int bytes_per_sample, const void* pixels) {
  std::vector<std::uint8_t> bytes;
  PngMessage m;
  if (!encode_png(width, height, channels, bytes_per_sample, static_cast<const std::uint8_t*>(pixels), &bytes, &m))
    throw Error(path.string() + ": cannot write image: " + m.text);
  write_file_checked(path, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

// A PNG's samples as 8- or 16-bit values (a 16-bit PNG read as 8 bits is rounded, an 8-bit one
// read as 16 bits scaled by 257, as OpenImageIO converted them).
template <class T>
ImageData<T> read_png(const fs::path& path) {
  const std::vector<std::uint8_t> file = file_bytes(path);
  PngSource src{file.data(), file.size(), 0};
  PngImage image;
  PngMessage m;
  std::vector<std::uint8_t> raw;
  auto resize = [&raw](std::size_t size) -> std::uint8_t* {
    try {
      raw.resize(size);
    } catch (const std::bad_alloc&) {
      return nullptr;  // decode_png reports it through libpng
    }
    return raw.data();
  };
  if (!decode_png(&src, &image, &resize, &m)) throw Error(path.string() + ": cannot read image: " + m.text);
  ImageData<T> out;
  out.width = static_cast<int>(image.width);
  out.height = static_cast<int>(image.height);
  out.channels = image.channels;
  const std::size_t n = static_cast<std::size_t>(image.width) * image.height * static_cast<std::size_t>(image.channels);
  out.pixels.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    std::uint32_t v = image.bytes_per_sample == 2 ? std::uint32_t{reinterpret_cast<const std::uint16_t*>(raw.data())[i]} : raw[i];
    if constexpr (sizeof(T) == 1) {
      if (image.bytes_per_sample == 2) v = (v * 255u + 32767u) / 65535u;
    } else {
      if (image.bytes_per_sample == 1) v *= 257u;
    }
    out.pixels[i] = static_cast<T>(v);
  }
  return out;
}

// ---- EXR ------------------------------------------------------------------------------------

class MemoryOut : public Imf::OStream {
 public:
  MemoryOut() : Imf::OStream("memory") {}
  void write(const char c[], int n) override {
    const auto count = static_cast<std::size_t>(n);
    if (at_ + count > bytes.size()) bytes.resize(at_ + count);
    std::memcpy(bytes.data() + at_, c, count);
    at_ += count;
  }
  std::uint64_t tellp() override { return at_; }
  void seekp(std::uint64_t pos) override { at_ = pos; }
  std::vector<char> bytes;

 private:
  std::uint64_t at_ = 0;
};

class MemoryIn : public Imf::IStream {
 public:
  explicit MemoryIn(const std::vector<std::uint8_t>& bytes) : Imf::IStream("memory"), bytes_(bytes) {}
  bool read(char c[], int n) override {
    const auto count = static_cast<std::size_t>(n);
    if (count > bytes_.size() - at_) throw std::runtime_error("file is truncated");
    std::memcpy(c, bytes_.data() + at_, count);
    at_ += count;
    return at_ < bytes_.size();
  }
  std::uint64_t tellg() override { return at_; }
  void seekg(std::uint64_t pos) override {
    if (pos > bytes_.size()) throw std::runtime_error("seek past the end of the file");
    at_ = pos;
  }
  void clear() override {}

 private:
  const std::vector<std::uint8_t>& bytes_;
  std::size_t at_ = 0;
};

Imf::FrameBuffer interleaved(float* pixels, int width, const std::vector<std::string>& names) {
  Imf::FrameBuffer fb;
  const std::size_t stride = sizeof(float) * names.size();
  for (std::size_t c = 0; c < names.size(); ++c)
    fb.insert(names[c], Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(pixels + c), stride, stride * static_cast<std::size_t>(width)));
  return fb;
}

// A channel's place: R, G, B, A first (OpenImageIO's order), then the rest as the file sorts them.
int channel_rank(const std::string& name) {
  static const char* kOrder[] = {"R", "G", "B", "A"};
  for (int i = 0; i < 4; ++i)
    if (name == kOrder[i]) return i;
  return 4;
}

ImageData<float> read_exr(const fs::path& path) {
  const std::vector<std::uint8_t> file = file_bytes(path);
  try {
    MemoryIn in(file);
    Imf::InputFile exr(in, 1);
    const Imath::Box2i window = exr.header().dataWindow();
    const long long w = static_cast<long long>(window.max.x) - window.min.x + 1, h = static_cast<long long>(window.max.y) - window.min.y + 1;
    if (w <= 0 || h <= 0 || w > kMaxSide || h > kMaxSide) throw std::runtime_error("bad data window");
    std::vector<std::string> names;
    for (auto it = exr.header().channels().begin(); it != exr.header().channels().end(); ++it) names.emplace_back(it.name());
    std::stable_sort(names.begin(), names.end(), [](const std::string& a, const std::string& b) { return channel_rank(a) < channel_rank(b); });
    if (names.empty() || names.size() > 64) throw std::runtime_error("no channels, or too many");
    ImageData<float> out;
    out.width = static_cast<int>(w);
    out.height = static_cast<int>(h);
    out.channels = static_cast<int>(names.size());
    out.pixels.assign(static_cast<std::size_t>(w * h) * names.size(), 0.f);
    // The frame buffer is addressed from the data window's origin.
    float* origin = out.pixels.data() - (static_cast<std::ptrdiff_t>(window.min.y) * w + window.min.x) * static_cast<std::ptrdiff_t>(names.size());
    exr.setFrameBuffer(interleaved(origin, out.width, names));
    exr.readPixels(window.min.y, window.max.y);
    return out;
  } catch (const std::exception& e) {
    throw Error(path.string() + ": cannot read image: " + e.what());
  }
}

}  // namespace

void write_png_u8(const fs::path& path, int width, int height, int channels, const std::vector<std::uint8_t>& pixels) {
  check_buffer(path, width, height, channels, pixels.size());
  write_png(path, width, height, channels, 1, pixels.data());
}

void write_png_u16(const fs::path& path, int width, int height, int channels, const std::vector<std::uint16_t>& pixels) {
  check_buffer(path, width, height, channels, pixels.size());
  write_png(path, width, height, channels, 2, pixels.data());
}

void write_exr(const fs::path& path, int width, int height, const std::vector<std::string>& channel_names,
               const std::vector<float>& pixels) {
  check_buffer(path, width, height, static_cast<int>(channel_names.size()), pixels.size());
  MemoryOut memory;
  try {
    Imf::Header header(width, height);
    header.compression() = Imf::ZIP_COMPRESSION;
    header.insert("capDate", Imf::StringAttribute("2000:01:01 00:00:00"));  // a fixed date, as the PNG's tIME
    for (const std::string& name : channel_names) header.channels().insert(name, Imf::Channel(Imf::FLOAT));
    Imf::OutputFile exr(memory, header, 1);
    exr.setFrameBuffer(interleaved(const_cast<float*>(pixels.data()), width, channel_names));
    exr.writePixels(height);
  } catch (const std::exception& e) {
    throw Error(path.string() + ": cannot write image: " + e.what());
  }
  write_file_checked(path, std::string_view(memory.bytes.data(), memory.bytes.size()));
}

ImageData<std::uint8_t> read_image_u8(const fs::path& path) { return read_png<std::uint8_t>(path); }

ImageData<std::uint16_t> read_image_u16(const fs::path& path) { return read_png<std::uint16_t>(path); }

ImageData<float> read_image_float(const fs::path& path) {
  if (path.extension() == ".exr") return read_exr(path);
  const ImageData<std::uint16_t> png = read_png<std::uint16_t>(path);  // normalised, as OpenImageIO read integers as float
  ImageData<float> out{png.width, png.height, png.channels, std::vector<float>(png.pixels.size())};
  for (std::size_t i = 0; i < png.pixels.size(); ++i) out.pixels[i] = static_cast<float>(png.pixels[i]) / 65535.f;
  return out;
}

}  // namespace synthreg
