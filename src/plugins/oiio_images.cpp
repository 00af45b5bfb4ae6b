// The image-decoding plugin (src/image_plugin_abi.h): OpenImageIO's readers behind a C interface,
// built as a module that the core library loads only when a texture needs it.
#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>

#include "../image_plugin_abi.h"

namespace {

void say(char* reason, std::size_t size, const std::string& text) {
  if (reason && size) std::snprintf(reason, size, "%s", text.c_str());
}

int decode(OIIO::ImageInput& in, int max_side, unsigned long long max_pixels, SynthregDecodedImage* out, char* reason,
           std::size_t reason_size) {
  const OIIO::ImageSpec& spec = in.spec();
  if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0 || spec.width > max_side || spec.height > max_side ||
      static_cast<unsigned long long>(spec.width) * static_cast<unsigned long long>(spec.height) > max_pixels) {
    say(reason, reason_size,
        "unsupported image size " + std::to_string(spec.width) + "x" + std::to_string(spec.height) + "x" + std::to_string(spec.nchannels));
    return 0;
  }
  const bool linear = spec.format.is_floating_point();
  const std::size_t values = static_cast<std::size_t>(spec.width) * static_cast<std::size_t>(spec.height) * static_cast<std::size_t>(spec.nchannels);
  void* pixels = std::malloc(values * (linear ? sizeof(float) : 1));
  if (!pixels) {
    say(reason, reason_size, "out of memory");
    return 0;
  }
  if (!in.read_image(0, 0, 0, spec.nchannels, linear ? OIIO::TypeDesc::FLOAT : OIIO::TypeDesc::UINT8, pixels)) {
    std::free(pixels);
    say(reason, reason_size, "cannot decode the image: " + in.geterror());
    return 0;
  }
  *out = SynthregDecodedImage{spec.width, spec.height, spec.nchannels, linear ? 1 : 0, pixels};
  return 1;
}

}  // namespace

extern "C" {

int synthreg_image_abi(void) { return SYNTHREG_IMAGE_PLUGIN_ABI; }

int synthreg_image_decode(const char* path, const unsigned char* data, size_t size, const char* extension, int max_side,
                          unsigned long long max_pixels, SynthregDecodedImage* out, char* reason, size_t reason_size) {
  try {
    if (!data) {
      auto in = OIIO::ImageInput::open(path);
      if (!in) {
        say(reason, reason_size, "cannot open the image: " + OIIO::geterror());
        return 0;
      }
      return decode(*in, max_side, max_pixels, out, reason, reason_size);
    }
    OIIO::Filesystem::IOMemReader memory(data, size);  // must outlive the ImageInput
    auto in = OIIO::ImageInput::open(std::string("embedded.") + extension, nullptr, &memory);
    if (!in) {
      say(reason, reason_size, "cannot open the embedded image: " + OIIO::geterror());
      return 0;
    }
    return decode(*in, max_side, max_pixels, out, reason, reason_size);
  } catch (const std::exception& e) {  // nothing may leave a C interface
    say(reason, reason_size, std::string("cannot decode the image: ") + e.what());
    return 0;
  } catch (...) {
    say(reason, reason_size, "cannot decode the image: unknown error");
    return 0;
  }
}

void synthreg_image_free(SynthregDecodedImage* image) {
  if (!image) return;
  std::free(image->pixels);
  image->pixels = nullptr;
}

}  // extern "C"
