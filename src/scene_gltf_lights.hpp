#pragma once
// glTF KHR_lights_punctual: the document's light definitions and which node carries which.
// Internal to the glTF loader (scene_gltf.cpp); the JSON is the raw document, already checked
// for its core structure, before tinygltf parses it.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "synthreg/geometry.hpp"
#include "synthreg/scene.hpp"

namespace synthreg::gltf {

struct PunctualLights {
  std::vector<Light> definitions;  ///< extensions.KHR_lights_punctual.lights, in document order
  std::vector<int> node_light;     ///< per node: index into `definitions`, -1 = none
};

/// Reads and checks every light and node reference. Throws synthreg::Error naming the file, the
/// light (or node) index and the field: unknown type, negative or non-finite intensity, colour
/// or range, spot cones outside 0 <= inner < outer <= pi/2, a light index that does not exist.
[[nodiscard]] PunctualLights read_punctual_lights(const nlohmann::json& root, const std::string& file);

/// The light placed by its node: position = the node's world origin, direction = the node's -Z
/// axis (KHR_lights_punctual: "the light's transform is affected by the node's world scale, but
/// all properties of the light, such as range and intensity, are unaffected"). Throws when the
/// node's transform maps -Z to a zero vector.
[[nodiscard]] Light place_light(const Light& definition, const Mat4d& T_world_node, const std::string& file,
                                const std::string& node_element);

}  // namespace synthreg::gltf
