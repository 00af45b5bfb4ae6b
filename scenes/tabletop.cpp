// tabletop.gltf: a round table top 1 m across (top surface at y = 0, centred on the origin)
// with a dozen small objects on it, for ring rigs looking inward at an object set.
#include <algorithm>
#include <cmath>

#include "objects.hpp"
#include "random.hpp"
#include "scenes.hpp"
#include "textures.hpp"

namespace author {
namespace {

constexpr std::uint64_t kSeed = 0x5441424C0001ull;  // "TABL" 1

// ---------------------------------------------------------------- textures

/// Red gingham: crossing half-tone stripes; `checks` checks across the texture.
Image gingham(int size, int checks) {
  return make_image(size, size, [&](double u, double v) {
    const bool su = std::fmod(u * checks, 1.0) < 0.5, sv = std::fmod(v * checks, 1.0) < 0.5;
    const double ink = (su ? 0.5 : 0.0) + (sv ? 0.5 : 0.0);
    const Vec3 c = lerp(hex(0xF7F3EC), hex(0xC0262D), ink);
    const double thread = 0.93 + 0.07 * std::sin(u * size * kPi) * std::sin(v * size * kPi);
    return c * thread * (0.95 + 0.08 * fbm(kSeed + 1, u * 20.0, v * 20.0, 3));
  });
}

/// Mug glaze: navy and white bands with a row of dots (u around the mug, v from the rim).
Image mug_bands(int width, int height) {
  return make_image(width, height, [](double u, double v) {
    const double y = v * 10.0;
    const int band = static_cast<int>(std::floor(y));
    Vec3 c = band % 2 == 0 ? hex(0x1F3A68) : hex(0xF4F1EA);
    if (band == 4 || band == 5) {
      c = hex(0xF4F1EA);
      const double dx = u * 24.0 - std::floor(u * 24.0) - 0.5, dy = (y - 5.0) * 0.5;
      if (dx * dx + dy * dy < 0.09) {
        c = hex(0xE0493B);
      }
    }
    return c;
  });
}

/// A cereal-box label: yellow field, red roundel, a blue banner and "text".
Image cereal_label(int size) {
  return make_image(size, size, [](double u, double v) {
    Vec3 c = hex(0xF6C21C);
    const double r = std::hypot(u - 0.5, v - 0.38);
    if (r < 0.26) {
      c = r < 0.2 ? hex(0xD7261E) : hex(0xFFFFFF);
    }
    if (r < 0.12 && v > 0.38) {
      c = hex(0x8A5A2B);  // the bowl of cereal
    }
    if (v > 0.72 && v < 0.9) {
      c = hex(0x1F5FAF);
      const bool ink = u > 0.1 && u < 0.9 && std::fmod(v, 0.06) < 0.03 && std::fmod(u * 7.0, 1.0) < 0.8;
      if (ink) {
        c = hex(0xFFFFFF);
      }
    }
    if (std::fabs((u - v) - 0.55) < 0.05) {
      c = hex(0x2FA84F);  // corner flash
    }
    return c;
  });
}

/// Doughnut: pink icing with sprinkles on the top of the torus, golden dough below.
/// u runs around the ring, v around the tube from the outer equator (v = 0) over the top.
Image doughnut(int width, int height) {
  constexpr std::uint32_t kSprinkles[] = {0xFFFFFF, 0x3AA0E0, 0xF2D03B, 0x6BC46D, 0x8E44AD};
  return make_image(width, height, [&](double u, double v) {
    const double edge = 0.04 * std::sin(u * 2.0 * kPi * 9.0) + 0.02 * std::sin(u * 2.0 * kPi * 23.0);
    const bool icing = v > 0.02 + edge * 0.5 && v < 0.48 - edge * 0.5;
    if (!icing) {
      return hex(0xC98A4B) * (0.85 + 0.25 * fbm(kSeed + 2, u * 40.0, v * 20.0, 3));
    }
    // Sprinkles: at most one short rotated bar per cell.
    const double cu = u * 64.0, cv = v * 32.0;
    const auto i = static_cast<std::int64_t>(std::floor(cu)), j = static_cast<std::int64_t>(std::floor(cv));
    const std::uint64_t h = hash64(kSeed + 3, i, j);
    if (to_unit(h) < 0.45) {
      const double a = 2.0 * kPi * to_unit(mix64(h));
      const double x = cu - static_cast<double>(i) - 0.5, y = cv - static_cast<double>(j) - 0.5;
      const double along = x * std::cos(a) + y * std::sin(a), across = -x * std::sin(a) + y * std::cos(a);
      if (std::fabs(along) < 0.35 && std::fabs(across) < 0.1) {
        return hex(kSprinkles[mix64(h + 1) % 5u]);
      }
    }
    return hex(0xF28DB2);
  });
}

/// Party hat: spiral stripes (u around the cone, v from the apex).
Image party_hat(int size) {
  return make_image(size, size, [](double u, double v) {
    const double s = wrap01(u * 5.0 + v * 2.0);
    if (s < 0.33) {
      return hex(0x7B2FBE);
    }
    return s < 0.66 ? hex(0x20B2AA) : hex(0xFFD23F);
  });
}

/// Soda can: red body with a white wave, silver ends (the lathe's v covers caps and side).
Image can_label(int width, int height) {
  return make_image(width, height, [](double u, double v) {
    if (v < 0.18 || v > 0.82) {
      return hex(0xC9CDD2) * (0.9 + 0.1 * std::cos(v * 120.0));
    }
    const double wave = 0.5 + 0.08 * std::sin(2.0 * kPi * u * 2.0);
    if (std::fabs(v - wave) < 0.035) {
      return hex(0xFFFFFF);
    }
    return v < wave ? hex(0xC8102E) : hex(0x8C0B20);
  });
}

// ---------------------------------------------------------------- geometry

MeshData& add(MeshData& mesh, const MeshData& part, const Affine& where) {
  mesh.append(part, where);
  return mesh;
}

/// A sitting rabbit, about 20 cm nose to tail, facing +Z, fur colours in COLOR_0.
MeshData bunny() {
  const Vec3 white = srgb_to_linear(hex(0xF1EDE4)), brown = srgb_to_linear(hex(0x9A6A45));
  MeshData m;
  const auto fur = [&](MeshData part, std::uint64_t seed) {
    part.colors.resize(part.positions.size());
    for (std::size_t i = 0; i < part.positions.size(); ++i) {
      const Vec3& p = part.positions[i];
      const double n = fbm(seed, p.x * 25.0, p.y * 25.0, p.z * 25.0, 4);
      part.colors[i] = lerp(white, brown, std::clamp((n - 0.45) * 6.0, 0.0, 1.0));
    }
    return part;
  };
  // Body, haunches and chest, then the head, ears, tail and feet.
  add(m, fur(blob({0.065, 0.06, 0.085}, 0.06, 2.0, kSeed + 10, 96, 48, 0.85), kSeed + 20), at({0, 0.051, -0.01}));
  for (const double side : {-1.0, 1.0}) {
    add(m, fur(blob({0.03, 0.04, 0.05}, 0.05, 2.0, kSeed + 11, 48, 24, 0.8), kSeed + 21),
        at({side * 0.045, 0.034, -0.035}));
    add(m, fur(blob({0.014, 0.01, 0.035}, 0.05, 2.0, kSeed + 12, 32, 16, 0.6), kSeed + 22),
        at({side * 0.03, 0.008, 0.06}));
  }
  MeshData head = fur(blob({0.04, 0.038, 0.048}, 0.05, 2.0, kSeed + 13, 64, 32), kSeed + 23);
  const Affine head_at = at({0, 0.115, 0.065}, Quat::rot_x(deg(15)));
  add(m, head, head_at);
  for (const double side : {-1.0, 1.0}) {
    MeshData ear = fur(blob({0.012, 0.05, 0.02}, 0.04, 2.0, kSeed + 14, 32, 16), kSeed + 24);
    add(m, ear, head_at * at({side * 0.018, 0.065, -0.015}, Quat::rot_z(deg(-side * 12)) * Quat::rot_x(deg(-25))));
    MeshData eye = sphere(0.007, 16, 8);
    eye.paint(srgb_to_linear(hex(0x101010)));
    add(m, eye, head_at * at({side * 0.028, 0.012, 0.032}));
  }
  MeshData nose = sphere(0.006, 12, 6);
  nose.paint(srgb_to_linear(hex(0xD98C9A)));
  add(m, nose, head_at * at({0, -0.002, 0.048}));
  MeshData tail = sphere(0.018, 24, 12);
  tail.paint(white);
  add(m, tail, at({0, 0.045, -0.095}));
  return m;
}

}  // namespace

Document author_tabletop() {
  Document doc("tabletop");

  const int t_cloth = doc.add_texture("gingham", gingham(512, 40));
  const int t_mug = doc.add_texture("mug_bands", mug_bands(256, 128));
  const int t_cereal = doc.add_texture("cereal_label", cereal_label(256));
  const int t_donut = doc.add_texture("doughnut", doughnut(256, 128));
  const int t_hat = doc.add_texture("party_hat", party_hat(128));
  const int t_can = doc.add_texture("can_label", can_label(256, 128));
  const int t_ball = doc.add_texture("beach_ball", beach_ball(128, 64));
  const int t_checker = doc.add_texture("checker", checker(64, 4, hex(0x1E6FD9), hex(0xF5F5F5)), {true, true});
  const int t_wood = doc.add_texture("oak", wood_grain(kSeed + 4, 128, 128, 5, hex(0xD9B07A), hex(0xA8753F)));

  const auto material = [&](const std::string& name, const Vec3& srgb, int texture = -1, double roughness = 0.7,
                            double metallic = 0.0) {
    return doc.add_material({name, srgb_to_linear(srgb), texture, metallic, roughness});
  };
  const int m_cloth = material("gingham", hex(0xFFFFFF), t_cloth, 0.95);
  const int m_mug = material("mug_bands", hex(0xFFFFFF), t_mug, 0.2);
  const int m_mug_yellow = material("glaze_yellow", hex(0xF2B807), -1, 0.2);
  const int m_cereal = material("cereal_label", hex(0xFFFFFF), t_cereal, 0.6);
  const int m_donut = material("doughnut", hex(0xFFFFFF), t_donut, 0.6);
  const int m_hat = material("party_hat", hex(0xFFFFFF), t_hat, 0.6);
  const int m_can = material("can_label", hex(0xFFFFFF), t_can, 0.3, 1.0);
  const int m_ball = material("beach_ball", hex(0xFFFFFF), t_ball, 0.4);
  const int m_checker = material("checker", hex(0xFFFFFF), t_checker, 0.5);
  const int m_fur = material("fur", hex(0xFFFFFF), -1, 0.9);  // colours from COLOR_0
  const int m_bowl = material("glaze_teal", hex(0x2A9D8F), -1, 0.2);
  const int m_grape = material("grape", hex(0x5B2A6E), -1, 0.3);
  const int m_orange = material("orange_peel", hex(0xF08A1C), -1, 0.6);
  const int m_vase = material("glaze_terracotta", hex(0xC0643E), -1, 0.4);
  const int m_ring = material("plastic_green", hex(0x3DBE5A), -1, 0.3);
  const int m_block_red = material("block_red", hex(0xD93A2B), t_wood, 0.5);
  const int m_block_blue = material("block_blue", hex(0x3F6FD9), t_wood, 0.5);

  const int root = doc.add_node({"tabletop"});
  const int table = doc.add_node({"table_top", doc.add_mesh("table_top", disc(0.5, 0.03, 128), m_cloth)}, root);

  // Bunny (vertex colours).
  doc.add_node({"bunny", doc.add_mesh("bunny", bunny(), m_fur), {-0.2, 0, 0.15}, Quat::rot_y(deg(35))}, table);

  // Two mugs from the same geometry, one patterned, one plain.
  doc.add_node({"mug_banded", doc.add_mesh("mug_banded", mug_mesh(), m_mug), {0.2, 0, 0.2}, Quat::rot_y(deg(-20))},
               table);
  doc.add_node({"mug_yellow", doc.add_mesh("mug_yellow", mug_mesh(), m_mug_yellow), {0.02, 0, 0.34},
                Quat::rot_y(deg(110))},
               table);

  // Cereal box standing, turned.
  doc.add_node({"cereal_box", doc.add_mesh("cereal_box", box({0.19, 0.27, 0.07}), m_cereal), {-0.06, 0.135, -0.28},
                Quat::rot_y(deg(20))},
               table);

  // Bowl with an orange and grapes.
  const int bowl = doc.add_node({"bowl", doc.add_mesh("bowl", bowl_mesh(), m_bowl), {0.02, 0, -0.02}}, table);
  doc.add_node({"orange", doc.add_mesh("orange", blob({0.04, 0.038, 0.04}, 0.015, 12.0, kSeed + 30, 48, 24), m_orange),
                {0.03, 0.05, 0.01}},
               bowl);
  MeshData grapes;
  Rng rng(kSeed + 31);
  for (int k = 0; k < 9; ++k) {
    const double a = 2.0 * kPi * k / 9.0;
    add(grapes, sphere(0.012, 16, 8),
        at({-0.045 + 0.022 * std::cos(a) + rng.uniform(-0.004, 0.004), 0.032 + 0.012 * (k % 3),
            -0.02 + 0.022 * std::sin(a)}));
  }
  doc.add_node({"grapes", doc.add_mesh("grapes", grapes, m_grape)}, bowl);

  // Ball, doughnut, a ring standing on its edge, a party hat, a vase, a can on its side.
  doc.add_node({"beach_ball", doc.add_mesh("beach_ball", sphere(0.06, 48, 24), m_ball), {0.3, 0.06, -0.02},
                Quat::axis_angle({1, 0, 0.5}, deg(70))},
               table);
  doc.add_node({"doughnut", doc.add_mesh("doughnut", torus(0.04, 0.021, 64, 32), m_donut), {-0.33, 0.021, -0.04},
                Quat::rot_y(deg(15))},
               table);
  doc.add_node({"ring", doc.add_mesh("ring", torus(0.045, 0.01, 64, 16), m_ring), {-0.14, 0.055, 0.38},
                Quat::rot_y(deg(40)) * Quat::rot_x(deg(90))},
               table);
  doc.add_node({"party_hat", doc.add_mesh("party_hat", cone(0.045, 0.12, 48), m_hat), {0.28, 0, -0.26}}, table);
  doc.add_node({"vase", doc.add_mesh("vase", vase_mesh(), m_vase), {0.38, 0, 0.1}, {}, {0.8, 0.8, 0.8}}, table);
  doc.add_node({"soda_can", doc.add_mesh("soda_can", cylinder(0.033, 0.122, 48), m_can), {-0.3, 0.033, -0.27},
                Quat::rot_y(deg(60)) * Quat::rot_z(deg(90))},
               table);

  // Toy blocks stacked: each block is the child of the one below it.
  const int block = doc.add_mesh("block", box({0.05, 0.05, 0.05}), m_block_red);
  const int block_blue = doc.add_mesh("block_blue", box({0.05, 0.05, 0.05}), m_block_blue);
  const int b0 = doc.add_node({"block_bottom", block, {0.13, 0.025, -0.24}, Quat::rot_y(deg(10))}, table);
  const int b1 = doc.add_node({"block_middle", block_blue, {0.004, 0.05, -0.003}, Quat::rot_y(deg(25))}, b0);
  doc.add_node({"block_top", doc.add_mesh("block_checker", box({0.05, 0.05, 0.05}), m_checker), {-0.003, 0.05, 0.004},
                Quat::rot_y(deg(-40))},
               b1);
  return doc;
}

}  // namespace author
