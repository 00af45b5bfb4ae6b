#pragma once
// A triangle scene in world coordinates, as loaded from a mesh file: what the ray caster,
// the rigs and the manifest need, and nothing format-specific.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "synthreg/geometry.hpp"

namespace synthreg {

/// How a texture coordinate outside [0, 1] is mapped (glTF sampler wrap modes).
enum class Wrap : std::uint8_t { kRepeat, kClampToEdge, kMirroredRepeat };

/// An 8-bit sRGB texture with its sampler. Texels are RGBA, row 0 at the top (v = 0).
struct Texture {
  std::string name;        ///< file name or "image[i]" for diagnostics
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgba;  ///< width * height * 4, sRGB-encoded colour, linear alpha
  Wrap wrap_s = Wrap::kRepeat;
  Wrap wrap_t = Wrap::kRepeat;
  bool nearest = false;    ///< magnification filter NEAREST; otherwise bilinear
};

struct Material {
  std::string name;
  Vec4f base_color{1.f, 1.f, 1.f, 1.f};  ///< linear RGBA factor (glTF baseColorFactor)
  int base_color_texture = -1;           ///< index into Scene::textures, -1 = none
  int texcoord = 0;                      ///< which UV set the texture reads (0 or 1)
  /// glTF pbrMetallicRoughness factors in [0, 1]. Only `--shading pbr` reads them. A default
  /// material (and a mesh without one) is a rough white dielectric.
  float metallic = 0.f;
  float roughness = 1.f;                 ///< perceptual roughness; the GGX alpha is its square
  int metallic_roughness_texture = -1;   ///< linear texels: G scales roughness, B metallic; -1 = none
  int metallic_roughness_texcoord = 0;   ///< the UV set it reads (0 or 1)
  /// KHR_materials_specular specularFactor in [0, 1]: the weight of a dielectric's specular
  /// lobe (1 = glTF core; 0 = a pure Lambertian surface).
  float specular = 1.f;
};

enum class LightType : std::uint8_t { kDirectional, kPoint, kSpot };

/// A punctual light (glTF KHR_lights_punctual) placed in the world. Only `--shading pbr` uses it.
struct Light {
  std::string name;                      ///< the light's name or "light[i]", for diagnostics
  LightType type = LightType::kPoint;
  Vec3f color{1.f, 1.f, 1.f};            ///< linear RGB, finite and >= 0
  /// Point and spot: luminous intensity in candela (lm/sr); directional: illuminance in lux
  /// (lm/m^2) on a surface facing the light.
  float intensity = 1.f;
  float range = 0.f;                     ///< metres; 0 = infinite (point and spot only)
  float inner_cone = 0.f;                ///< spot: radians from the axis where the falloff begins
  float outer_cone = 0.785398163f;       ///< spot: radians from the axis where the light ends (pi/4)
  Vec3d position = Vec3d::Zero();        ///< world frame, metres (point and spot)
  Vec3d direction{0.0, 0.0, -1.0};       ///< world frame, unit: where the light shines (node -Z)
};

/// One triangle mesh placed in the world: the node transform is already applied.
struct Mesh {
  std::string name;                      ///< node / mesh name for diagnostics
  std::vector<Vec3f> positions;          ///< world frame, metres
  std::vector<Vec3f> normals;            ///< world frame, unit; empty = use geometric normals
  std::vector<Eigen::Vector2f> uv0;      ///< empty when absent
  std::vector<Eigen::Vector2f> uv1;      ///< empty when absent
  std::vector<Vec4f> colors;             ///< linear RGBA vertex colours (COLOR_0); empty = white
  std::vector<std::uint32_t> indices;    ///< 3 per triangle, all < positions.size()
  int material = -1;                     ///< index into Scene::materials, -1 = default white
  std::uint16_t instance_id = 0;         ///< 1-based, one per node; 0 is the background
  [[nodiscard]] std::size_t triangle_count() const { return indices.size() / 3; }
};

/// An analytic sphere (Embree sphere-point geometry): exact ground truth for tests and
/// procedural fixtures. Mesh files never produce these.
struct Sphere {
  Vec3f center{0.f, 0.f, 0.f};
  float radius = 1.f;
  int material = -1;
  std::uint16_t instance_id = 0;
};

struct Scene {
  std::filesystem::path source;          ///< file it came from (empty for procedural scenes)
  std::vector<Mesh> meshes;
  std::vector<Sphere> spheres;
  std::vector<Material> materials;
  std::vector<Texture> textures;
  std::vector<Light> lights;             ///< empty: `--shading pbr` uses the default lights
  std::vector<std::string> instance_names;  ///< instance_names[id - 1] is the node of instance id
  std::vector<std::string> warnings;     ///< non-fatal issues found while loading

  [[nodiscard]] Aabb bounds() const;
  [[nodiscard]] std::size_t triangle_count() const;
  /// Checks the invariants above; throws synthreg::Error naming `where` and the element.
  void validate(const std::string& where) const;
};

struct LoadOptions {
  /// A texture that cannot be found or decoded is an error unless this is set; then the
  /// material keeps its base colour and Scene::warnings says which texture was dropped.
  bool allow_missing_textures = false;
  /// Lifts the rule that a scene may name only files inside its folder (scene_references.hpp).
  bool allow_outside_references = false;
};

/// Loads a scene: .gltf / .glb through tinygltf, .ply by load_ply, every other format through assimp.
/// Throws synthreg::Error naming the file and the element on any invalid input.
[[nodiscard]] Scene load_scene(const std::filesystem::path& path, const LoadOptions& options = {});
[[nodiscard]] Scene load_gltf(const std::filesystem::path& path, const LoadOptions& options = {});
[[nodiscard]] Scene load_with_assimp(const std::filesystem::path& path, const LoadOptions& options = {});
/// PLY meshes (ASCII, binary little- and big-endian; any index type; polygons as fans), memory-
/// mapped and read in one pass; a texture a PLY names (`comment TextureFile`) is not read (warned).
[[nodiscard]] Scene load_ply(const std::filesystem::path& path, const LoadOptions& options = {});

}  // namespace synthreg
