#pragma once
// The rule that a scene's files stay in their folder: a glTF buffer or image URI, an OBJ's
// material library, a texture path may name only files inside the folder of the file that
// names them. No absolute path, no `..` that leaves the folder, no symbolic link that leads out
// of it. A tool that renders scenes from others (a shared benchmark server, CI on contributed
// scenes) must not read arbitrary files; LoadOptions::allow_outside_references lifts the rule.
#include <filesystem>
#include <optional>
#include <string>

namespace synthreg {

/// The folder a scene's references must stay in, and whether the rule is lifted.
struct ReferenceFolder {
  std::filesystem::path folder;  ///< the folder of the file that names the references
  bool allow_outside = false;
};

/// The absolute path `reference` (relative to the folder, or absolute) names, or std::nullopt
/// with `reason` saying why the rule refuses it. A refused path is never opened or stat'ed
/// beyond resolving the symbolic links on its way (which is how a link that leaves is found).
[[nodiscard]] std::optional<std::filesystem::path> resolve_reference(const ReferenceFolder& where,
                                                                     const std::filesystem::path& reference,
                                                                     std::string& reason);

/// What every refusal's message ends with: the option that lifts the rule.
[[nodiscard]] const char* outside_reference_hint();

}  // namespace synthreg
