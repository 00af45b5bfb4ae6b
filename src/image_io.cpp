#include "synthreg/image_io.hpp"

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include "synthreg/error.hpp"
#include "synthreg/file_write.hpp"

namespace synthreg {

namespace {

void write_image(const std::filesystem::path& path, int width, int height, int channels, OIIO::TypeDesc type,
                 const void* data, std::size_t size_bytes, const std::vector<std::string>& names = {}) {
  const std::size_t expected = static_cast<std::size_t>(width) * static_cast<std::size_t>(height) *
                               static_cast<std::size_t>(channels) * type.size();
  if (size_bytes != expected) throw Error(path.string() + ": image buffer does not match " + std::to_string(width) + "x" + std::to_string(height));
  auto out = OIIO::ImageOutput::create(path.string());
  if (!out) throw Error(path.string() + ": cannot write image: " + OIIO::geterror());
  OIIO::ImageSpec spec(width, height, channels, type);
  if (!names.empty()) spec.channelnames = names;
  if (path.extension() == ".exr") spec.attribute("compression", "zip");
  // OIIO stamps the current time into EXR headers (capDate) unless DateTime is set: a fixed
  // value keeps the same pixels giving the same bytes.
  spec.attribute("DateTime", "2000:01:01 00:00:00");
  if (path.extension() == ".png") spec.attribute("png:compressionLevel", 3);
  // Encoded in memory and written by write_file_checked: OIIO's PNG writer does not report a
  // failed write (a full disk gave a truncated file and no error).
  std::vector<unsigned char> bytes;
  OIIO::Filesystem::IOVecOutput memory(bytes);
  const bool in_memory = out->supports("ioproxy") && out->set_ioproxy(&memory);
  if (!out->open(path.string(), spec)) throw Error(path.string() + ": cannot write image: " + out->geterror());
  if (!out->write_image(type, data)) throw Error(path.string() + ": cannot write image: " + out->geterror());
  if (!out->close()) throw Error(path.string() + ": cannot write image: " + out->geterror());
  if (in_memory) write_file_checked(path, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

template <class T>
ImageData<T> read_image(const std::filesystem::path& path, OIIO::TypeDesc type) {
  auto in = OIIO::ImageInput::open(path.string());
  if (!in) throw Error(path.string() + ": cannot read image: " + OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  ImageData<T> img;
  img.width = spec.width;
  img.height = spec.height;
  img.channels = spec.nchannels;
  img.pixels.resize(static_cast<std::size_t>(spec.width) * static_cast<std::size_t>(spec.height) *
                    static_cast<std::size_t>(spec.nchannels));
  if (!in->read_image(0, 0, 0, spec.nchannels, type, img.pixels.data()))
    throw Error(path.string() + ": cannot read image: " + in->geterror());
  return img;
}

}  // namespace

void write_png_u8(const std::filesystem::path& path, int width, int height, int channels, const std::vector<std::uint8_t>& pixels) {
  write_image(path, width, height, channels, OIIO::TypeDesc::UINT8, pixels.data(), pixels.size());
}

void write_png_u16(const std::filesystem::path& path, int width, int height, int channels, const std::vector<std::uint16_t>& pixels) {
  write_image(path, width, height, channels, OIIO::TypeDesc::UINT16, pixels.data(), pixels.size() * 2);
}

void write_exr(const std::filesystem::path& path, int width, int height, const std::vector<std::string>& channel_names,
               const std::vector<float>& pixels) {
  write_image(path, width, height, static_cast<int>(channel_names.size()), OIIO::TypeDesc::FLOAT, pixels.data(),
              pixels.size() * sizeof(float), channel_names);
}

ImageData<std::uint8_t> read_image_u8(const std::filesystem::path& path) { return read_image<std::uint8_t>(path, OIIO::TypeDesc::UINT8); }
ImageData<std::uint16_t> read_image_u16(const std::filesystem::path& path) { return read_image<std::uint16_t>(path, OIIO::TypeDesc::UINT16); }
ImageData<float> read_image_float(const std::filesystem::path& path) { return read_image<float>(path, OIIO::TypeDesc::FLOAT); }

}  // namespace synthreg
