// Back-projection of a depth image into a cloud with sensor covariances (docs/ikcp.md).
#include "synthreg/registration/cloud_from_view.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <string>

#include "synthreg/color.hpp"
#include "synthreg/error.hpp"
#include "synthreg/ply.hpp"
#include "synthreg/registration/preprocess.hpp"

namespace synthreg::reg {

Mat3d sensor_covariance(const Vec3d& ray_z1, double sigma_axial, double sigma_lateral) {
  const double len = ray_z1.norm();
  const Vec3d r = ray_z1 / len;
  const double s_ray = sigma_axial * len;  // δz moves the point by δz·ray_z1
  const Mat3d rr = r * r.transpose();
  return s_ray * s_ray * rr + sigma_lateral * sigma_lateral * (Mat3d::Identity() - rr);
}

double incidence_angle(const std::vector<float>& depth, const PinholeIntrinsics& k, int u, int v) {
  const auto at = [&](int x, int y) -> double {
    if (x < 0 || y < 0 || x >= k.width || y >= k.height) return 0.0;
    const float z = depth[static_cast<std::size_t>(y) * static_cast<std::size_t>(k.width) + static_cast<std::size_t>(x)];
    return std::isfinite(z) && z > 0.f ? static_cast<double>(z) : 0.0;
  };
  const double z0 = at(u, v);
  if (!(z0 > 0.0)) return 0.0;
  const Vec3d p0 = z0 * k.ray_z1(u, v);
  // A neighbour across a depth step is not the same surface: accept only relative jumps < 5 %.
  const auto tangent = [&](int du, int dv, Vec3d& t) {
    const double zp = at(u + du, v + dv), zm = at(u - du, v - dv);
    const auto near = [&](double z) { return z > 0.0 && std::abs(z - z0) < 0.05 * z0; };
    if (near(zp) && near(zm)) t = zp * k.ray_z1(u + du, v + dv) - zm * k.ray_z1(u - du, v - dv);
    else if (near(zp)) t = zp * k.ray_z1(u + du, v + dv) - p0;
    else if (near(zm)) t = p0 - zm * k.ray_z1(u - du, v - dv);
    else return false;
    return true;
  };
  Vec3d tu, tv;
  if (!tangent(1, 0, tu) || !tangent(0, 1, tv)) return 0.0;
  const Vec3d n = tu.cross(tv);
  const double nn = n.norm();
  if (!(nn > 0.0)) return 0.0;
  const double c = std::min(1.0, std::abs(n.dot(p0)) / (nn * p0.norm()));
  return std::acos(c);
}

Cloud cloud_from_depth(const std::vector<float>& depth, const std::vector<std::uint8_t>& srgb,
                       const PinholeIntrinsics& k, const DepthNoise& noise) {
  const std::size_t n = k.pixel_count();
  if (depth.size() != n)
    throw Error("cloud_from_depth: depth has " + std::to_string(depth.size()) + " pixels, the intrinsics " +
                std::to_string(n));
  if (!srgb.empty() && srgb.size() != 3 * n)
    throw Error("cloud_from_depth: colour has " + std::to_string(srgb.size()) + " values, expected " +
                std::to_string(3 * n));
  Cloud cloud;
  std::size_t valid = 0;
  for (const float z : depth) valid += std::isfinite(z) && z > 0.f;
  cloud.points.reserve(valid);
  cloud.pixels.reserve(valid);
  cloud.covariances.reserve(valid);
  if (!srgb.empty()) cloud.colors.reserve(valid);
  const double focal = 0.5 * (k.fx + k.fy);
  for (int v = 0; v < k.height; ++v)
    for (int u = 0; u < k.width; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(k.width) + static_cast<std::size_t>(u);
      const float zf = depth[i];
      if (!(std::isfinite(zf) && zf > 0.f)) continue;
      const double z = zf;
      const Vec3d ray = k.ray_z1(u, v);
      cloud.points.push_back(z * ray);
      cloud.pixels.push_back(i);
      const double theta = std::min(incidence_angle(depth, k, u, v), kMaxCovarianceIncidence);
      cloud.covariances.push_back(sensor_covariance(ray, noise.sigma_axial(z, theta), noise.sigma_lateral(z, theta, focal)));
      if (!srgb.empty())
        cloud.colors.emplace_back(srgb8_to_linear(srgb[3 * i]), srgb8_to_linear(srgb[3 * i + 1]),
                                  srgb8_to_linear(srgb[3 * i + 2]));
    }
  return cloud;
}

DepthNoise dataset_depth_noise(const Dataset& dataset) {
  const nlohmann::json sensor = dataset.manifest.contains("sensor") ? dataset.manifest.at("sensor") : nlohmann::json();
  return depth_noise_from_manifest(sensor, dataset.depth_scale);
}

Cloud cloud_from_view(const Dataset& dataset, std::size_t view) {
  const std::vector<float> depth = read_measured_depth(dataset, view);
  std::vector<std::uint8_t> rgb;
  if (!dataset.view(view).rgb.empty()) rgb = read_color(dataset, view);
  return cloud_from_depth(depth, rgb, dataset.intrinsics, dataset_depth_noise(dataset));
}

Cloud cloud_from_ply(const std::filesystem::path& path) {
  const PointCloud ply = read_ply(path);
  Cloud cloud;
  cloud.points.reserve(ply.size());
  for (const Vec3f& p : ply.points) cloud.points.push_back(p.cast<double>());
  for (const Vec3f& nrm : ply.normals) cloud.normals.push_back(nrm.cast<double>().normalized());
  for (const auto& c : ply.colors) cloud.colors.emplace_back(srgb8_to_linear(c[0]), srgb8_to_linear(c[1]), srgb8_to_linear(c[2]));
  return cloud;
}

Cloud voxel_select(const Cloud& cloud, double voxel) {
  if (!(voxel > 0.0) || cloud.empty()) return cloud;
  const std::size_t n = cloud.size();
  struct Keyed {
    std::int64_t x, y, z;
    std::size_t index;
  };
  std::vector<Keyed> keys(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3d c = (cloud.points[i] / voxel).array().floor();
    keys[i] = {static_cast<std::int64_t>(c.x()), static_cast<std::int64_t>(c.y()), static_cast<std::int64_t>(c.z()), i};
  }
  std::sort(keys.begin(), keys.end(), [](const Keyed& a, const Keyed& b) {
    if (a.x != b.x) return a.x < b.x;
    if (a.y != b.y) return a.y < b.y;
    if (a.z != b.z) return a.z < b.z;
    return a.index < b.index;
  });
  std::vector<std::size_t> kept;
  for (std::size_t first = 0; first < n;) {
    std::size_t last = first + 1;
    while (last < n && keys[last].x == keys[first].x && keys[last].y == keys[first].y && keys[last].z == keys[first].z) ++last;
    Vec3d centroid = Vec3d::Zero();
    for (std::size_t a = first; a < last; ++a) centroid += cloud.points[keys[a].index];
    centroid /= static_cast<double>(last - first);
    std::size_t best = keys[first].index;
    double best_d2 = std::numeric_limits<double>::infinity();
    for (std::size_t a = first; a < last; ++a) {
      const double d2 = (cloud.points[keys[a].index] - centroid).squaredNorm();
      if (d2 < best_d2) {  // ties keep the lower index (sorted by index within the voxel)
        best_d2 = d2;
        best = keys[a].index;
      }
    }
    kept.push_back(best);
    first = last;
  }
  std::sort(kept.begin(), kept.end());
  return select(cloud, kept);
}

Cloud prepare_view_cloud(const Cloud& cloud, const CloudNeeds& needs, bool keep_samples) {
  Cloud out = keep_samples ? voxel_select(cloud, needs.voxel_size) : voxel_downsample(cloud, needs.voxel_size);
  if (!needs.colors) out.colors.clear();
  constexpr int kNeighbours = 20;
  if (needs.normals) estimate_normals(out, kNeighbours, Vec3d::Zero());
  if (needs.covariances) estimate_covariances(out, kNeighbours);
  return out;
}

}  // namespace synthreg::reg
