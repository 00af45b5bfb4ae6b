#include "image_plugin.hpp"

#include <dlfcn.h>

#include <cstdlib>
#include <cstring>
#include <mutex>
#include <system_error>

#include "image_plugin_abi.h"

namespace synthreg::detail {

namespace fs = std::filesystem;

namespace {

constexpr const char* kPluginFile = "libsynthreg_oiio_images.so";

struct Plugin {
  decltype(&synthreg_image_decode) decode = nullptr;
  decltype(&synthreg_image_free) release = nullptr;
  std::string error;  ///< why it could not be loaded
};

std::vector<fs::path> plugin_folders() {
  std::vector<fs::path> folders;
  if (const char* dir = std::getenv("SYNTHREG_PLUGIN_DIR"); dir && *dir) folders.emplace_back(dir);
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) folders.push_back((exe.parent_path() / SYNTHREG_PLUGIN_RELATIVE_DIR).lexically_normal());
  folders.emplace_back(SYNTHREG_INSTALL_PLUGIN_DIR);
  return folders;
}

Plugin load() {
  Plugin p;
  std::string tried;
  for (const fs::path& folder : plugin_folders()) {
    const fs::path file = folder / kPluginFile;
    tried += (tried.empty() ? "" : ", ") + file.string();
    std::error_code ec;
    if (!fs::is_regular_file(file, ec)) continue;
    void* handle = ::dlopen(file.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!handle) {
      const char* why = ::dlerror();
      p.error = file.string() + ": cannot load: " + (why ? why : "unknown error");
      return p;
    }
    const auto abi = reinterpret_cast<decltype(&synthreg_image_abi)>(::dlsym(handle, "synthreg_image_abi"));
    p.decode = reinterpret_cast<decltype(&synthreg_image_decode)>(::dlsym(handle, "synthreg_image_decode"));
    p.release = reinterpret_cast<decltype(&synthreg_image_free)>(::dlsym(handle, "synthreg_image_free"));
    if (!abi || !p.decode || !p.release || abi() != SYNTHREG_IMAGE_PLUGIN_ABI) {
      p = Plugin{};
      p.error = file.string() + ": not an image plugin of this build (interface version " + std::to_string(SYNTHREG_IMAGE_PLUGIN_ABI) + ")";
    }
    return p;  // loaded for the process's lifetime
  }
  p.error = std::string("the image plugin ") + kPluginFile + " (OpenImageIO) was not found (looked for: " + tried +
            "; build the synthreg_oiio_images target or set SYNTHREG_PLUGIN_DIR)";
  return p;
}

const Plugin& plugin() {
  static std::once_flag once;
  static Plugin p;
  std::call_once(once, [] { p = load(); });
  return p;
}

}  // namespace

std::optional<DecodedImage> decode_image(const fs::path& path, const std::uint8_t* data, std::size_t size,
                                         const std::string& extension, int max_side, std::size_t max_pixels, std::string& reason) {
  const Plugin& p = plugin();
  if (!p.decode) {
    reason = p.error;
    return std::nullopt;
  }
  SynthregDecodedImage image{};
  char message[512] = "";
  if (!p.decode(data ? nullptr : path.c_str(), data, size, extension.c_str(), max_side, max_pixels, &image, message, sizeof message)) {
    reason = message;
    return std::nullopt;
  }
  DecodedImage out;
  out.width = image.width;
  out.height = image.height;
  out.channels = image.channels;
  out.is_float = image.is_float != 0;
  const std::size_t values = static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height) * static_cast<std::size_t>(image.channels);
  const auto* bytes = static_cast<const std::uint8_t*>(image.pixels);
  out.bytes.assign(bytes, bytes + values * (out.is_float ? sizeof(float) : 1));
  p.release(&image);
  return out;
}

}  // namespace synthreg::detail
