#include "synthreg/file_write.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>

#include "synthreg/error.hpp"

namespace synthreg {

namespace fs = std::filesystem;

namespace {

[[noreturn]] void fail(const fs::path& path, const char* what, int err) {
  throw Error(path.string() + ": " + what + ": " + std::strerror(err));
}

// Writes `path`; errors name `shown` (the file the caller asked for).
void write_checked(const fs::path& path, const fs::path& shown, std::string_view bytes) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  if (fd < 0) fail(shown, "cannot open for writing", errno);
  const char* p = bytes.data();
  std::size_t left = bytes.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int err = n < 0 ? errno : EIO;
      ::close(fd);
      ::unlink(path.c_str());
      fail(shown, "write failed", err);
    }
    p += n;
    left -= static_cast<std::size_t>(n);
  }
  if (::close(fd) != 0) {
    const int err = errno;
    ::unlink(path.c_str());
    fail(shown, "write failed", err);
  }
}

}  // namespace

void write_file_checked(const fs::path& path, std::string_view bytes) { write_checked(path, path, bytes); }

void write_file_atomic(const fs::path& path, std::string_view bytes) {
  std::string name = ".";  // built with append: GCC 12 warns falsely (-Wrestrict) on chained "." + string + ...
  name.append(path.filename().string()).append(".tmp-").append(std::to_string(::getpid()));
  const fs::path tmp = path.parent_path() / name;
  write_checked(tmp, path, bytes);
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    fail(path, "cannot move into place", err);
  }
}

}  // namespace synthreg
