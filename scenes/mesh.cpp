#include "mesh.hpp"

#include <array>
#include <cmath>
#include <map>
#include <tuple>
#include <utility>

namespace author {
namespace {

std::uint32_t index_of(std::size_t i) { return static_cast<std::uint32_t>(i); }

bool same(const Vec3& a, const Vec3& b) { return a.x == b.x && a.y == b.y && a.z == b.z; }

/// Appends triangle (a, b, c) unless two of its corners coincide (poles, cone apexes).
void add_triangle(MeshData& mesh, std::uint32_t a, std::uint32_t b, std::uint32_t c) {
  const auto& p = mesh.positions;
  if (same(p[a], p[b]) || same(p[b], p[c]) || same(p[c], p[a])) {
    return;
  }
  mesh.indices.insert(mesh.indices.end(), {a, b, c});
}

struct FaceFrame {
  Vec3 normal;
  Vec3 u;  ///< image right, seen from outside
  Vec3 v;  ///< image down, seen from outside
};

// Side faces have image-up along +Y; the top face reads with -Z up, the bottom with +Z up.
constexpr std::array<FaceFrame, 6> kBoxFaces{{
    {{1, 0, 0}, {0, 0, -1}, {0, -1, 0}},
    {{-1, 0, 0}, {0, 0, 1}, {0, -1, 0}},
    {{0, 1, 0}, {1, 0, 0}, {0, 0, 1}},
    {{0, -1, 0}, {1, 0, 0}, {0, 0, -1}},
    {{0, 0, 1}, {1, 0, 0}, {0, -1, 0}},
    {{0, 0, -1}, {-1, 0, 0}, {0, -1, 0}},
}};

double abs_dot(const Vec3& a, const Vec3& b) { return std::fabs(dot(a, b)); }

}  // namespace

void MeshData::append(const MeshData& other, const Affine& transform) {
  const auto base = index_of(positions.size());
  const bool had_colors = !colors.empty() || positions.empty();
  if (!other.colors.empty() && !had_colors) {
    colors.assign(positions.size(), Vec3{1, 1, 1});
  }
  for (std::size_t i = 0; i < other.positions.size(); ++i) {
    positions.push_back(transform.point(other.positions[i]));
    normals.push_back(transform.normal(other.normals[i]));
    uvs.push_back(other.uvs[i]);
  }
  if (!other.colors.empty()) {
    colors.insert(colors.end(), other.colors.begin(), other.colors.end());
  } else if (!colors.empty()) {
    colors.resize(positions.size(), Vec3{1, 1, 1});
  }
  for (const std::uint32_t i : other.indices) {
    indices.push_back(base + i);
  }
}

void MeshData::paint(const Vec3& linear_rgb) { colors.assign(positions.size(), linear_rgb); }

void MeshData::scale_uvs(double su, double sv) {
  for (Vec2& uv : uvs) {
    uv = {uv.x * su, uv.y * sv};
  }
}

MeshData box_faces(const Vec3& size, unsigned face_mask, BoxUv uv, double uv_metres, const Vec3& uv_origin) {
  MeshData mesh;
  const Vec3 half = size * 0.5;
  for (std::size_t f = 0; f < kBoxFaces.size(); ++f) {
    if ((face_mask & (1u << f)) == 0) {
      continue;
    }
    const FaceFrame& face = kBoxFaces[f];
    const double hn = abs_dot(face.normal, half), hu = abs_dot(face.u, half), hv = abs_dot(face.v, half);
    const Vec3 centre = face.normal * hn;
    const auto base = index_of(mesh.positions.size());
    // Top-left, top-right, bottom-right, bottom-left as seen from outside.
    constexpr std::array<std::array<double, 2>, 4> kCorners{{{-1, -1}, {1, -1}, {1, 1}, {-1, 1}}};
    for (const auto& c : kCorners) {
      const Vec3 p = centre + face.u * (c[0] * hu) + face.v * (c[1] * hv);
      mesh.positions.push_back(p);
      mesh.normals.push_back(face.normal);
      if (uv == BoxUv::kPerFace) {
        mesh.uvs.push_back({0.5 * (c[0] + 1.0), 0.5 * (c[1] + 1.0)});
      } else {
        mesh.uvs.push_back({dot(p + uv_origin, face.u) / uv_metres, dot(p + uv_origin, face.v) / uv_metres});
      }
    }
    mesh.indices.insert(mesh.indices.end(), {base, base + 3, base + 2, base, base + 2, base + 1});
  }
  return mesh;
}

MeshData box(const Vec3& size, BoxUv uv, double uv_metres, const Vec3& uv_origin) {
  return box_faces(size, 0x3Fu, uv, uv_metres, uv_origin);
}

MeshData hexahedron(const Vec3 (&corners)[8]) {
  constexpr int kFaces[6][4] = {{0, 1, 2, 3}, {4, 5, 6, 7}, {0, 1, 5, 4}, {1, 2, 6, 5}, {2, 3, 7, 6}, {3, 0, 4, 7}};
  Vec3 centroid;
  for (const Vec3& c : corners) {
    centroid += c / 8.0;
  }
  MeshData mesh;
  for (const auto& face : kFaces) {
    Vec3 q[4] = {corners[face[0]], corners[face[1]], corners[face[2]], corners[face[3]]};
    Vec3 n = normalize(cross(q[1] - q[0], q[2] - q[0]));
    if (dot(n, (q[0] + q[1] + q[2] + q[3]) / 4.0 - centroid) < 0.0) {
      std::swap(q[1], q[3]);
      n = -n;
    }
    const auto base = index_of(mesh.positions.size());
    constexpr Vec2 kUv[4] = {{0, 1}, {1, 1}, {1, 0}, {0, 0}};
    for (int k = 0; k < 4; ++k) {
      mesh.positions.push_back(q[k]);
      mesh.normals.push_back(n);
      mesh.uvs.push_back(kUv[k]);
    }
    mesh.indices.insert(mesh.indices.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
  }
  return mesh;
}

MeshData quad(double width, double height) {
  return box_faces({width, height, 0.0}, 1u << 4, BoxUv::kPerFace);
}

MeshData lathe(const std::vector<Vec2>& profile, int segments) {
  MeshData mesh;
  // Total arc length, for v.
  double total = 0.0;
  for (std::size_t i = 1; i < profile.size(); ++i) {
    total += std::hypot(profile[i].x - profile[i - 1].x, profile[i].y - profile[i - 1].y);
  }
  // Split at repeated points into smooth runs; each run gets its own vertex rings.
  std::size_t start = 0;
  double arc_start = 0.0;
  while (start + 1 < profile.size()) {
    std::size_t end = start + 1;
    while (end + 1 < profile.size() &&
           !(profile[end + 1].x == profile[end].x && profile[end + 1].y == profile[end].y)) {
      ++end;
    }
    // Run is profile[start..end].
    double arc = arc_start;
    std::uint32_t previous_ring = 0;
    for (std::size_t i = start; i <= end; ++i) {
      if (i > start) {
        arc += std::hypot(profile[i].x - profile[i - 1].x, profile[i].y - profile[i - 1].y);
      }
      // Profile tangent: the average of the adjacent segment directions inside the run.
      Vec2 tangent{0, 0};
      if (i > start) {
        const double dx = profile[i].x - profile[i - 1].x, dy = profile[i].y - profile[i - 1].y;
        const double n = std::hypot(dx, dy);
        tangent = {tangent.x + dx / n, tangent.y + dy / n};
      }
      if (i < end) {
        const double dx = profile[i + 1].x - profile[i].x, dy = profile[i + 1].y - profile[i].y;
        const double n = std::hypot(dx, dy);
        tangent = {tangent.x + dx / n, tangent.y + dy / n};
      }
      // Outward normal in the (radius, y) half-plane.
      const double nr = tangent.y, ny = -tangent.x;
      const double nn = std::hypot(nr, ny);
      const auto ring = index_of(mesh.positions.size());
      for (int j = 0; j <= segments; ++j) {
        const double theta = 2.0 * kPi * j / segments;
        const double s = j == segments ? 0.0 : std::sin(theta), c = j == segments ? 1.0 : std::cos(theta);
        mesh.positions.push_back({profile[i].x * s, profile[i].y, profile[i].x * c});
        mesh.normals.push_back(normalize(Vec3{nr / nn * s, ny / nn, nr / nn * c}));
        mesh.uvs.push_back({static_cast<double>(j) / segments, 1.0 - arc / total});
      }
      if (i > start) {
        for (std::uint32_t j = 0; j < static_cast<std::uint32_t>(segments); ++j) {
          const std::uint32_t bl = previous_ring + j, br = bl + 1, tl = ring + j, tr = tl + 1;
          add_triangle(mesh, bl, br, tr);
          add_triangle(mesh, bl, tr, tl);
        }
      }
      previous_ring = ring;
    }
    arc_start = arc;
    start = end + 1;  // skips the repeated point: the next run starts at its second copy
  }
  return mesh;
}

MeshData cylinder(double radius, double height, int segments) {
  return lathe({{0, 0}, {radius, 0}, {radius, 0}, {radius, height}, {radius, height}, {0, height}}, segments);
}

MeshData cone(double radius, double height, int segments) {
  return lathe({{0, 0}, {radius, 0}, {radius, 0}, {0, height}}, segments);
}

MeshData sphere(double radius, int segments, int rings) {
  MeshData mesh;
  for (int i = 0; i <= rings; ++i) {
    const double phi = kPi * i / rings;  // from the north pole
    const double y = std::cos(phi), r = i == rings ? 0.0 : std::sin(phi);
    for (int j = 0; j <= segments; ++j) {
      const double theta = 2.0 * kPi * j / segments;
      const double s = j == segments ? 0.0 : std::sin(theta), c = j == segments ? 1.0 : std::cos(theta);
      const Vec3 n{r * s, y, r * c};
      mesh.positions.push_back(n * radius);
      mesh.normals.push_back(n);
      mesh.uvs.push_back({static_cast<double>(j) / segments, static_cast<double>(i) / rings});
    }
  }
  const auto stride = static_cast<std::uint32_t>(segments + 1);
  for (std::uint32_t i = 0; i < static_cast<std::uint32_t>(rings); ++i) {
    for (std::uint32_t j = 0; j < static_cast<std::uint32_t>(segments); ++j) {
      const std::uint32_t tl = i * stride + j, tr = tl + 1, bl = tl + stride, br = bl + 1;
      add_triangle(mesh, bl, br, tr);
      add_triangle(mesh, bl, tr, tl);
    }
  }
  return mesh;
}

MeshData torus(double ring_radius, double tube_radius, int ring_segments, int tube_segments) {
  MeshData mesh;
  for (int i = 0; i <= ring_segments; ++i) {
    const double phi = 2.0 * kPi * i / ring_segments;
    const double sp = i == ring_segments ? 0.0 : std::sin(phi), cp = i == ring_segments ? 1.0 : std::cos(phi);
    for (int j = 0; j <= tube_segments; ++j) {
      const double psi = 2.0 * kPi * j / tube_segments;
      const double ss = j == tube_segments ? 0.0 : std::sin(psi),
                   cs = j == tube_segments ? 1.0 : std::cos(psi);
      const Vec3 n{cs * sp, ss, cs * cp};
      mesh.positions.push_back(Vec3{ring_radius * sp, 0.0, ring_radius * cp} + n * tube_radius);
      mesh.normals.push_back(n);
      mesh.uvs.push_back({static_cast<double>(i) / ring_segments, static_cast<double>(j) / tube_segments});
    }
  }
  const auto stride = static_cast<std::uint32_t>(tube_segments + 1);
  for (std::uint32_t i = 0; i < static_cast<std::uint32_t>(ring_segments); ++i) {
    for (std::uint32_t j = 0; j < static_cast<std::uint32_t>(tube_segments); ++j) {
      const std::uint32_t a = i * stride + j, b = a + stride, c = b + 1, d = a + 1;
      add_triangle(mesh, a, b, c);
      add_triangle(mesh, a, c, d);
    }
  }
  return mesh;
}

MeshData disc(double radius, double thickness, int segments) {
  MeshData mesh = lathe({{0, -thickness},
                         {radius, -thickness},
                         {radius, -thickness},
                         {radius, 0},
                         {radius, 0},
                         {0, 0}},
                        segments);
  // Planar texture coordinates, so a pattern on the top face is not distorted.
  for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
    mesh.uvs[i] = {0.5 + 0.5 * mesh.positions[i].x / radius, 0.5 + 0.5 * mesh.positions[i].z / radius};
  }
  return mesh;
}

void smooth_normals(MeshData& mesh) {
  using Key = std::tuple<long long, long long, long long>;
  const auto key = [](const Vec3& p) {
    return Key{std::llround(p.x * 1e7), std::llround(p.y * 1e7), std::llround(p.z * 1e7)};
  };
  std::map<Key, Vec3> sums;
  for (std::size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
    const Vec3& a = mesh.positions[mesh.indices[t]];
    const Vec3& b = mesh.positions[mesh.indices[t + 1]];
    const Vec3& c = mesh.positions[mesh.indices[t + 2]];
    const Vec3 area_normal = cross(b - a, c - a);  // length = twice the area
    for (const Vec3* p : {&a, &b, &c}) {
      sums[key(*p)] += area_normal;
    }
  }
  for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
    mesh.normals[i] = normalize(sums[key(mesh.positions[i])]);
  }
}

}  // namespace author
