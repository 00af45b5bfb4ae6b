// room.gltf: a furnished living/dining room, interior 5 m (x) x 4 m (z) x 2.7 m (y), floor at
// y = 0, centred on the origin in x and z. No ceiling, so rigs above or outside the room
// still see in. Walls: north z = -2 (wallpaper, bookshelf, abstract painting), east x = +2.5
// (lattice wallpaper, sofa, landscape), south z = +2 (paint, door, poster), west x = -2.5
// (terracotta paint, window, radiator, poster).
#include <algorithm>
#include <cmath>

#include "objects.hpp"
#include "random.hpp"
#include "room_textures.hpp"
#include "scenes.hpp"
#include "textures.hpp"

namespace author {
namespace {

using namespace room_textures;  // the room's own texture set

constexpr std::uint64_t kSeed = 0x524F4F4D0001ull;  // "ROOM" 1

constexpr double kWidth = 5.0;    // x
constexpr double kDepth = 4.0;    // z
constexpr double kHeight = 2.7;   // y
constexpr double kWall = 0.1;     // wall thickness

// ---------------------------------------------------------------- geometry

MeshData& add(MeshData& mesh, const MeshData& part, const Affine& where) {
  mesh.append(part, where);
  return mesh;
}

/// A picture in a frame, hung from its back plane (z = 0) and facing +Z.
std::vector<Primitive> framed_picture(double width, double height, double border, int frame_material,
                                      int canvas_material) {
  constexpr double kDepthFrame = 0.035;
  MeshData frame;
  const double outer_w = width + 2.0 * border;
  add(frame, box({outer_w, border, kDepthFrame}), at({0, 0.5 * (height + border), 0.5 * kDepthFrame}));
  add(frame, box({outer_w, border, kDepthFrame}), at({0, -0.5 * (height + border), 0.5 * kDepthFrame}));
  add(frame, box({border, height, kDepthFrame}), at({0.5 * (width + border), 0, 0.5 * kDepthFrame}));
  add(frame, box({border, height, kDepthFrame}), at({-0.5 * (width + border), 0, 0.5 * kDepthFrame}));
  MeshData canvas;
  add(canvas, quad(width, height), at({0, 0, 0.012}));
  add(canvas, box_faces({width, height, 0.012}, 0x3Fu & ~(1u << 4)), at({0, 0, 0.006}));
  return {{frame, frame_material}, {canvas, canvas_material}};
}

/// One wall of thickness kWall and height kHeight, length along x, interior face +Z.
std::vector<Primitive> wall(double length, double uv_metres, int interior, int exterior) {
  const Vec3 size{length, kHeight, kWall};
  MeshData inside = box_faces(size, 1u << 4, BoxUv::kMetric, uv_metres);
  MeshData outside = box_faces(size, 0x3Fu & ~(1u << 4), BoxUv::kMetric, 1.0);
  // Put the pattern's top edge at the ceiling line so it reads as hung wallpaper.
  for (Vec2& uv : inside.uvs) {
    uv.y += 0.5 * kHeight / uv_metres;
  }
  return {{inside, interior}, {outside, exterior}};
}

MeshData chair_mesh() {
  MeshData m;
  constexpr double kSeat = 0.45, kSeatH = 0.45, kLeg = 0.035;
  add(m, box({kSeat, 0.04, kSeat}), at({0, kSeatH, 0}));
  for (const double sx : {-1.0, 1.0}) {
    for (const double sz : {-1.0, 1.0}) {
      const double h = sz < 0 ? 0.95 : kSeatH - 0.02;  // back legs run up into the backrest
      add(m, box({kLeg, h, kLeg}), at({sx * (0.5 * kSeat - kLeg), 0.5 * h, sz * (0.5 * kSeat - kLeg)}));
    }
  }
  // Backrest: a top rail and three vertical slats, slightly raked.
  add(m, box({kSeat, 0.08, 0.025}), at({0, 0.9, -0.5 * kSeat + kLeg}));
  for (int s = -1; s <= 1; ++s) {
    add(m, box({0.04, 0.36, 0.018}), at({0.11 * s, 0.68, -0.5 * kSeat + kLeg}, Quat::rot_x(deg(-4))));
  }
  // Stretchers between the legs.
  add(m, box({kSeat - 2 * kLeg, 0.025, 0.02}), at({0, 0.15, 0.5 * kSeat - kLeg}));
  add(m, box({kSeat - 2 * kLeg, 0.025, 0.02}), at({0, 0.15, -0.5 * kSeat + kLeg}));
  return m;
}

MeshData table_mesh() {
  MeshData m;
  add(m, box({1.4, 0.04, 0.8}), at({0, 0.75, 0}));
  // Turned legs.
  const MeshData leg = lathe({{0, 0},
                              {0.022, 0},
                              {0.022, 0},
                              {0.018, 0.05},
                              {0.026, 0.25},
                              {0.03, 0.55},
                              {0.03, 0.55},
                              {0.034, 0.56},
                              {0.034, 0.73},
                              {0.034, 0.73},
                              {0, 0.73}},
                             20);
  for (const double sx : {-1.0, 1.0}) {
    for (const double sz : {-1.0, 1.0}) {
      add(m, leg, at({sx * 0.62, 0, sz * 0.32}));
    }
  }
  // Apron.
  add(m, box({1.2, 0.09, 0.02}), at({0, 0.685, 0.32}));
  add(m, box({1.2, 0.09, 0.02}), at({0, 0.685, -0.32}));
  add(m, box({0.02, 0.09, 0.6}), at({0.62, 0.685, 0}));
  add(m, box({0.02, 0.09, 0.6}), at({-0.62, 0.685, 0}));
  return m;
}

/// Books on the bookshelf: random widths, heights and colours (as COLOR_0), some leaning.
MeshData books(double inner_width, const double* shelf_tops, int shelves, double max_height) {
  constexpr std::uint32_t kCovers[] = {0x8E2C2C, 0x2C4A8E, 0x2F6B45, 0xD9B44A, 0x5B3A6E, 0xC9652E,
                                       0x1F1F24, 0xE8E1D0, 0x3D7C8C, 0x9C7A54, 0xB83B5E, 0x4E5D2F};
  Rng rng(kSeed + 40);
  MeshData all;
  for (int s = 0; s < shelves; ++s) {
    double x = -0.5 * inner_width + 0.01;
    const double end = 0.5 * inner_width - 0.02 - rng.uniform(0.0, 0.3);
    while (true) {
      const double w = rng.uniform(0.02, 0.05), h = rng.uniform(0.17, max_height), d = rng.uniform(0.14, 0.22);
      const Vec3 colour = srgb_to_linear(hex(kCovers[rng.index(12)]) * rng.uniform(0.8, 1.1));
      if (x + w > end) {
        // The last book leans against the previous one.
        const double a = deg(rng.uniform(8.0, 16.0));
        const double lift = 0.5 * h * std::cos(a) + 0.5 * w * std::sin(a);
        MeshData b = box({w, h, d});
        b.paint(colour);
        add(all, b, at({x + 0.5 * h * std::sin(a) + 0.5 * w * std::cos(a), shelf_tops[s] + lift, 0.5 * d + 0.02},
                       Quat::rot_z(a)));
        break;
      }
      MeshData b = box({w, h, d});
      b.paint(colour);
      add(all, b, at({x + 0.5 * w, shelf_tops[s] + 0.5 * h, 0.5 * d + 0.02}));
      x += w + (rng.uniform() < 0.15 ? rng.uniform(0.01, 0.05) : 0.001);
    }
  }
  return all;
}

MeshData bookshelf_mesh(double width, double height, double depth, const double* shelf_tops, int shelves) {
  MeshData m;
  constexpr double kBoard = 0.022;
  add(m, box({kBoard, height, depth}), at({-0.5 * (width - kBoard), 0.5 * height, 0.5 * depth}));
  add(m, box({kBoard, height, depth}), at({0.5 * (width - kBoard), 0.5 * height, 0.5 * depth}));
  add(m, box({width - 2 * kBoard, kBoard, depth}), at({0, height - 0.5 * kBoard, 0.5 * depth}));
  for (int s = 0; s < shelves; ++s) {
    add(m, box({width - 2 * kBoard, kBoard, depth - 0.01}),
        at({0, shelf_tops[s] - 0.5 * kBoard, 0.5 * (depth + 0.01)}));
  }
  add(m, box({width - 2 * kBoard, height - kBoard, 0.008}), at({0, 0.5 * (height - kBoard), 0.004}));
  // Plinth.
  add(m, box({width - 2 * kBoard, shelf_tops[0] - kBoard, 0.02}), at({0, 0.5 * (shelf_tops[0] - kBoard), depth - 0.03}));
  return m;
}

std::vector<Primitive> sofa(int fabric_material, int cushion_material, int feet_material) {
  MeshData body, cushions, feet;
  constexpr double kLength = 2.0, kDepthSofa = 0.85;
  add(body, box({kLength, 0.25, kDepthSofa}, BoxUv::kMetric, 0.35), at({0, 0.22, 0}));
  add(body, box({kLength, 0.5, 0.2}, BoxUv::kMetric, 0.35), at({0, 0.6, -0.5 * kDepthSofa + 0.1}));
  for (const double side : {-1.0, 1.0}) {
    add(body, box({0.2, 0.32, kDepthSofa}, BoxUv::kMetric, 0.35), at({side * (0.5 * kLength - 0.1), 0.5, 0}));
    // Rounded arm tops.
    add(body, cylinder(0.1, kDepthSofa, 24), at({side * (0.5 * kLength - 0.1), 0.66, 0.5 * kDepthSofa},
                                                Quat::rot_x(deg(-90))));
  }
  for (const double side : {-1.0, 1.0}) {
    add(cushions, box({0.78, 0.15, 0.62}, BoxUv::kMetric, 0.35), at({side * 0.4, 0.42, 0.1}));
    add(cushions, box({0.78, 0.42, 0.14}, BoxUv::kMetric, 0.35),
        at({side * 0.4, 0.7, -0.24}, Quat::rot_x(deg(-12))));
  }
  for (const double sx : {-1.0, 1.0}) {
    for (const double sz : {-1.0, 1.0}) {
      add(feet, lathe({{0, 0}, {0.025, 0}, {0.025, 0}, {0.035, 0.1}, {0.035, 0.1}, {0, 0.1}}, 16),
          at({sx * (0.5 * kLength - 0.1), 0, sz * (0.5 * kDepthSofa - 0.1)}));
    }
  }
  return {{body, fabric_material}, {cushions, cushion_material}, {feet, feet_material}};
}

std::vector<Primitive> floor_lamp(int base_material, int shade_material) {
  MeshData metal, shade;
  add(metal, lathe({{0, 0}, {0.16, 0}, {0.16, 0}, {0.16, 0.015}, {0.16, 0.015}, {0.12, 0.03}, {0.02, 0.035}, {0, 0.035}}, 40),
      {});
  add(metal, cylinder(0.012, 1.5, 16), at({0, 0.03, 0}));
  add(metal, sphere(0.04, 16, 8), at({0, 1.45, 0}));
  add(shade, lathe({{0.22, 0}, {0.14, 0.28}, {0.14, 0.28}, {0.134, 0.28}, {0.134, 0.28}, {0.214, 0}, {0.214, 0}, {0.22, 0}}, 48),
      at({0, 1.32, 0}));
  return {{metal, base_material}, {shade, shade_material}};
}

std::vector<Primitive> potted_plant(int pot_material, int soil_material, int leaf_material) {
  MeshData pot = lathe({{0, 0},
                        {0.12, 0},
                        {0.12, 0},
                        {0.15, 0.3},
                        {0.15, 0.3},
                        {0.17, 0.3},
                        {0.17, 0.34},
                        {0.17, 0.34},
                        {0.155, 0.34},
                        {0.155, 0.34},
                        {0.14, 0.29},
                        {0.14, 0.29},
                        {0, 0.29}},
                       40);
  // Stems and leaves: ellipsoids fanned out and up.
  MeshData leaves;
  Rng rng(kSeed + 50);
  const MeshData leaf = sphere(1.0, 16, 10);
  for (int k = 0; k < 14; ++k) {
    const double azimuth = 2.0 * kPi * k / 14.0 + rng.uniform(-0.2, 0.2);
    const double tilt = deg(rng.uniform(10.0, 40.0));
    const double len = rng.uniform(0.15, 0.25);
    const Quat q = Quat::rot_y(azimuth) * Quat::rot_x(tilt);
    const Affine base = at({0, 0.3, 0}, q);
    add(leaves, leaf, base * at({0, len, 0}, {}, {0.06, len, 0.015}));
  }
  MeshData soil;
  add(soil, disc(0.14, 0.01, 32), at({0, 0.3, 0}));
  return {{pot, pot_material}, {soil, soil_material}, {leaves, leaf_material}};
}

std::vector<Primitive> window_unit(int frame_material, int view_material) {
  constexpr double kW = 1.2, kH = 1.3, kBar = 0.07, kDepthW = 0.06;
  MeshData frame, view;
  add(frame, box({kW, kBar, kDepthW}), at({0, 0.5 * (kH - kBar), 0.5 * kDepthW}));
  add(frame, box({kW, kBar, kDepthW}), at({0, -0.5 * (kH - kBar), 0.5 * kDepthW}));
  add(frame, box({kBar, kH - 2 * kBar, kDepthW}), at({0.5 * (kW - kBar), 0, 0.5 * kDepthW}));
  add(frame, box({kBar, kH - 2 * kBar, kDepthW}), at({-0.5 * (kW - kBar), 0, 0.5 * kDepthW}));
  add(frame, box({0.04, kH - 2 * kBar, 0.04}), at({0, 0, 0.03}));
  add(frame, box({kW - 2 * kBar, 0.04, 0.04}), at({0, 0.15, 0.03}));
  add(frame, box({kW + 0.15, 0.04, 0.2}), at({0, -0.5 * kH - 0.02, 0.1}));  // sill
  add(view, quad(kW - 2 * kBar, kH - 2 * kBar), at({0, 0, 0.004}));
  return {{frame, frame_material}, {view, view_material}};
}

MeshData radiator_mesh() {
  MeshData m;
  for (int k = 0; k < 14; ++k) {
    add(m, box({0.045, 0.55, 0.08}), at({-0.39 + 0.06 * k, 0.4, 0.07}));
  }
  add(m, cylinder(0.015, 0.9, 12), at({-0.45, 0.17, 0.07}, Quat::rot_z(deg(-90))));
  add(m, cylinder(0.015, 0.9, 12), at({-0.45, 0.63, 0.07}, Quat::rot_z(deg(-90))));
  return m;
}

/// A wall clock facing +Z with its back at z = 0: dial, rim and two hands at ten past ten.
std::vector<Primitive> wall_clock(int dial_material, int rim_material, int hand_material) {
  constexpr double kR = 0.17, kThick = 0.03;
  MeshData dial, rim, hands;
  add(dial, disc(kR, kThick, 64), at({0, 0, kThick}, Quat::rot_x(deg(90))));
  add(rim, torus(kR, 0.014, 64, 12), at({0, 0, kThick - 0.004}, Quat::rot_x(deg(90))));
  add(hands, box({0.012, 0.09, 0.004}), at({0, 0, kThick + 0.004}, Quat::rot_z(deg(60))) * at({0, 0.04, 0}));
  add(hands, box({0.008, 0.13, 0.004}), at({0, 0, kThick + 0.008}, Quat::rot_z(deg(-60))) * at({0, 0.06, 0}));
  add(hands, cylinder(0.01, 0.012, 16), at({0, 0, kThick}, Quat::rot_x(deg(90))));
  return {{dial, dial_material}, {rim, rim_material}, {hands, hand_material}};
}

MeshData globe_stand_mesh() {
  MeshData m;
  add(m, lathe({{0, 0}, {0.08, 0}, {0.08, 0}, {0.07, 0.02}, {0.02, 0.03}, {0.012, 0.05}, {0.012, 0.05}, {0, 0.05}}, 32),
      {});
  // The meridian ring, tilted with the axis.
  add(m, torus(0.13, 0.004, 48, 8), at({0, 0.18, 0}, Quat::rot_z(deg(23.5)) * Quat::rot_x(deg(90))));
  add(m, cylinder(0.006, 0.06, 8), at({0, 0.045, 0}));
  return m;
}

}  // namespace

Document author_room() {
  Document doc("room");

  // Textures (sRGB). Sizes are modest; the floor and rug get 512 px since they fill views.
  const int t_floor = doc.add_texture("floor_oak", wood_planks(kSeed + 1, 512, 16, hex(0xD2A56C), hex(0x8A5A2E)));
  const int t_paper = doc.add_texture("wallpaper_floral", wallpaper_floral(256));
  const int t_lattice = doc.add_texture("wallpaper_lattice", wallpaper_lattice(256));
  const int t_paint = doc.add_texture("paint", mottled(kSeed + 2, 128, 4, hex(0xEAEAEA), 0.05));
  const int t_rug = doc.add_texture("rug", rug(512, 362));
  const int t_walnut = doc.add_texture("walnut", wood_grain(kSeed + 3, 256, 256, 9, hex(0x8B5A3C), hex(0x4A2A18)));
  const int t_beech = doc.add_texture("beech", wood_grain(kSeed + 4, 128, 128, 6, hex(0xE2BE8A), hex(0xB88A55)));
  const int t_birch = doc.add_texture("birch", wood_grain(kSeed + 5, 128, 128, 5, hex(0xEFDDBE), hex(0xCDB38C)));
  const int t_sofa = doc.add_texture("sofa_twill", fabric(kSeed + 6, 128, 32, hex(0x2F6F73), hex(0x1F4B52)));
  const int t_cushion = doc.add_texture("cushion_twill", fabric(kSeed + 7, 128, 16, hex(0xE0B040), hex(0xB5562E)));
  const int t_blocks = doc.add_texture("painting_blocks", painting_blocks(256));
  const int t_landscape = doc.add_texture("painting_landscape", painting_landscape(256, 170));
  const int t_rings = doc.add_texture("poster_rings", poster_rings(180, 256));
  const int t_waves = doc.add_texture("poster_waves", poster_waves(256, 192));
  const int t_view = doc.add_texture("window_view", window_view(256));
  const int t_card = doc.add_texture("cardboard", cardboard(128));
  const int t_porcelain = doc.add_texture("porcelain", porcelain(256, 128));
  const int t_ball = doc.add_texture("beach_ball", beach_ball(128, 64));
  const int t_checker = doc.add_texture("checker", checker(64, 8, hex(0x202020), hex(0xF0F0F0)), {true, true});
  const int t_leaf = doc.add_texture("leaves", mottled(kSeed + 8, 64, 4, hex(0x4F8A3A), 0.25));
  const int t_globe = doc.add_texture("globe", globe_map(256, 128));
  const int t_clock = doc.add_texture("clock_face", clock_face(128), {false, false});

  const auto material = [&](const std::string& name, const Vec3& srgb, int texture = -1, double roughness = 0.8,
                            double metallic = 0.0) {
    return doc.add_material({name, srgb_to_linear(srgb), texture, metallic, roughness});
  };
  const int m_floor = material("floor_oak", hex(0xFFFFFF), t_floor, 0.2);  // varnished: glossy under --shading pbr
  const int m_paper = material("wallpaper_floral", hex(0xFFFFFF), t_paper);
  const int m_lattice = material("wallpaper_lattice", hex(0xFFFFFF), t_lattice);
  const int m_paint_white = material("paint_warm_white", hex(0xF4EDE1), t_paint);
  const int m_paint_terracotta = material("paint_terracotta", hex(0xC8745A), t_paint);
  const int m_plaster = material("plaster_exterior", hex(0xB9B4AA), t_paint);
  const int m_trim = material("trim_white", hex(0xF6F6F2), t_paint, 0.5);
  const int m_rug = material("rug", hex(0xFFFFFF), t_rug, 0.95);
  const int m_walnut = material("walnut", hex(0xFFFFFF), t_walnut, 0.5);
  const int m_beech = material("beech", hex(0xFFFFFF), t_beech, 0.6);
  const int m_birch = material("birch", hex(0xFFFFFF), t_birch, 0.6);
  const int m_sofa = material("sofa_twill", hex(0xFFFFFF), t_sofa, 0.95);
  const int m_cushion = material("cushion_twill", hex(0xFFFFFF), t_cushion, 0.95);
  const int m_black_wood = material("black_stain", hex(0x2B2320), -1, 0.6);
  const int m_gilt = material("gilt_frame", hex(0xB8903E), -1, 0.4, 1.0);
  const int m_dark_frame = material("dark_frame", hex(0x2E2A28), -1, 0.5);
  const int m_blocks = material("painting_blocks", hex(0xFFFFFF), t_blocks);
  const int m_landscape = material("painting_landscape", hex(0xFFFFFF), t_landscape);
  const int m_rings = material("poster_rings", hex(0xFFFFFF), t_rings);
  const int m_waves = material("poster_waves", hex(0xFFFFFF), t_waves);
  const int m_view = material("window_view", hex(0xFFFFFF), t_view, 0.1);
  const int m_card = material("cardboard", hex(0xFFFFFF), t_card, 0.9);
  const int m_porcelain = material("porcelain", hex(0xFFFFFF), t_porcelain, 0.2);
  const int m_ball = material("beach_ball", hex(0xFFFFFF), t_ball, 0.4);
  const int m_checker = material("checker", hex(0xFFFFFF), t_checker, 0.5);
  const int m_leaf = material("leaves", hex(0xFFFFFF), t_leaf, 0.7);
  const int m_mug = material("glaze_red", hex(0xB3262B), -1, 0.2);
  const int m_bowl = material("glaze_cream", hex(0xE9DCC0), -1, 0.3);
  const int m_bottle = material("glass_green", hex(0x2E6B3A), -1, 0.1);
  const int m_apple = material("apple_red", hex(0xA8201A), -1, 0.4);
  const int m_apple_green = material("apple_green", hex(0x8DB33A), -1, 0.4);
  const int m_orange = material("orange_peel", hex(0xE8841E), -1, 0.6);
  const int m_metal = material("brushed_steel", hex(0xA7A9AC), -1, 0.35, 1.0);
  const int m_shade = material("lampshade_linen", hex(0xEFE3C8), t_paint, 0.9);
  const int m_terracotta = material("terracotta", hex(0xB65C38), t_paint, 0.9);
  const int m_soil = material("soil", hex(0x3B2A1E), t_paint, 1.0);
  const int m_radiator = material("radiator_enamel", hex(0xECECE8), -1, 0.4);
  const int m_book_cover = material("book_covers", hex(0xFFFFFF), -1, 0.7);  // colours from COLOR_0
  const int m_book_a = material("book_blue", hex(0x27466E), -1, 0.7);
  const int m_book_b = material("book_ochre", hex(0xC99A3B), -1, 0.7);
  const int m_globe = material("globe", hex(0xFFFFFF), t_globe, 0.3);
  const int m_clock = material("clock_face", hex(0xFFFFFF), t_clock, 0.3);
  const int m_brass = material("brass", hex(0xC9A24A), -1, 0.3, 1.0);

  // ---- shell
  const double half_w = 0.5 * kWidth, half_d = 0.5 * kDepth;
  const int floor_mesh =
      doc.add_mesh("floor", box({kWidth + 2 * kWall, 0.05, kDepth + 2 * kWall}, BoxUv::kMetric, 2.4), m_floor);
  doc.add_node({"floor", floor_mesh, {0, -0.025, 0}});

  const int walls = doc.add_node({"walls"});
  doc.add_node({"wall_north", doc.add_mesh("wall_north", wall(kWidth + 2 * kWall, 0.6, m_paper, m_plaster)),
                {0, 0.5 * kHeight, -half_d - 0.5 * kWall}},
               walls);
  doc.add_node({"wall_south", doc.add_mesh("wall_south", wall(kWidth + 2 * kWall, 1.0, m_paint_white, m_plaster)),
                {0, 0.5 * kHeight, half_d + 0.5 * kWall}, Quat::rot_y(deg(180))},
               walls);
  doc.add_node({"wall_east", doc.add_mesh("wall_east", wall(kDepth, 0.5, m_lattice, m_plaster)),
                {half_w + 0.5 * kWall, 0.5 * kHeight, 0}, Quat::rot_y(deg(-90))},
               walls);
  doc.add_node({"wall_west", doc.add_mesh("wall_west", wall(kDepth, 1.0, m_paint_terracotta, m_plaster)),
                {-half_w - 0.5 * kWall, 0.5 * kHeight, 0}, Quat::rot_y(deg(90))},
               walls);
  MeshData skirting;
  add(skirting, box({kWidth, 0.1, 0.015}), at({0, 0.05, -half_d + 0.0075}));
  add(skirting, box({kWidth, 0.1, 0.015}), at({0, 0.05, half_d - 0.0075}));
  add(skirting, box({0.015, 0.1, kDepth - 0.03}), at({half_w - 0.0075, 0.05, 0}));
  add(skirting, box({0.015, 0.1, kDepth - 0.03}), at({-half_w + 0.0075, 0.05, 0}));
  doc.add_node({"skirting_boards", doc.add_mesh("skirting_boards", skirting, m_trim)}, walls);

  // Door on the south wall, with its casing and a lever handle.
  MeshData door_leaf = box({0.86, 2.03, 0.04}, BoxUv::kPerFace);
  // Two raised panels on the room side.
  add(door_leaf, box({0.6, 0.75, 0.012}), at({0, 0.5, 0.026}));
  add(door_leaf, box({0.6, 0.75, 0.012}), at({0, -0.45, 0.026}));
  MeshData casing;
  add(casing, box({0.07, 2.1, 0.02}), at({-0.465, 1.05, 0.01}));
  add(casing, box({0.07, 2.1, 0.02}), at({0.465, 1.05, 0.01}));
  add(casing, box({1.0, 0.07, 0.02}), at({0, 2.135, 0.01}));
  const int door_frame =
      doc.add_node({"door_casing", doc.add_mesh("door_casing", casing, m_trim), {-1.5, 0, half_d}, Quat::rot_y(deg(180))},
                   walls);
  const int door = doc.add_node({"door", doc.add_mesh("door", door_leaf, m_trim), {0, 1.03, 0.02}}, door_frame);
  MeshData lever;  // rose plate, neck, bar and knob, from the door face outwards
  add(lever, cylinder(0.025, 0.012, 20), at({}, Quat::rot_x(deg(90))));
  add(lever, cylinder(0.008, 0.05, 12), at({}, Quat::rot_x(deg(90))));
  add(lever, cylinder(0.009, 0.12, 12), at({0, 0, 0.05}, Quat::rot_z(deg(90))));
  add(lever, sphere(0.012, 12, 6), at({-0.12, 0, 0.05}));
  doc.add_node({"door_handle", doc.add_mesh("door_handle", lever, m_metal), {0.33, -0.05, 0.02}}, door);

  // Window, radiator and poster on the west wall (local +Z faces the room: rot_y(+90)).
  const Quat face_east = Quat::rot_y(deg(90));
  doc.add_node({"window", doc.add_mesh("window", window_unit(m_trim, m_view)), {-half_w, 1.55, 0.4}, face_east});
  doc.add_node({"radiator", doc.add_mesh("radiator", radiator_mesh(), m_radiator), {-half_w, 0, 0.4}, face_east});
  doc.add_node({"poster_rings",
                doc.add_mesh("poster_rings", framed_picture(0.6, 0.85, 0.025, m_dark_frame, m_rings)),
                {-half_w, 1.5, -1.3},
                face_east});

  // Pictures on the other walls.
  doc.add_node({"painting_blocks",
                doc.add_mesh("painting_blocks", framed_picture(0.8, 0.8, 0.05, m_black_wood, m_blocks)),
                {0.7, 1.55, -half_d}});
  doc.add_node({"painting_landscape",
                doc.add_mesh("painting_landscape", framed_picture(1.2, 0.8, 0.06, m_gilt, m_landscape)),
                {half_w, 1.6, 0.3},
                Quat::rot_y(deg(-90))});
  doc.add_node({"poster_waves",
                doc.add_mesh("poster_waves", framed_picture(0.8, 0.6, 0.02, m_dark_frame, m_waves)),
                {0.6, 1.5, half_d},
                Quat::rot_y(deg(180)) * Quat::rot_z(deg(2.5))});  // hung slightly crooked

  // Rug.
  doc.add_node({"rug", doc.add_mesh("rug", box({2.4, 0.012, 1.7}), m_rug), {0.1, 0.006, 0.05}, Quat::rot_y(deg(5))});

  // Dining set: a group whose transform the table and chairs inherit.
  const int dining = doc.add_node({"dining_set", -1, {0.1, 0, -0.05}, Quat::rot_y(deg(12))});
  const int table = doc.add_node({"table", doc.add_mesh("table", table_mesh(), m_walnut)}, dining);
  const int chair = doc.add_mesh("chair", chair_mesh(), m_beech);
  doc.add_node({"chair_north", chair, {-0.3, 0, -0.55}}, dining);
  doc.add_node({"chair_south", chair, {0.25, 0, 0.62}, Quat::rot_y(deg(180))}, dining);
  doc.add_node({"chair_east", chair, {0.98, 0, 0.05}, Quat::rot_y(deg(-90))}, dining);
  doc.add_node({"chair_pulled_out", chair, {-1.05, 0, 0.25}, Quat::rot_y(deg(90 + 28))}, dining);

  // On the table (table-top surface at y = 0.77 in the table frame).
  constexpr double kTop = 0.77;
  doc.add_node({"mug", doc.add_mesh("mug", mug_mesh(), m_mug), {0.35, kTop, 0.18}, Quat::rot_y(deg(-40))}, table);
  const int bowl = doc.add_node({"fruit_bowl", doc.add_mesh("fruit_bowl", bowl_mesh(), m_bowl), {-0.15, kTop, -0.05}},
                                table);
  const MeshData fruit = sphere(0.038, 32, 16);
  doc.add_node({"apple_red", doc.add_mesh("apple_red", fruit, m_apple), {0.03, 0.052, 0.02}, {}, {1, 0.9, 1}}, bowl);
  doc.add_node({"apple_green", doc.add_mesh("apple_green", fruit, m_apple_green), {-0.045, 0.055, 0.01}, {}, {1, 0.9, 1}},
               bowl);
  doc.add_node({"orange", doc.add_mesh("orange", sphere(0.042, 32, 16), m_orange), {0.0, 0.06, -0.05}}, bowl);
  doc.add_node({"vase", doc.add_mesh("vase", vase_mesh(), m_porcelain), {-0.5, kTop, 0.2}}, table);
  doc.add_node({"bottle", doc.add_mesh("bottle", bottle_mesh(), m_bottle),
                {0.45, kTop + 0.035, -0.2},
                Quat::rot_y(deg(30)) * Quat::rot_z(deg(90))},
               table);
  doc.add_node({"checker_cube", doc.add_mesh("checker_cube", box({0.1, 0.1, 0.1}), m_checker),
                {0.15, kTop + 0.05, 0.2},
                Quat::rot_y(deg(35))},
               table);
  doc.add_node({"book_blue", doc.add_mesh("book_blue", box({0.17, 0.03, 0.24}), m_book_a),
                {0.55, kTop + 0.015, 0.05},
                Quat::rot_y(deg(8))},
               table);
  doc.add_node({"book_ochre", doc.add_mesh("book_ochre", box({0.15, 0.025, 0.21}), m_book_b),
                {0.55, kTop + 0.0425, 0.05},
                Quat::rot_y(deg(-15))},
               table);

  // Bookshelf on the north wall with books (vertex colours).
  constexpr double kShelfTops[] = {0.1, 0.46, 0.82, 1.18, 1.54};
  const int shelf = doc.add_node(
      {"bookshelf", doc.add_mesh("bookshelf", bookshelf_mesh(1.0, 1.85, 0.32, kShelfTops, 5), m_birch), {-1.3, 0, -half_d}});
  doc.add_node({"books", doc.add_mesh("books", books(1.0 - 0.044, kShelfTops, 4, 0.31), m_book_cover)}, shelf);
  doc.add_node({"keepsake_box", doc.add_mesh("keepsake_box", box({0.22, 0.12, 0.16}), m_checker),
                {0.2, kShelfTops[4] + 0.06, 0.16},
                Quat::rot_y(deg(-10))},
               shelf);
  doc.add_node({"shelf_vase", doc.add_mesh("shelf_vase", vase_mesh(), m_porcelain), {-0.25, kShelfTops[4], 0.16}, {},
                {0.8, 0.8, 0.8}},
               shelf);

  // On top of the bookshelf: a globe whose sphere is a child node tilted by the Earth's axis.
  const int stand = doc.add_node(
      {"globe_stand", doc.add_mesh("globe_stand", globe_stand_mesh(), m_brass), {0.25, 1.85, 0.16}, Quat::rot_y(deg(-30))},
      shelf);
  doc.add_node({"globe", doc.add_mesh("globe", sphere(0.12, 64, 32), m_globe), {0, 0.18, 0},
                Quat::rot_z(deg(23.5)) * Quat::rot_y(deg(70))},
               stand);

  // A clock above the door-side of the south wall.
  doc.add_node({"wall_clock", doc.add_mesh("wall_clock", wall_clock(m_clock, m_gilt, m_black_wood)),
                {-0.4, 2.05, half_d},
                Quat::rot_y(deg(180))});

  // Sofa against the east wall, facing the room, with two squashed-sphere pillows.
  const int sofa_node = doc.add_node({"sofa", doc.add_mesh("sofa", sofa(m_sofa, m_cushion, m_black_wood)),
                                      {half_w - 0.45, 0, 0.3},
                                      Quat::rot_y(deg(-90))});
  const int pillow = doc.add_mesh("pillow", sphere(0.2, 48, 24), m_cushion);
  doc.add_node({"pillow_left", pillow, {-0.55, 0.66, -0.18}, Quat::rot_y(deg(20)) * Quat::rot_x(deg(-15)), {1, 0.95, 0.35}},
               sofa_node);
  doc.add_node({"pillow_right", pillow, {0.55, 0.64, -0.16}, Quat::rot_y(deg(-25)) * Quat::rot_z(deg(10)), {1.05, 0.9, 0.35}},
               sofa_node);

  // Corners: lamp (north-east), plant (north-west), boxes (south-east); a ball on the floor.
  doc.add_node({"floor_lamp", doc.add_mesh("floor_lamp", floor_lamp(m_metal, m_shade)), {half_w - 0.35, 0, -half_d + 0.4}});
  doc.add_node({"potted_plant", doc.add_mesh("potted_plant", potted_plant(m_terracotta, m_soil, m_leaf)),
                {-half_w + 0.3, 0, -half_d + 0.3}});
  const int carton = doc.add_mesh("carton", box({1, 1, 1}), m_card);
  const int stack = doc.add_node({"carton_stack", -1, {half_w - 0.5, 0, half_d - 0.4}});
  doc.add_node({"carton_large", carton, {0, 0.225, 0}, Quat::rot_y(deg(4)), {0.6, 0.45, 0.45}}, stack);
  doc.add_node({"carton_medium", carton, {0.02, 0.625, 0.01}, Quat::rot_y(deg(-9)), {0.5, 0.35, 0.4}}, stack);
  doc.add_node({"carton_small", carton, {-0.05, 0.95, 0.0}, Quat::rot_y(deg(27)), {0.35, 0.3, 0.3}}, stack);
  doc.add_node({"carton_loose", carton, {-0.75, 0.2, -0.05}, Quat::rot_y(deg(41)), {0.4, 0.4, 0.4}}, stack);
  doc.add_node({"beach_ball", doc.add_mesh("beach_ball", sphere(0.15, 64, 32), m_ball),
                {-0.9, 0.15, 1.25},
                Quat::axis_angle({1, 0, 1}, deg(40))});
  return doc;
}

}  // namespace author
