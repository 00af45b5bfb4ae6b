#pragma once
// Analytic clouds for the registration tests: a non-symmetric union of three orthogonal plane
// patches (a corner), a sphere and a box, sampled on grids with exact normals and a smooth colour
// texture quantised to 8 bits (so PLY round trips are exact). Known transforms and perturbations.
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Geometry>

#include "synthreg/dataset.hpp"
#include "synthreg/registration/cloud.hpp"

namespace synthreg::reg::test_shapes {

inline Vec3f texture(const Vec3d& p) {
  auto q = [](double v) { return static_cast<float>(std::round(255.0 * (0.5 + 0.45 * v)) / 255.0); };
  return Vec3f(q(std::sin(9.0 * p.x() + 2.0 * p.z())), q(std::sin(7.0 * p.y() + 3.0 * p.x())),
               q(std::cos(8.0 * p.z() - 4.0 * p.y())));
}

/// `spacing` m between samples, jittered by up to ±0.4·spacing within each surface (a regular
/// grid would let point-to-point ICP lock onto a copy shifted by one cell).
inline Cloud corner_scene(double spacing = 0.02, unsigned seed = 1234) {
  Cloud c;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u01(-0.4, 0.4);
  auto jitter = [&] { return spacing * u01(rng); };
  auto add = [&](const Vec3d& p, const Vec3d& n) {
    c.points.push_back(p);
    c.normals.push_back(n);
    c.colors.push_back(texture(p));
  };
  const int n = static_cast<int>(std::round(1.0 / spacing));
  for (int i = 0; i <= n; ++i)
    for (int j = 0; j <= n; ++j) {
      const double a = std::clamp(i * spacing + jitter(), 0.0, 1.0), b = std::clamp(j * spacing + jitter(), 0.0, 1.0);
      add(Vec3d(a, b * 0.8, 0.0), Vec3d::UnitZ());                 // floor 1.0 × 0.8
      if (j * spacing <= 0.6) add(Vec3d(0.0, a * 0.8, b), Vec3d::UnitX());  // wall x = 0, 0.8 × 0.6
      if (j * spacing <= 0.5) add(Vec3d(a * 0.9, 0.0, b), Vec3d::UnitY());  // wall y = 0, 0.9 × 0.5
    }
  // Sphere (Fibonacci sampling) and an axis-aligned box standing on the floor.
  const Vec3d centre(0.55, 0.45, 0.25);
  const double r = 0.15;
  const int ns = static_cast<int>(4.0 * M_PI * r * r / (spacing * spacing));
  for (int k = 0; k < ns; ++k) {
    const double z = 1.0 - (2.0 * k + 1.0) / ns;
    const double phi = k * M_PI * (3.0 - std::sqrt(5.0));
    const Vec3d d(std::sqrt(1 - z * z) * std::cos(phi), std::sqrt(1 - z * z) * std::sin(phi), z);
    if (centre.z() + r * d.z() < 0.01) continue;
    add(centre + r * d, d);
  }
  const Vec3d lo(0.2, 0.15, 0.0), hi(0.35, 0.45, 0.2);
  const int nb = static_cast<int>(0.3 / spacing);
  for (int i = 0; i <= nb; ++i)
    for (int j = 0; j <= nb; ++j) {
      const double u = std::clamp((i + jitter() / spacing) / nb, 0.0, 1.0);
      const double v = std::clamp((j + jitter() / spacing) / nb, 0.0, 1.0);
      add(Vec3d(lo.x() + u * (hi.x() - lo.x()), lo.y() + v * (hi.y() - lo.y()), hi.z()), Vec3d::UnitZ());
      add(Vec3d(hi.x(), lo.y() + u * (hi.y() - lo.y()), lo.z() + v * (hi.z() - lo.z())), Vec3d::UnitX());
      add(Vec3d(lo.x() + u * (hi.x() - lo.x()), hi.y(), lo.z() + v * (hi.z() - lo.z())), Vec3d::UnitY());
    }
  return c;
}

inline Mat4d pose(double angle_deg, const Vec3d& axis, const Vec3d& t) {
  Mat4d T = Mat4d::Identity();
  T.topLeftCorner<3, 3>() = Eigen::AngleAxisd(angle_deg * M_PI / 180.0, axis.normalized()).toRotationMatrix();
  T.topRightCorner<3, 1>() = t;
  return T;
}

inline Mat4d translation(const Vec3d& t) { return pose(0.0, Vec3d::UnitZ(), t); }

/// Rotation error (degrees) and translation error (m) of an estimate against the truth.
inline std::pair<double, double> pose_error(const Mat4d& estimate, const Mat4d& truth) {
  const Mat4d E = truth.inverse() * estimate;
  const Mat3d R = E.topLeftCorner<3, 3>();
  const double c = std::clamp((R.trace() - 1.0) / 2.0, -1.0, 1.0);
  const double s = 0.5 * Vec3d(R(2, 1) - R(1, 2), R(0, 2) - R(2, 0), R(1, 0) - R(0, 1)).norm();
  return {std::atan2(s, c) * 180.0 / M_PI, (estimate.topRightCorner<3, 1>() - truth.topRightCorner<3, 1>()).norm()};
}

/// A dataset view's exact depth back-projected (pixel centres at integer coordinates) with its
/// colours and the pixel each point came from, in the camera frame.
inline Cloud exact_view_cloud(const Dataset& d, std::size_t view) {
  const std::vector<float> depth = read_exact_depth(d, view);
  const std::vector<std::uint8_t> rgb = read_color(d, view);
  const PinholeIntrinsics& k = d.intrinsics;
  Cloud c;
  for (int v = 0; v < k.height; ++v)
    for (int u = 0; u < k.width; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(k.width) + static_cast<std::size_t>(u);
      const double z = depth[i];
      if (!(z > 0.0) || !std::isfinite(z)) continue;
      c.points.push_back(z * k.ray_z1(u, v));
      c.colors.emplace_back(rgb[3 * i] / 255.0f, rgb[3 * i + 1] / 255.0f, rgb[3 * i + 2] / 255.0f);
      c.pixels.push_back(i);
    }
  return c;
}

}  // namespace synthreg::reg::test_shapes
