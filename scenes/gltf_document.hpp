#pragma once
// A glTF 2.0 document under construction, written as <name>.gltf (JSON), <name>.bin (one
// external buffer) and <name>_<texture>.png next to it. Output is deterministic: JSON keys
// keep insertion order, numbers are written as the shortest decimal that reads back to
// the same float, and the buffer is laid out in the order meshes were added.
#include <filesystem>
#include <string>
#include <vector>

#include "image.hpp"
#include "math.hpp"
#include "mesh.hpp"

namespace author {

struct SamplerDesc {
  bool repeat = true;    ///< REPEAT, else CLAMP_TO_EDGE
  bool nearest = false;  ///< NEAREST filtering, else (mipmapped) linear
};

struct MaterialDesc {
  std::string name;
  Vec3 base_color{1, 1, 1};  ///< linear RGB (glTF baseColorFactor)
  int texture = -1;          ///< from Document::add_texture, -1 = none
  double metallic = 0.0;
  double roughness = 0.8;
};

struct Primitive {
  MeshData mesh;
  int material = -1;
};

/// A node with glTF TRS: world = parent * T * R * S.
struct NodeDesc {
  std::string name;
  int mesh = -1;
  Vec3 translation{0, 0, 0};
  Quat rotation{};
  Vec3 scale{1, 1, 1};
};

struct SceneStats {
  std::size_t meshes = 0;
  std::size_t nodes = 0;
  std::size_t mesh_nodes = 0;
  std::size_t triangles = 0;  ///< summed over nodes, i.e. as instanced in the scene
  std::size_t unique_triangles = 0;  ///< summed over meshes, as stored in the buffer
};

class Document {
 public:
  explicit Document(std::string name);

  /// Adds a PNG texture written as "<document>_<name>.png".
  int add_texture(const std::string& name, Image image, SamplerDesc sampler = {});
  int add_material(const MaterialDesc& material);
  /// Validates the primitives (sizes, unit normals, winding that agrees with the normals)
  /// and throws std::runtime_error naming the mesh otherwise.
  int add_mesh(const std::string& name, std::vector<Primitive> primitives);
  int add_mesh(const std::string& name, MeshData mesh, int material) {
    return add_mesh(name, std::vector<Primitive>{{std::move(mesh), material}});
  }
  /// Adds a node under `parent` (-1 = a root of the scene) and returns its index.
  int add_node(const NodeDesc& node, int parent = -1);

  [[nodiscard]] const std::string& name() const { return name_; }
  [[nodiscard]] SceneStats stats() const;

  /// Writes every file into `directory` and returns their names, in writing order.
  /// Throws std::runtime_error on an I/O error.
  [[nodiscard]] std::vector<std::string> write(const std::filesystem::path& directory) const;

 private:
  struct Texture {
    std::string name;
    Image image;
    int sampler = 0;
  };
  struct Node {
    NodeDesc desc;
    std::vector<int> children;
  };

  std::string name_;
  std::vector<SamplerDesc> samplers_;
  std::vector<Texture> textures_;
  std::vector<MaterialDesc> materials_;
  std::vector<std::pair<std::string, std::vector<Primitive>>> meshes_;
  std::vector<Node> nodes_;
  std::vector<int> roots_;
};

}  // namespace author
