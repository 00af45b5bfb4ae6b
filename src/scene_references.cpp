#include "synthreg/scene_references.hpp"

#include <system_error>

namespace synthreg {
namespace fs = std::filesystem;

namespace {

/// Whether the normalised relative path climbs out of its base (starts with `..`).
bool climbs_out(const fs::path& relative) {
  return relative.empty() || *relative.begin() == "..";
}

/// Whether `inner` (both canonical) lies in `outer` or is it.
bool lies_in(const fs::path& inner, const fs::path& outer) {
  const fs::path rel = inner.lexically_relative(outer);
  return !rel.empty() && !climbs_out(rel);
}

/// "'<path>'" (built by appending: GCC 12 warns falsely on a literal + std::string rvalue).
std::string quoted(const fs::path& path) {
  std::string out = "'";
  out += path.string();
  out += '\'';
  return out;
}

}  // namespace

std::optional<fs::path> resolve_reference(const ReferenceFolder& where, const fs::path& reference, std::string& reason) {
  const fs::path folder = fs::absolute(where.folder).lexically_normal();
  const fs::path path = fs::absolute(where.folder / reference);
  if (where.allow_outside) return path;
  if (reference.is_absolute()) {
    reason = std::string("the absolute path ") + quoted(reference) + " is not inside the scene's folder " + quoted(folder);
    return std::nullopt;
  }
  if (!lies_in(path.lexically_normal(), folder)) {
    reason = quoted(reference) + " leaves the scene's folder " + quoted(folder);
    return std::nullopt;
  }
  // A symbolic link anywhere on the way may lead out: compare where both really are.
  std::error_code ec;
  const fs::path real_folder = fs::weakly_canonical(folder, ec);
  const fs::path real_path = ec ? fs::path() : fs::weakly_canonical(path, ec);
  if (ec || !lies_in(real_path, real_folder)) {
    reason = quoted(reference) + " goes through a symbolic link that leaves the scene's folder " + quoted(folder);
    return std::nullopt;
  }
  return path;
}

const char* outside_reference_hint() {
  return "; synthgen --allow-outside-references lifts this rule";
}

}  // namespace synthreg
