#pragma once
// Triangle meshes for the bundled scenes and the primitives they are built from.
// Conventions: metres, +Y up, counter-clockwise front faces, unit normals. Texture
// coordinates follow glTF: u to the right, v downwards, (0, 0) the top-left of the image.
#include <cstdint>
#include <vector>

#include "math.hpp"

namespace author {

struct MeshData {
  std::vector<Vec3> positions;
  std::vector<Vec3> normals;
  std::vector<Vec2> uvs;
  std::vector<Vec3> colors;  ///< linear RGB vertex colours; empty, or one per position
  std::vector<std::uint32_t> indices;

  [[nodiscard]] std::size_t vertex_count() const { return positions.size(); }
  [[nodiscard]] std::size_t triangle_count() const { return indices.size() / 3; }

  /// Appends `other` mapped by `transform` (positions as points, normals by the inverse transpose).
  void append(const MeshData& other, const Affine& transform = {});
  /// Sets every vertex colour (adds the COLOR_0 attribute).
  void paint(const Vec3& linear_rgb);
  /// Multiplies texture coordinates by (su, sv): repeats a texture across a face.
  void scale_uvs(double su, double sv);
};

/// How a box face is mapped to texture space.
enum class BoxUv {
  kPerFace,  ///< every face spans the whole texture [0, 1]^2
  kMetric,   ///< u, v are face coordinates in metres divided by `uv_metres` (for tiling)
};

/// Axis-aligned box centred at the origin with the given full extents. With kMetric, the
/// face coordinates are those of p + uv_origin, so boxes that will be moved by uv_origin
/// share one continuous texture layout (bricks line up across the pieces of a façade).
MeshData box(const Vec3& size, BoxUv uv = BoxUv::kPerFace, double uv_metres = 1.0, const Vec3& uv_origin = {});

/// Box with only some faces: bit 0..5 = +X, -X, +Y, -Y, +Z, -Z.
MeshData box_faces(const Vec3& size, unsigned face_mask, BoxUv uv = BoxUv::kPerFace, double uv_metres = 1.0,
                   const Vec3& uv_origin = {});

/// A convex hexahedron from its corners: 0-3 the bottom quad, 4-7 the top quad above them,
/// in the same order. Flat-shaded; each face spans the texture. Faces are oriented outwards.
MeshData hexahedron(const Vec3 (&corners)[8]);

/// A rectangle in the XY plane facing +Z, centred at the origin; the image appears upright
/// (v = 0 at +Y) when seen from +Z.
MeshData quad(double width, double height);

/// Solid of revolution about +Y. `profile` holds (radius, y) points from bottom to top;
/// a point repeated twice makes a crease (the normal is not smoothed across it). u runs
/// around the axis, v along the profile from top (v = 0) to bottom (v = 1).
MeshData lathe(const std::vector<Vec2>& profile, int segments);

/// Closed cylinder along Y from y = 0 to y = height.
MeshData cylinder(double radius, double height, int segments);

/// Closed cone along Y, base at y = 0, apex at y = height.
MeshData cone(double radius, double height, int segments);

/// UV sphere centred at the origin; u is the longitude, v runs from the north pole (0).
MeshData sphere(double radius, int segments, int rings);

/// Torus around Y: ring radius R in the XZ plane, tube radius r.
MeshData torus(double ring_radius, double tube_radius, int ring_segments, int tube_segments);

/// A flat cylinder of the given radius and thickness with its top face at y = 0 (a table top,
/// a dial, an octagonal sign with 8 segments). Texture coordinates are planar in x and z, the
/// texture spanning the diameter, so a pattern on the top face is undistorted.
MeshData disc(double radius, double thickness, int segments);

/// Replaces normals by area-weighted averages of the faces around each position; vertices
/// that share a position (UV seams) get the same normal.
void smooth_normals(MeshData& mesh);

}  // namespace author
