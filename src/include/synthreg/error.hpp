#pragma once
// The one exception type of the library. Its message names what failed and where
// (file, field, index) so that a CLI can print it as a one-line reason.
#include <stdexcept>
#include <string>

namespace synthreg {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
};

/// "<file>: <element>: <reason>", the form every validation error takes.
[[nodiscard]] inline Error file_error(const std::string& file, const std::string& element,
                                      const std::string& reason) {
  std::string msg = file;
  if (!element.empty()) msg += ": " + element;
  msg += ": " + reason;
  return Error(msg);
}

}  // namespace synthreg
