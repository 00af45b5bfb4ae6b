#include "objects.hpp"

#include <algorithm>
#include <cmath>

#include "random.hpp"
#include "scenes.hpp"

namespace author {

/// A mug 9.5 cm tall: a lathe body with an open top and a torus handle.
MeshData mug_mesh() {
  MeshData m = lathe({{0, 0},
                      {0.037, 0},
                      {0.037, 0},
                      {0.040, 0.004},
                      {0.040, 0.095},
                      {0.040, 0.095},
                      {0.035, 0.095},
                      {0.035, 0.095},
                      {0.035, 0.008},
                      {0.035, 0.008},
                      {0, 0.008}},
                     40);
  m.append(torus(0.026, 0.0065, 24, 12), at({0.046, 0.05, 0}, Quat::rot_x(deg(90)), {1.0, 1.0, 1.25}));
  return m;
}

MeshData bowl_mesh() {
  return lathe({{0, 0},
                {0.05, 0},
                {0.05, 0},
                {0.055, 0.01},
                {0.08, 0.03},
                {0.105, 0.058},
                {0.118, 0.08},
                {0.118, 0.08},
                {0.111, 0.08},
                {0.111, 0.08},
                {0.097, 0.056},
                {0.07, 0.03},
                {0.04, 0.018},
                {0, 0.015}},
               48);
}

/// A 30 cm baluster vase, open at the top.
MeshData vase_mesh() {
  std::vector<Vec2> profile{{0, 0},          {0.045, 0},      {0.045, 0},      {0.06, 0.02},
                            {0.075, 0.05},   {0.083, 0.09},   {0.08, 0.13},    {0.065, 0.17},
                            {0.045, 0.205},  {0.033, 0.235},  {0.031, 0.26},   {0.036, 0.285},
                            {0.045, 0.3}};
  // Rim, then a short bore that stays inside the narrow neck.
  constexpr double kBore = 0.026;
  const Vec2 lip = profile.back();
  profile.push_back(lip);
  profile.push_back({kBore, lip.y});
  profile.push_back({kBore, lip.y});
  profile.push_back({kBore, lip.y - 0.05});
  profile.push_back({kBore, lip.y - 0.05});
  profile.push_back({0, lip.y - 0.05});
  return lathe(profile, 64);
}

MeshData bottle_mesh() {
  return lathe({{0, 0},
                {0.033, 0},
                {0.033, 0},
                {0.035, 0.005},
                {0.035, 0.17},
                {0.03, 0.2},
                {0.016, 0.23},
                {0.013, 0.26},
                {0.013, 0.28},
                {0.013, 0.28},
                {0, 0.28}},
               32);
}

MeshData blob(const Vec3& radii, double bumpiness, double frequency, std::uint64_t seed, int segments, int rings,
              double flat_bottom) {
  MeshData m = sphere(1.0, segments, rings);
  for (Vec3& p : m.positions) {
    const double n = fbm(seed, p.x * frequency + 11.5, p.y * frequency + 7.25, p.z * frequency + 3.125, 4);
    p = mul(p, radii) * (1.0 + 2.0 * bumpiness * (n - 0.5));
    if (flat_bottom > 0.0) {
      p.y = std::max(p.y, -flat_bottom * radii.y);
    }
  }
  smooth_normals(m);
  return m;
}

}  // namespace author
