#include "scene_gltf_lights.hpp"

#include <cmath>
#include <numbers>

#include "synthreg/error.hpp"

namespace synthreg::gltf {

namespace {

using Json = nlohmann::json;

// A finite number, or `fallback` when the key is absent.
double number(const Json& owner, const char* key, double fallback, const std::string& file, const std::string& element) {
  const auto it = owner.find(key);
  if (it == owner.end()) return fallback;
  if (!it->is_number()) throw file_error(file, element, std::string("'") + key + "' must be a number");
  const double v = it->get<double>();
  if (!std::isfinite(v)) throw file_error(file, element, std::string("'") + key + "' is not finite");
  return v;
}

// One entry of extensions.KHR_lights_punctual.lights (KHR_lights_punctual README, "Light Shared
// Properties", "Spot"): defaults color (1,1,1), intensity 1, range infinite, inner 0, outer pi/4.
Light read_light(const Json& j, std::size_t i, const std::string& file) {
  std::string element = "KHR_lights_punctual light " + std::to_string(i);
  if (!j.is_object()) throw file_error(file, element, "must be an object");
  Light l;
  if (const auto name = j.find("name"); name != j.end() && name->is_string()) l.name = name->get<std::string>();
  if (l.name.empty()) l.name = "light[" + std::to_string(i) + "]";
  else element += " '" + l.name + "'";
  const auto type = j.find("type");
  if (type == j.end() || !type->is_string()) throw file_error(file, element, "'type' must be a string");
  const std::string t = type->get<std::string>();
  if (t == "directional") l.type = LightType::kDirectional;
  else if (t == "point") l.type = LightType::kPoint;
  else if (t == "spot") l.type = LightType::kSpot;
  else throw file_error(file, element, "'type' '" + t.substr(0, 40) + "' is not directional, point or spot");
  if (const auto c = j.find("color"); c != j.end()) {
    if (!c->is_array() || c->size() != 3) throw file_error(file, element, "'color' must be 3 numbers");
    for (std::size_t k = 0; k < 3; ++k) {
      if (!(*c)[k].is_number()) throw file_error(file, element, "'color' must be 3 numbers");
      const double v = (*c)[k].get<double>();
      if (!std::isfinite(v) || v < 0) throw file_error(file, element, "'color' must be finite and >= 0");
      l.color[static_cast<Eigen::Index>(k)] = static_cast<float>(v);
    }
  }
  const double intensity = number(j, "intensity", 1.0, file, element);
  if (intensity < 0) throw file_error(file, element, "'intensity' must be >= 0");
  l.intensity = static_cast<float>(intensity);
  if (j.contains("range")) {
    if (l.type == LightType::kDirectional) throw file_error(file, element, "'range' is not defined for a directional light");
    const double range = number(j, "range", 0.0, file, element);
    if (!(range > 0)) throw file_error(file, element, "'range' must be > 0");
    l.range = static_cast<float>(range);
  }
  const auto spot = j.find("spot");
  if (l.type == LightType::kSpot) {
    const Json empty = Json::object();
    const Json& s = spot != j.end() ? *spot : empty;
    if (!s.is_object()) throw file_error(file, element, "'spot' must be an object");
    const double inner = number(s, "innerConeAngle", 0.0, file, element + " spot");
    const double outer = number(s, "outerConeAngle", std::numbers::pi / 4, file, element + " spot");
    if (!(inner >= 0 && inner < outer && outer <= std::numbers::pi / 2))
      throw file_error(file, element + " spot",
                       "needs 0 <= innerConeAngle < outerConeAngle <= pi/2 (got " + std::to_string(inner) + ", " +
                           std::to_string(outer) + ")");
    l.inner_cone = static_cast<float>(inner);
    l.outer_cone = static_cast<float>(outer);
  } else if (spot != j.end()) {
    throw file_error(file, element, "'spot' is only for type spot");
  }
  return l;
}

}  // namespace

PunctualLights read_punctual_lights(const Json& root, const std::string& file) {
  PunctualLights out;
  if (const auto ext = root.find("extensions"); ext != root.end() && ext->is_object()) {
    if (const auto khr = ext->find("KHR_lights_punctual"); khr != ext->end()) {
      const auto lights = khr->find("lights");
      if (!khr->is_object() || lights == khr->end() || !lights->is_array())
        throw file_error(file, "extensions.KHR_lights_punctual", "must be an object with a 'lights' array");
      for (std::size_t i = 0; i < lights->size(); ++i) out.definitions.push_back(read_light((*lights)[i], i, file));
    }
  }
  const auto nodes = root.find("nodes");
  if (nodes == root.end() || !nodes->is_array()) return out;
  out.node_light.assign(nodes->size(), -1);
  for (std::size_t n = 0; n < nodes->size(); ++n) {
    const Json& node = (*nodes)[n];
    const auto ext = node.find("extensions");
    if (ext == node.end() || !ext->is_object()) continue;
    const auto khr = ext->find("KHR_lights_punctual");
    if (khr == ext->end()) continue;
    const std::string element = "node " + std::to_string(n) + " extensions.KHR_lights_punctual";
    const auto light = khr->is_object() ? khr->find("light") : khr->end();
    if (light == khr->end() || !light->is_number_integer())
      throw file_error(file, element, "must be an object with an integer 'light'");
    const auto index = light->get<std::int64_t>();
    if (index < 0 || index >= static_cast<std::int64_t>(out.definitions.size()))
      throw file_error(file, element, "light " + std::to_string(index) + " does not exist (" +
                                          std::to_string(out.definitions.size()) + " lights)");
    out.node_light[n] = static_cast<int>(index);
  }
  return out;
}

Light place_light(const Light& definition, const Mat4d& T_world_node, const std::string& file, const std::string& node_element) {
  Light l = definition;
  l.position = T_world_node.topRightCorner<3, 1>();
  const Vec3d minus_z = -T_world_node.topLeftCorner<3, 3>().col(2);
  const double norm = minus_z.norm();
  if (!(norm > 1e-12) || !std::isfinite(norm))
    throw file_error(file, node_element, "carries light '" + l.name + "' but its transform has no -Z direction");
  l.direction = minus_z / norm;
  return l;
}

}  // namespace synthreg::gltf
