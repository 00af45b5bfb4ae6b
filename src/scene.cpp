#include "synthreg/scene.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>

#include "synthreg/error.hpp"

namespace synthreg {

Aabb Scene::bounds() const {
  Aabb box;
  for (const Mesh& mesh : meshes)
    for (const Vec3f& p : mesh.positions) box.extend(p.cast<double>());
  for (const Sphere& s : spheres) {
    box.extend((s.center.array() - s.radius).matrix().cast<double>());
    box.extend((s.center.array() + s.radius).matrix().cast<double>());
  }
  return box;
}

std::size_t Scene::triangle_count() const {
  std::size_t n = 0;
  for (const Mesh& mesh : meshes) n += mesh.triangle_count();
  return n;
}

namespace {

void check_attribute_size(const std::string& where, const Mesh& mesh, std::size_t size,
                          const char* attribute) {
  if (size != 0 && size != mesh.positions.size())
    throw file_error(where, "mesh '" + mesh.name + "'",
                     std::string(attribute) + " has " + std::to_string(size) + " entries for " +
                         std::to_string(mesh.positions.size()) + " vertices");
}

}  // namespace

namespace {

// KHR_lights_punctual's constraints: intensity >= 0, range > 0 when given, spot cones
// 0 <= inner < outer <= pi/2, a unit direction.
void validate_light(const std::string& where, std::size_t i, const Light& l) {
  const std::string element = "light " + std::to_string(i) + " '" + l.name + "'";
  if (!l.color.allFinite() || l.color.minCoeff() < 0.f) throw file_error(where, element, "color must be finite and >= 0");
  if (!std::isfinite(l.intensity) || l.intensity < 0.f) throw file_error(where, element, "intensity must be finite and >= 0");
  if (!std::isfinite(l.range) || l.range < 0.f) throw file_error(where, element, "range must be finite and > 0 (0 = infinite)");
  if (!l.position.allFinite()) throw file_error(where, element, "position is not finite");
  if (!l.direction.allFinite() || std::abs(l.direction.norm() - 1.0) > 1e-6)
    throw file_error(where, element, "direction must be a finite unit vector");
  if (l.type == LightType::kSpot &&
      !(l.inner_cone >= 0.f && l.inner_cone < l.outer_cone && l.outer_cone <= 1.5707964f))
    throw file_error(where, element, "spot cone angles must satisfy 0 <= innerConeAngle < outerConeAngle <= pi/2");
}

}  // namespace

void Scene::validate(const std::string& where) const {
  if (triangle_count() == 0 && spheres.empty()) throw file_error(where, "", "the scene has no triangles");
  for (std::size_t m = 0; m < meshes.size(); ++m) {
    const Mesh& mesh = meshes[m];
    const std::string element = "mesh '" + mesh.name + "'";
    if (mesh.indices.size() % 3 != 0)
      throw file_error(where, element, "index count " + std::to_string(mesh.indices.size()) + " is not a multiple of 3");
    for (std::size_t i = 0; i < mesh.positions.size(); ++i)
      if (!mesh.positions[i].allFinite())
        throw file_error(where, element, "vertex " + std::to_string(i) + " has a non-finite position");
    check_attribute_size(where, mesh, mesh.normals.size(), "NORMAL");
    check_attribute_size(where, mesh, mesh.uv0.size(), "TEXCOORD_0");
    check_attribute_size(where, mesh, mesh.uv1.size(), "TEXCOORD_1");
    check_attribute_size(where, mesh, mesh.colors.size(), "COLOR_0");
    for (std::size_t i = 0; i < mesh.normals.size(); ++i)
      if (!mesh.normals[i].allFinite())
        throw file_error(where, element, "normal " + std::to_string(i) + " is not finite");
    for (std::size_t i = 0; i < mesh.uv0.size(); ++i)
      if (!mesh.uv0[i].allFinite()) throw file_error(where, element, "TEXCOORD_0 " + std::to_string(i) + " is not finite");
    for (std::size_t i = 0; i < mesh.uv1.size(); ++i)
      if (!mesh.uv1[i].allFinite()) throw file_error(where, element, "TEXCOORD_1 " + std::to_string(i) + " is not finite");
    for (std::size_t i = 0; i < mesh.colors.size(); ++i)
      if (!mesh.colors[i].allFinite()) throw file_error(where, element, "COLOR_0 " + std::to_string(i) + " is not finite");
    for (std::size_t i = 0; i < mesh.indices.size(); ++i)
      if (mesh.indices[i] >= mesh.positions.size())
        throw file_error(where, element,
                         "index " + std::to_string(i) + " = " + std::to_string(mesh.indices[i]) +
                             " is out of range (" + std::to_string(mesh.positions.size()) + " vertices)");
    if (mesh.material >= static_cast<int>(materials.size()))
      throw file_error(where, element, "material " + std::to_string(mesh.material) + " does not exist");
  }
  for (std::size_t i = 0; i < spheres.size(); ++i) {
    const Sphere& s = spheres[i];
    if (!s.center.allFinite() || !std::isfinite(s.radius) || s.radius <= 0.f)
      throw file_error(where, "sphere " + std::to_string(i), "centre must be finite and radius positive");
    if (s.material >= static_cast<int>(materials.size()))
      throw file_error(where, "sphere " + std::to_string(i), "material " + std::to_string(s.material) + " does not exist");
  }
  for (std::size_t i = 0; i < materials.size(); ++i) {
    const Material& mat = materials[i];
    if (mat.base_color_texture >= static_cast<int>(textures.size()))
      throw file_error(where, "material " + std::to_string(i), "texture " + std::to_string(mat.base_color_texture) + " does not exist");
    if (mat.texcoord < 0 || mat.texcoord > 1)
      throw file_error(where, "material " + std::to_string(i), "texCoord " + std::to_string(mat.texcoord) + " is not supported (0 or 1)");
    if (!(mat.metallic >= 0.f && mat.metallic <= 1.f) || !(mat.roughness >= 0.f && mat.roughness <= 1.f) ||
        !(mat.specular >= 0.f && mat.specular <= 1.f))
      throw file_error(where, "material " + std::to_string(i), "metallic, roughness and specular must be in [0, 1]");
    if (mat.metallic_roughness_texture >= static_cast<int>(textures.size()))
      throw file_error(where, "material " + std::to_string(i),
                       "metallicRoughnessTexture " + std::to_string(mat.metallic_roughness_texture) + " does not exist");
    if (mat.metallic_roughness_texcoord < 0 || mat.metallic_roughness_texcoord > 1)
      throw file_error(where, "material " + std::to_string(i), "metallicRoughnessTexture texCoord is not supported (0 or 1)");
  }
  for (std::size_t i = 0; i < lights.size(); ++i) validate_light(where, i, lights[i]);
  for (std::size_t i = 0; i < textures.size(); ++i) {
    const Texture& t = textures[i];
    if (t.width <= 0 || t.height <= 0 ||
        t.rgba.size() != static_cast<std::size_t>(t.width) * static_cast<std::size_t>(t.height) * 4)
      throw file_error(where, "texture '" + t.name + "'", "pixel buffer does not match its size");
  }
}

Scene load_scene(const std::filesystem::path& path, const LoadOptions& options) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw file_error(path.string(), "", "no such file");
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  Scene scene = ext == ".gltf" || ext == ".glb" ? load_gltf(path, options)
                : ext == ".ply"                 ? load_ply(path, options)
                                                : load_with_assimp(path, options);
  scene.source = path;
  scene.validate(path.string());
  return scene;
}

}  // namespace synthreg
