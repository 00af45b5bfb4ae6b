// street.gltf: one block of a city street, 60 m along x (x in [-30, 30]), for LiDAR. The
// road (z in [-5, 5], surface at y = 0) has two 3 m lanes and 2 m parking lanes; sidewalks
// (5 < |z| < 8, top at y = 0.15) carry trees, street lights, signs and furniture; buildings
// 10 m deep with inset windows line both sides from |z| = 8, with one alley per side.
#include <algorithm>
#include <cmath>
#include <string>

#include "objects.hpp"
#include "random.hpp"
#include "scenes.hpp"
#include "textures.hpp"

namespace author {
namespace {

constexpr std::uint64_t kSeed = 0x535452540001ull;  // "STRT" 1

constexpr double kHalfLength = 30.0;
constexpr double kRoadHalf = 5.0;
constexpr double kLaneHalf = 3.0;   // the driving lanes are |z| < 3
constexpr double kKerb = 8.0;       // building fronts
constexpr double kSidewalkTop = 0.15;
constexpr double kBuildingDepth = 10.0;

// ---------------------------------------------------------------- textures

/// Asphalt with lane markings. The texture spans 16 m of road (u) by its full 10 m width
/// (v = 0 at z = -5): a dashed centre line (3 m dashes, 8 m period), solid lines at the
/// lane edges, and parking-bay ticks every 5.33 m (three per tile).
Image road(int width, int height) {
  return make_image(width, height, [&](double u, double v) {
    const double x = u * 16.0, z = v * 10.0 - 5.0;
    const double grain = tiled_fbm(kSeed + 1, u * 32.0, v * 16.0, 32, 16, 3);
    const double patches = tiled_fbm(kSeed + 2, u * 4.0, v * 2.0, 4, 2, 3);
    Vec3 c = hex(0x4A4A4C) * (0.75 + 0.35 * grain) * (0.9 + 0.2 * patches);
    double paint = 0.0;
    if (std::fabs(z) < 0.06 && std::fmod(x, 8.0) < 3.0) {
      paint = 1.0;
    }
    if (std::fabs(std::fabs(z) - kLaneHalf) < 0.06) {
      paint = 1.0;
    }
    if (std::fabs(z) > kLaneHalf && std::fabs(z) < kLaneHalf + 1.6 && line_mask(x, 16.0 / 3.0, 0.05, 0.03) > 0.5) {
      paint = 1.0;
    }
    return lerp(c, hex(0xE8E6DA) * (0.85 + 0.15 * grain), paint * 0.9);
  });
}

/// Concrete paving slabs, 0.5 m square, four by four per 2 m tile.
Image paving(int size) {
  return make_image(size, size, [&](double u, double v) {
    const auto i = static_cast<std::int64_t>(std::floor(u * 4.0)), j = static_cast<std::int64_t>(std::floor(v * 4.0));
    const double tint = 0.88 + 0.18 * to_unit(hash64(kSeed + 3, i, j));
    Vec3 c = hex(0xB9B5AC) * tint * (0.85 + 0.25 * tiled_fbm(kSeed + 4, u * 16.0, v * 16.0, 16, 16, 3));
    const double joint = std::max(line_mask(u * 4.0, 1.0, 0.012, 0.02), line_mask(v * 4.0, 1.0, 0.012, 0.02));
    return lerp(c, hex(0x5F5C57), joint);
  });
}

/// Running-bond brickwork: 8 bricks across and 32 courses per 2 m tile, mortar joints.
Image brick(int size, const Vec3& brick_colour) {
  return make_image(size, size, [&](double u, double v) {
    const double y = v * 32.0;
    const auto course = static_cast<std::int64_t>(std::floor(y));
    const double x = u * 8.0 + (course % 2 == 0 ? 0.0 : 0.5);
    const auto b = static_cast<std::int64_t>(std::floor(x));
    const double tint = 0.78 + 0.35 * to_unit(hash64(kSeed + 5, b % 8, course));
    Vec3 c = brick_colour * tint * (0.9 + 0.2 * tiled_fbm(kSeed + 6, u * 32.0, v * 32.0, 32, 32, 2));
    const double mortar = std::max(line_mask(y, 1.0, 0.06, 0.1), line_mask(x, 1.0, 0.015, 0.03));
    return lerp(c, hex(0xC9C3B6), mortar);
  });
}

/// Bark: vertical fissures (u around the trunk, v along it).
Image bark(int width, int height) {
  return make_image(width, height, [](double u, double v) {
    const double f = tiled_fbm(kSeed + 7, u * 16.0, v * 3.0, 16, 3, 4);
    const double ridge = std::fabs(std::sin(kPi * (u * 12.0 + 0.6 * f)));
    return hex(0x5A4634) * (0.5 + 0.6 * ridge * (0.7 + 0.5 * f));
  });
}

// ---------------------------------------------------------------- geometry

MeshData& add(MeshData& mesh, const MeshData& part, const Affine& where) {
  mesh.append(part, where);
  return mesh;
}

/// Box spanning [lo, hi]; with kMetric its texture layout is fixed to the parent frame.
MeshData span(const Vec3& lo, const Vec3& hi, BoxUv uv = BoxUv::kPerFace, double uv_metres = 1.0,
              unsigned faces = 0x3Fu) {
  const Vec3 centre = (lo + hi) * 0.5;
  MeshData b = box_faces(hi - lo, faces, uv, uv_metres, centre);
  MeshData out;
  out.append(b, Affine::translation(centre));
  return out;
}

struct Rect {
  double x0, y0, x1, y1;
  [[nodiscard]] bool contains(double x, double y) const { return x > x0 && x < x1 && y > y0 && y < y1; }
};

struct BuildingStyle {
  int wall = 0;
  int glass = 0;
  int trim = 0;
  int door = 0;
  int sign = 0;
};

constexpr double kGroundFloor = 4.0;
constexpr double kFloor = 3.2;
constexpr double kReveal = 0.3;  // window inset depth

/// A building in its own frame: front face at z = 0 facing +Z, x in [-w/2, w/2], ground at
/// y = 0. The façade is a 0.3 m thick layer with rectangular openings (decomposed into
/// boxes), in front of a body whose front face is glass, so windows are real recesses.
std::vector<Primitive> building(double width, int floors, std::uint64_t seed, const BuildingStyle& style) {
  Rng rng(seed);
  const double height = kGroundFloor + (floors - 1) * kFloor + 0.8;
  const int columns = std::max(2, static_cast<int>(std::floor((width - 1.0) / 2.6)));
  const double pitch = width / columns;
  const double window_w = std::min(1.4, pitch - 1.0), window_h = rng.uniform(1.4, 1.8);
  const int door_column = columns / 2;

  std::vector<Rect> openings;
  for (int k = 0; k < columns; ++k) {
    const double cx = -0.5 * width + pitch * (k + 0.5);
    if (k == door_column) {
      openings.push_back({cx - 0.6, -1.0, cx + 0.6, 2.6});
    } else {
      const double shop = std::min(2.4, pitch - 0.7);
      openings.push_back({cx - 0.5 * shop, 0.7, cx + 0.5 * shop, 3.0});
    }
    for (int f = 1; f < floors; ++f) {
      const double y0 = kGroundFloor + (f - 1) * kFloor + 0.9;
      openings.push_back({cx - 0.5 * window_w, y0, cx + 0.5 * window_w, y0 + window_h});
    }
  }

  // Façade layer: a grid on every opening edge; solid cells merged along each row.
  std::vector<double> xs{-0.5 * width, 0.5 * width}, ys{0.0, height};
  for (const Rect& r : openings) {
    xs.insert(xs.end(), {r.x0, r.x1});
    ys.insert(ys.end(), {std::max(r.y0, 0.0), r.y1});
  }
  std::sort(xs.begin(), xs.end());
  xs.erase(std::unique(xs.begin(), xs.end()), xs.end());
  std::sort(ys.begin(), ys.end());
  ys.erase(std::unique(ys.begin(), ys.end()), ys.end());
  MeshData wall, glass, trim, door, sign;
  constexpr double kTile = 2.0;
  for (std::size_t j = 0; j + 1 < ys.size(); ++j) {
    const double ym = 0.5 * (ys[j] + ys[j + 1]);
    std::size_t i = 0;
    while (i + 1 < xs.size()) {
      const auto solid = [&](std::size_t c) {
        const double xm = 0.5 * (xs[c] + xs[c + 1]);
        return std::none_of(openings.begin(), openings.end(), [&](const Rect& r) { return r.contains(xm, ym); });
      };
      if (!solid(i)) {
        ++i;
        continue;
      }
      std::size_t end = i;
      while (end + 2 < xs.size() && solid(end + 1)) {
        ++end;
      }
      add(wall, span({xs[i], ys[j], -kReveal}, {xs[end + 1], ys[j + 1], 0.0}, BoxUv::kMetric, kTile), {});
      i = end + 1;
    }
  }
  // Body behind the façade; its front face is the glazing seen through the openings.
  add(wall, span({-0.5 * width, 0, -kBuildingDepth}, {0.5 * width, height, -kReveal}, BoxUv::kMetric, kTile,
                 0x3Fu & ~(1u << 4)),
      {});
  add(glass, span({-0.5 * width, 0, -kBuildingDepth}, {0.5 * width, height, -kReveal}, BoxUv::kPerFace, 1.0, 1u << 4),
      {});
  // Mullions, transoms, sills and the door leaf.
  for (const Rect& r : openings) {
    const double cx = 0.5 * (r.x0 + r.x1);
    if (r.y0 < 0.0) {
      add(door, span({r.x0, 0, -kReveal}, {r.x1, r.y1, -kReveal + 0.08}), {});
      add(trim, span({r.x0 - 0.12, r.y1, -0.02}, {r.x1 + 0.12, r.y1 + 0.15, 0.08}), {});
      continue;
    }
    add(trim, span({cx - 0.03, r.y0, -kReveal}, {cx + 0.03, r.y1, -kReveal + 0.06}), {});
    add(trim, span({r.x0, r.y1 - 0.35 * (r.y1 - r.y0), -kReveal}, {r.x1, r.y1 - 0.35 * (r.y1 - r.y0) + 0.05, -kReveal + 0.06}),
        {});
    add(trim, span({r.x0 - 0.06, r.y0 - 0.06, -0.05}, {r.x1 + 0.06, r.y0, 0.1}), {});
  }
  // Shop sign band above the ground floor, and a cornice under the parapet.
  add(sign, span({-0.5 * width + 0.2, 3.2, 0.0}, {0.5 * width - 0.2, 3.75, 0.12}), {});
  add(trim, span({-0.5 * width, height - 1.1, 0.0}, {0.5 * width, height - 0.8, 0.35}), {});
  add(trim, span({-0.5 * width, height - 0.8, 0.0}, {0.5 * width, height - 0.7, 0.18}), {});
  return {{wall, style.wall}, {glass, style.glass}, {trim, style.trim}, {door, style.door}, {sign, style.sign}};
}

/// A car in its own frame: length along x (front +X), width along z, wheels as separate nodes.
std::vector<Primitive> car_body(double length, double width, int paint, int glass, int lights) {
  MeshData body, cabin, lamp;
  const double half_l = 0.5 * length, half_w = 0.5 * width;
  add(body, box({length, 0.62, width}), at({0, 0.62, 0}));
  // Bonnet and boot slope slightly: a hexahedron cap on the lower body.
  const double y0 = 0.93, y1 = 1.0;
  const Vec3 cap[8] = {{-half_l, y0, -half_w}, {half_l, y0, -half_w}, {half_l, y0, half_w}, {-half_l, y0, half_w},
                       {-half_l + 0.1, y1, -half_w + 0.05}, {half_l - 0.25, y1, -half_w + 0.05},
                       {half_l - 0.25, y1, half_w - 0.05}, {-half_l + 0.1, y1, half_w - 0.05}};
  add(body, hexahedron(cap), {});
  // Cabin: tapered glasshouse, a thin roof on top.
  const double c0 = -0.45 * length, c1 = 0.18 * length;
  const Vec3 glasshouse[8] = {{c0, y1, -half_w + 0.08},        {c1, y1, -half_w + 0.08},
                              {c1, y1, half_w - 0.08},         {c0, y1, half_w - 0.08},
                              {c0 + 0.35, 1.45, -half_w + 0.18}, {c1 - 0.55, 1.45, -half_w + 0.18},
                              {c1 - 0.55, 1.45, half_w - 0.18},  {c0 + 0.35, 1.45, half_w - 0.18}};
  add(cabin, hexahedron(glasshouse), {});
  add(body, box({c1 - c0 - 0.95, 0.05, width - 0.4}), at({0.5 * (c0 + c1) - 0.1, 1.47, 0}));
  for (const double side : {-1.0, 1.0}) {
    add(lamp, box({0.04, 0.12, 0.3}), at({half_l + 0.01, 0.75, side * (half_w - 0.25)}));
    add(lamp, box({0.04, 0.1, 0.25}), at({-half_l - 0.01, 0.8, side * (half_w - 0.22)}));
  }
  // Bumpers.
  add(body, box({0.12, 0.18, width + 0.04}), at({half_l + 0.02, 0.45, 0}));
  add(body, box({0.12, 0.18, width + 0.04}), at({-half_l - 0.02, 0.45, 0}));
  return {{body, paint}, {cabin, glass}, {lamp, lights}};
}

/// A wheel around the z axis, centred at the origin: tyre with a recessed hub.
std::vector<Primitive> wheel(int tyre_material, int hub_material) {
  const Affine axis_z = at({}, Quat::rot_x(deg(90)));
  MeshData tyre, hub;
  add(tyre, lathe({{0.2, -0.1}, {0.2, -0.11}, {0.2, -0.11}, {0.29, -0.11}, {0.33, -0.07}, {0.33, 0.07},
                   {0.29, 0.11}, {0.2, 0.11}, {0.2, 0.11}, {0.2, 0.1}},
                  32),
      axis_z);
  add(hub, lathe({{0, -0.1}, {0.2, -0.1}}, 32), axis_z);
  add(hub, lathe({{0.2, 0.1}, {0, 0.1}}, 32), axis_z);
  return {{tyre, tyre_material}, {hub, hub_material}};
}

std::vector<Primitive> street_light(int pole_material, int lamp_material) {
  MeshData pole, lamp;
  add(pole, lathe({{0, 0}, {0.14, 0}, {0.14, 0}, {0.14, 0.6}, {0.14, 0.6}, {0.09, 0.7}, {0.06, 7.0}, {0.06, 7.0}, {0, 7.0}}, 20),
      {});
  // Arm towards +Z (the road), then the lamp head.
  add(pole, cylinder(0.04, 1.8, 12), at({0, 6.8, 0}, Quat::rot_x(deg(80))));
  add(lamp, box({0.35, 0.14, 0.7}), at({0, 7.05, 1.9}, Quat::rot_x(deg(-8))));
  return {{pole, pole_material}, {lamp, lamp_material}};
}

std::vector<Primitive> deciduous_tree(std::uint64_t seed, int bark_material, int leaf_material) {
  Rng rng(seed);
  MeshData trunk, crown;
  const double h = rng.uniform(2.6, 3.4);
  add(trunk, lathe({{0, 0}, {0.2, 0}, {0.2, 0}, {0.17, 0.4}, {0.12, h}, {0.12, h}, {0, h}}, 16), {});
  // Two branches.
  add(trunk, cylinder(0.06, 1.4, 10), at({0, h - 0.3, 0}, Quat::rot_z(deg(35))));
  add(trunk, cylinder(0.06, 1.3, 10), at({0, h - 0.2, 0}, Quat::rot_x(deg(-30))));
  for (int k = 0; k < 3; ++k) {
    const double a = 2.0 * kPi * (k / 3.0 + rng.uniform(0.0, 0.2));
    const double r = rng.uniform(1.1, 1.6);
    const Vec3 c{0.7 * std::cos(a), h + 1.0 + rng.uniform(0.0, 0.8), 0.7 * std::sin(a)};
    add(crown, blob({r, 0.85 * r, r}, 0.18, 1.6, seed + static_cast<std::uint64_t>(k), 40, 20), at(c));
  }
  return {{trunk, bark_material}, {crown, leaf_material}};
}

std::vector<Primitive> conifer(std::uint64_t seed, int bark_material, int needle_material) {
  Rng rng(seed);
  MeshData trunk, needles;
  add(trunk, cylinder(0.14, 1.6, 12), {});
  const double h = rng.uniform(6.0, 7.5);
  for (int k = 0; k < 4; ++k) {
    const double t = k / 4.0;
    add(needles, cone(1.5 * (1.0 - 0.6 * t), 0.45 * h * (1.0 - 0.4 * t), 32), at({0, 1.2 + 0.2 * h * k, 0}));
  }
  return {{trunk, bark_material}, {needles, needle_material}};
}

std::vector<Primitive> bus_shelter(int frame_material, int glass_material, int roof_material) {
  MeshData frame, glass, roof;
  for (const double x : {-1.8, 1.8}) {
    for (const double z : {-0.7, 0.7}) {
      add(frame, box({0.08, 2.4, 0.08}), at({x, 1.2, z}));
    }
  }
  add(roof, box({4.0, 0.1, 1.7}), at({0, 2.45, 0}));
  add(glass, box({3.6, 1.8, 0.02}), at({0, 1.3, -0.7}));
  add(glass, box({0.02, 1.8, 1.3}), at({-1.8, 1.3, 0}));
  // Bench inside.
  add(frame, box({2.4, 0.05, 0.4}), at({0, 0.45, -0.45}));
  add(frame, box({0.06, 0.45, 0.3}), at({-1.0, 0.225, -0.45}));
  add(frame, box({0.06, 0.45, 0.3}), at({1.0, 0.225, -0.45}));
  return {{frame, frame_material}, {glass, glass_material}, {roof, roof_material}};
}

MeshData hydrant() {
  MeshData m = lathe({{0, 0},      {0.16, 0},  {0.16, 0},   {0.16, 0.06}, {0.16, 0.06}, {0.11, 0.07},
                      {0.1, 0.55}, {0.13, 0.58}, {0.13, 0.62}, {0.1, 0.64}, {0.06, 0.75}, {0.03, 0.78},
                      {0.03, 0.78}, {0, 0.78}},
                     24);
  add(m, cylinder(0.045, 0.3, 16), at({-0.15, 0.42, 0}, Quat::rot_z(deg(-90))));
  add(m, cylinder(0.055, 0.16, 16), at({0, 0.42, 0}, Quat::rot_x(deg(90))));
  return m;
}

MeshData bench() {
  MeshData m;
  for (int k = 0; k < 3; ++k) {
    add(m, box({1.8, 0.04, 0.1}), at({0, 0.45, -0.15 + 0.13 * k}));
  }
  for (int k = 0; k < 2; ++k) {
    add(m, box({1.8, 0.1, 0.03}), at({0, 0.62 + 0.14 * k, -0.24}, Quat::rot_x(deg(-10))));
  }
  for (const double x : {-0.75, 0.75}) {
    add(m, box({0.06, 0.45, 0.45}), at({x, 0.225, -0.05}));
    add(m, box({0.06, 0.4, 0.05}), at({x, 0.7, -0.25}, Quat::rot_x(deg(-10))));
  }
  return m;
}

}  // namespace

Document author_street() {
  Document doc("street");

  const int t_road = doc.add_texture("asphalt", road(512, 320));
  const int t_paving = doc.add_texture("paving", paving(256));
  const int t_brick = doc.add_texture("brick", brick(256, hex(0xA14B32)));
  const int t_plaster = doc.add_texture("plaster", mottled(kSeed + 8, 128, 4, hex(0xE6E2DA), 0.08));
  const int t_leaves = doc.add_texture("leaves", mottled(kSeed + 9, 128, 8, hex(0x5C8F3E), 0.35));
  const int t_bark = doc.add_texture("bark", bark(64, 128));
  const int t_gravel = doc.add_texture("gravel", mottled(kSeed + 10, 128, 16, hex(0x8C8478), 0.3));

  const auto material = [&](const std::string& name, const Vec3& srgb, int texture = -1, double roughness = 0.8,
                            double metallic = 0.0) {
    return doc.add_material({name, srgb_to_linear(srgb), texture, metallic, roughness});
  };
  const int m_road = material("asphalt", hex(0xFFFFFF), t_road, 0.9);
  const int m_paving = material("paving", hex(0xFFFFFF), t_paving, 0.9);
  const int m_kerb = material("kerb_granite", hex(0x9A9894), t_plaster, 0.8);
  const int m_brick = material("brick", hex(0xFFFFFF), t_brick, 0.9);
  const int m_plaster[] = {material("plaster_ochre", hex(0xE3B969), t_plaster), material("plaster_blue", hex(0x9DB7CF), t_plaster),
                           material("plaster_white", hex(0xF1EEE6), t_plaster), material("plaster_pink", hex(0xDDA39A), t_plaster),
                           material("plaster_green", hex(0xA9C29B), t_plaster)};
  const int m_glass = material("window_glass", hex(0x2B3A4A), -1, 0.05);
  const int m_trim = material("stone_trim", hex(0xE8E3D6), t_plaster, 0.7);
  const int m_door = material("door_wood", hex(0x5A3A24), -1, 0.6);
  const int m_signs[] = {material("sign_red", hex(0xB0232A)), material("sign_green", hex(0x1F6E43)),
                         material("sign_navy", hex(0x1F2F5A)), material("sign_yellow", hex(0xE2B93B))};
  const int m_leaves = material("leaves", hex(0xFFFFFF), t_leaves, 0.8);
  const int m_needles = material("needles", hex(0x7A9A80), t_leaves, 0.8);
  const int m_bark = material("bark", hex(0xFFFFFF), t_bark, 0.9);
  const int m_gravel = material("gravel", hex(0xFFFFFF), t_gravel, 1.0);
  const int m_soil = material("soil", hex(0x4A3A2C), t_gravel, 1.0);
  const int m_metal = material("galvanised_steel", hex(0x8E9296), -1, 0.4, 1.0);
  const int m_dark_metal = material("painted_steel", hex(0x2F3A33), -1, 0.5, 0.5);
  const int m_lamp = material("lamp_diffuser", hex(0xF4F1E0), -1, 0.3);
  const int m_tyre = material("tyre_rubber", hex(0x1C1C1C), -1, 0.9);
  const int m_hub = material("wheel_alloy", hex(0xB8BCC2), -1, 0.3, 1.0);
  const int m_car_glass = material("car_glass", hex(0x1E2833), -1, 0.05);
  const int m_car_lights = material("car_lights", hex(0xF2E6B8), -1, 0.2);
  const int m_red = material("hydrant_red", hex(0xC4242B), -1, 0.5);
  const int m_stop = material("sign_stop", hex(0xC8102E), -1, 0.4);
  const int m_wood = material("bench_wood", hex(0x8B5E3C), -1, 0.7);
  const int m_shelter_glass = material("shelter_glass", hex(0x8FA7B3), -1, 0.05);
  const int m_white_paint = material("road_paint", hex(0xEDEDE6), -1, 0.6);

  // ---- ground: road, kerbs, sidewalks.
  MeshData road_mesh = box({2 * kHalfLength, 0.3, 2 * kRoadHalf}, BoxUv::kMetric, 1.0);
  for (std::size_t i = 0; i < road_mesh.positions.size(); ++i) {
    // Top face: 16 m of road per texture repeat along x, the full width across.
    road_mesh.uvs[i] = {road_mesh.positions[i].x / 16.0, (road_mesh.positions[i].z + kRoadHalf) / (2 * kRoadHalf)};
  }
  doc.add_node({"road", doc.add_mesh("road", road_mesh, m_road), {0, -0.15, 0}});
  const int sidewalk_mesh = doc.add_mesh(
      "sidewalk", box({2 * kHalfLength, 0.3, kKerb - kRoadHalf - 0.2}, BoxUv::kMetric, 2.0), m_paving);
  const int kerb_mesh = doc.add_mesh("kerb", box({2 * kHalfLength, 0.31, 0.2}, BoxUv::kMetric, 1.0), m_kerb);
  for (const double side : {-1.0, 1.0}) {
    const std::string n = side > 0 ? "south" : "north";
    doc.add_node({"sidewalk_" + n, sidewalk_mesh, {0, kSidewalkTop - 0.15, side * (0.5 * (kKerb + kRoadHalf) + 0.1)}});
    doc.add_node({"kerb_" + n, kerb_mesh, {0, kSidewalkTop - 0.15 + 0.005, side * (kRoadHalf + 0.1)}});
  }
  // Zebra crossing and a manhole cover, a few millimetres proud of the asphalt.
  MeshData zebra;
  for (int k = 0; k < 9; ++k) {
    add(zebra, box({3.0, 0.006, 0.5}), at({0, 0.003, -4.0 + k * 1.0}));
  }
  doc.add_node({"zebra_crossing", doc.add_mesh("zebra_crossing", zebra, m_white_paint), {-12.0, 0, 0}});
  doc.add_node({"manhole_cover", doc.add_mesh("manhole_cover", disc(0.35, 0.01, 32), m_dark_metal), {6.0, 0.008, -1.2}});

  // ---- buildings: widths along x per side, with a 3 m alley (width 0 = alley).
  struct Lot {
    double width;
    int floors;
  };
  const Lot south[] = {{12, 4}, {9, 3}, {0, 0}, {14, 6}, {10, 2}, {12, 5}};
  const Lot north[] = {{10, 3}, {13, 5}, {11, 4}, {0, 0}, {8, 3}, {15, 4}};
  constexpr double kAlley = 3.0;
  const int buildings = doc.add_node({"buildings"});
  int count = 0;
  for (const double side : {1.0, -1.0}) {
    const Lot* lots = side > 0 ? south : north;
    double x = -kHalfLength;
    for (int k = 0; k < 6; ++k) {
      const Lot& lot = lots[k];
      const std::string n = std::string(side > 0 ? "south_" : "north_") + std::to_string(k);
      if (lot.width == 0.0) {
        // Alley: gravel, and a fence at its far end.
        MeshData alley = box({kAlley, 0.3, kBuildingDepth}, BoxUv::kMetric, 2.0);
        doc.add_node({"alley_" + n, doc.add_mesh("alley_" + n, alley, m_gravel),
                      {x + 0.5 * kAlley, kSidewalkTop - 0.15, side * (kKerb + 0.5 * kBuildingDepth)}});
        MeshData fence;
        for (int p = 0; p < 13; ++p) {
          add(fence, box({0.1, 1.8, 0.03}), at({-1.45 + p * 0.2417, 0.9, 0}));
        }
        add(fence, box({kAlley, 0.08, 0.03}), at({0, 1.2, -0.03}));
        add(fence, box({kAlley, 0.08, 0.03}), at({0, 0.4, -0.03}));
        doc.add_node({"fence_" + n, doc.add_mesh("fence_" + n, fence, m_wood),
                      {x + 0.5 * kAlley, kSidewalkTop, side * (kKerb + kBuildingDepth - 0.1)},
                      Quat::rot_y(side > 0 ? deg(180) : 0.0)});
        x += kAlley;
        continue;
      }
      const BuildingStyle style{count % 3 == 1 ? m_brick : m_plaster[count % 5], m_glass, m_trim, m_door,
                                m_signs[count % 4]};
      const int mesh = doc.add_mesh("building_" + n,
                                    building(lot.width, lot.floors, kSeed + 100 + static_cast<std::uint64_t>(count), style));
      // Buildings on the south side (z > 0) face -Z, towards the road.
      doc.add_node({"building_" + n, mesh, {x + 0.5 * lot.width, 0, side * kKerb}, Quat::rot_y(side > 0 ? deg(180) : 0.0)},
                   buildings);
      x += lot.width;
      ++count;
    }
  }

  // ---- cars: body mesh per paint colour; wheels are child nodes sharing one mesh.
  struct Car {
    const char* name;
    std::uint32_t paint;
    double x, z, yaw_deg, length;
  };
  const Car cars[] = {{"car_red_parked", 0xA4161A, -20.0, 4.0, 180, 4.3},  {"car_white_parked", 0xE9E9E4, -8.5, 4.0, 180, 4.6},
                      {"car_blue_parked", 0x1D4E89, 10.0, 4.05, 178, 4.1}, {"car_silver_parked", 0xA9ADB3, -15.0, -4.0, 0, 4.5},
                      {"car_green_parked", 0x2E5E3E, 4.0, -3.95, 1.5, 3.9}, {"car_black_moving", 0x18191B, -3.0, 1.5, 177, 4.7},
                      {"car_yellow_moving", 0xE5B80B, 16.0, -1.6, -4, 4.2}};
  const int wheel_mesh = doc.add_mesh("wheel", wheel(m_tyre, m_hub));
  const int car_group = doc.add_node({"cars"});
  for (const Car& c : cars) {
    const int paint = material(std::string("paint_") + c.name, hex(c.paint), -1, 0.3, 0.6);
    const int body = doc.add_mesh(c.name, car_body(c.length, 1.8, paint, m_car_glass, m_car_lights));
    const int node = doc.add_node({c.name, body, {c.x, 0, c.z}, Quat::rot_y(deg(c.yaw_deg))}, car_group);
    const double wx = 0.5 * c.length - 0.75, wz = 0.9 - 0.11;
    const char* names[] = {"wheel_front_left", "wheel_front_right", "wheel_rear_left", "wheel_rear_right"};
    int w = 0;
    for (const double sx : {1.0, -1.0}) {
      for (const double sz : {-1.0, 1.0}) {
        // Front wheels steer a little on the moving cars.
        const double steer = sx > 0 && std::string(c.name).find("moving") != std::string::npos ? deg(8) : 0.0;
        doc.add_node({std::string(c.name) + "_" + names[w++], wheel_mesh, {sx * wx, 0.33, sz * wz}, Quat::rot_y(steer)},
                     node);
      }
    }
  }

  // ---- street furniture on the sidewalks.
  const int furniture = doc.add_node({"street_furniture"});
  const int light_mesh = doc.add_mesh("street_light", street_light(m_dark_metal, m_lamp));
  int lights = 0;
  for (const double x : {-22.5, -7.5, 7.5, 22.5}) {
    for (const double side : {-1.0, 1.0}) {
      // Staggered: south side at -22.5 and 7.5, north side at -7.5 and 22.5.
      if ((side > 0) != (x == -22.5 || x == 7.5)) {
        continue;
      }
      doc.add_node({"street_light_" + std::to_string(lights++), light_mesh, {x, kSidewalkTop, side * (kRoadHalf + 0.6)},
                    Quat::rot_y(side > 0 ? deg(180) : 0.0)},
                   furniture);
    }
  }
  // Stop signs by the crossing: an octagon on a pole.
  MeshData sign_pole;
  add(sign_pole, cylinder(0.035, 2.5, 12), {});
  const int pole_mesh = doc.add_mesh("sign_pole", sign_pole, m_metal);
  const int stop_mesh = doc.add_mesh("stop_sign", disc(0.38, 0.02, 8), m_stop);
  for (const double side : {-1.0, 1.0}) {
    const int pole = doc.add_node({side > 0 ? "sign_pole_south" : "sign_pole_north", pole_mesh,
                                   {-14.0 + side * 0.0, kSidewalkTop, side * (kRoadHalf + 0.5)}},
                                  furniture);
    doc.add_node({side > 0 ? "stop_sign_south" : "stop_sign_north", stop_mesh, {0, 2.3, 0},
                  Quat::rot_y(deg(side > 0 ? 90 : -90)) * Quat::rot_x(deg(90)) * Quat::rot_y(deg(22.5))},
                 pole);
  }
  const int hydrant_mesh = doc.add_mesh("hydrant", hydrant(), m_red);
  doc.add_node({"hydrant_south", hydrant_mesh, {-3.5, kSidewalkTop, kRoadHalf + 0.7}, Quat::rot_y(deg(30))}, furniture);
  doc.add_node({"hydrant_north", hydrant_mesh, {18.0, kSidewalkTop, -kRoadHalf - 0.7}, Quat::rot_y(deg(-60))}, furniture);
  const int bench_mesh = doc.add_mesh("bench", bench(), m_wood);
  doc.add_node({"bench_north", bench_mesh, {-1.0, kSidewalkTop, -kKerb + 0.8}, {}}, furniture);
  doc.add_node({"bus_shelter", doc.add_mesh("bus_shelter", bus_shelter(m_metal, m_shelter_glass, m_dark_metal)),
                {1.5, kSidewalkTop, kKerb - 1.4},
                Quat::rot_y(deg(180))},
               furniture);
  const int bin_mesh = doc.add_mesh(
      "litter_bin",
      lathe({{0, 0}, {0.22, 0}, {0.22, 0}, {0.25, 0.9}, {0.25, 0.9}, {0.27, 0.9}, {0.27, 0.95}, {0.27, 0.95}, {0, 0.95}}, 24),
      m_dark_metal);
  doc.add_node({"litter_bin_south", bin_mesh, {-1.8, kSidewalkTop, kRoadHalf + 0.6}}, furniture);
  doc.add_node({"litter_bin_north", bin_mesh, {12.5, kSidewalkTop, -kRoadHalf - 0.6}}, furniture);
  const int bollard_mesh = doc.add_mesh(
      "bollard", lathe({{0, 0}, {0.1, 0}, {0.1, 0}, {0.1, 0.9}, {0.06, 1.0}, {0, 1.0}}, 20), m_dark_metal);
  int bollards = 0;
  for (const double side : {-1.0, 1.0}) {
    for (const double dx : {-1.6, 1.6}) {
      doc.add_node({"bollard_" + std::to_string(bollards++), bollard_mesh, {-12.0 + dx, kSidewalkTop, side * (kRoadHalf + 0.35)}},
                   furniture);
    }
  }

  // ---- trees in pits along both sidewalks; three crown variants shared by position.
  const int trees = doc.add_node({"trees"});
  const int tree_meshes[] = {doc.add_mesh("tree_linden", deciduous_tree(kSeed + 200, m_bark, m_leaves)),
                             doc.add_mesh("tree_maple", deciduous_tree(kSeed + 201, m_bark, m_leaves)),
                             doc.add_mesh("tree_spruce", conifer(kSeed + 202, m_bark, m_needles))};
  const int pit_mesh = doc.add_mesh("tree_pit", box({1.2, 0.02, 1.2}, BoxUv::kMetric, 1.0), m_soil);
  Rng rng(kSeed + 300);
  int tree_count = 0;
  for (const double side : {1.0, -1.0}) {
    for (double x = -25.0; x <= 25.0; x += 10.0) {
      const double tx = x + (side > 0 ? 0.0 : 5.0);
      if (tx > 27.0 || std::fabs(tx - 1.5) < 3.0) {
        continue;  // keep clear of the block end and the bus shelter
      }
      const int variant = tree_count % 5 == 3 ? 2 : tree_count % 2;
      const double z = side * (kRoadHalf + 1.6);
      const int pit = doc.add_node({"tree_pit_" + std::to_string(tree_count), pit_mesh, {tx, kSidewalkTop + 0.005, z}}, trees);
      const double s = rng.uniform(0.85, 1.15);
      doc.add_node({"tree_" + std::to_string(tree_count), tree_meshes[variant], {0, 0, 0},
                    Quat::rot_y(rng.uniform(0.0, 2.0 * kPi)), {s, s, s}},
                   pit);
      ++tree_count;
    }
  }
  return doc;
}

}  // namespace author
