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
#include "synthreg/params.hpp"
#include "synthreg/ply.hpp"
#include "synthreg/scan_ply.hpp"
#include "synthreg/registration/preprocess.hpp"

namespace synthreg::reg {

Mat3d sensor_covariance(const Vec3d& ray_z1, double sigma_axial, double sigma_lateral) {
  const double len = ray_z1.norm();
  const Vec3d r = ray_z1 / len;
  const double s_ray = sigma_axial * len;  // δz moves the point by δz·ray_z1
  const Mat3d rr = r * r.transpose();
  return s_ray * s_ray * rr + sigma_lateral * sigma_lateral * (Mat3d::Identity() - rr);
}

double incidence_angle(const std::vector<float>& depth, const PixelRays& rays, int u, int v) {
  const PinholeIntrinsics& k = rays.intrinsics();
  const auto at = [&](int x, int y) -> double {
    if (x < 0 || y < 0 || x >= k.width || y >= k.height) return 0.0;
    const float z = depth[static_cast<std::size_t>(y) * static_cast<std::size_t>(k.width) + static_cast<std::size_t>(x)];
    return std::isfinite(z) && z > 0.f ? static_cast<double>(z) : 0.0;
  };
  const double z0 = at(u, v);
  if (!(z0 > 0.0)) return 0.0;
  const Vec3d p0 = z0 * rays(u, v);
  // A neighbour across a depth step is not the same surface: accept only relative jumps < 5 %.
  const auto tangent = [&](int du, int dv, Vec3d& t) {
    const double zp = at(u + du, v + dv), zm = at(u - du, v - dv);
    const auto near = [&](double z) { return z > 0.0 && std::abs(z - z0) < 0.05 * z0; };
    if (near(zp) && near(zm)) t = zp * rays(u + du, v + dv) - zm * rays(u - du, v - dv);
    else if (near(zp)) t = zp * rays(u + du, v + dv) - p0;
    else if (near(zm)) t = p0 - zm * rays(u - du, v - dv);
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

double incidence_angle(const std::vector<float>& depth, const PinholeIntrinsics& k, int u, int v) {
  return incidence_angle(depth, *pixel_rays(k), u, v);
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
  const std::shared_ptr<const PixelRays> rays = pixel_rays(k);
  for (int v = 0; v < k.height; ++v)
    for (int u = 0; u < k.width; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(k.width) + static_cast<std::size_t>(u);
      const float zf = depth[i];
      if (!(std::isfinite(zf) && zf > 0.f)) continue;
      const double z = zf;
      const Vec3d ray = (*rays)(u, v);
      cloud.points.push_back(z * ray);
      cloud.pixels.push_back(i);
      const double theta = std::min(incidence_angle(depth, *rays, u, v), kMaxCovarianceIncidence);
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
  if (dataset.is_scan()) return cloud_from_scan(dataset, view);
  const std::vector<float> depth = read_measured_depth(dataset, view);
  std::vector<std::uint8_t> rgb;
  if (!dataset.view(view).rgb.empty()) rgb = read_color(dataset, view);
  return cloud_from_depth(depth, rgb, dataset.intrinsics, dataset_depth_noise(dataset));
}

namespace {

/// The sensor block (model + parameters) of scan view `view`: the manifest's `cross_sensor` when
/// the view names that model, else its `sensor`.
const nlohmann::json& scan_sensor(const Dataset& dataset, std::size_t view) {
  const nlohmann::json& m = dataset.manifest;
  const std::string& model = dataset.view(view).sensor;
  if (m.contains("cross_sensor") && m.at("cross_sensor").value("model", std::string()) == model) return m.at("cross_sensor");
  if (!m.contains("sensor")) throw Error((dataset.root / "dataset.json").string() + ": missing field 'sensor'");
  return m.at("sensor");
}

double sensor_number(const nlohmann::json& sensor, const char* key, const std::string& where) {
  if (!sensor.contains("parameters") || !sensor.at("parameters").contains(key) || !sensor.at("parameters").at(key).is_number())
    throw Error(where + ": sensor parameters lack the number '" + key + "'");
  return sensor.at("parameters").at(key).get<double>();
}

}  // namespace

Cloud cloud_from_scan(const Dataset& dataset, std::size_t view) {
  const DatasetView& v = dataset.view(view);
  if (v.scan.empty()) throw Error("view " + std::to_string(view) + " has no scan file");
  const std::string where = (dataset.root / "dataset.json").string() + ": views[" + std::to_string(view) + "]";
  const nlohmann::json& sensor = scan_sensor(dataset, view);
  const double sigma_r = sensor_number(sensor, "range_sigma", where);
  const double half_divergence = 0.5e-3 * sensor_number(sensor, "divergence_mrad", where);
  const Scan scan = read_scan_ply(v.scan);
  Cloud cloud;
  cloud.points.reserve(scan.points.size());
  cloud.intensities.reserve(scan.points.size());
  cloud.covariances.reserve(scan.points.size());
  for (const ScanPoint& sp : scan.points) {
    const Vec3d p = sp.point.cast<double>();
    const double r = p.norm();
    if (!(r > 0.0) || !p.allFinite()) continue;
    cloud.points.push_back(p);
    cloud.intensities.push_back(sp.intensity);
    const Vec3d d = p / r;
    const double lateral = std::max(r * half_divergence, 1e-6);
    const Mat3d dd = d * d.transpose();
    cloud.covariances.push_back(sigma_r * sigma_r * dd + lateral * lateral * (Mat3d::Identity() - dd));
  }
  return cloud;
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

nlohmann::json ViewPreprocess::to_json() const {
  nlohmann::json j = {{"max_range", max_range}, {"noise_filter", noise_filter}, {"sor_neighbors", sor_neighbors},
                      {"sor_std_ratio", sor_std_ratio}, {"voxel_size", voxel_size}};
  if (noise_filter)
    j["noise"] = {{"radius", noise.radius}, {"k", noise.k}, {"relative", noise.relative}, {"error", noise.error},
                  {"remove_isolated", noise.remove_isolated}};
  j["order"] = "max_range crop, noise filter, statistical outlier removal, voxel downsampling, then the method's needs";
  return j;
}

ViewPreprocess take_view_preprocess(const std::string& method, MethodParams& params) {
  const std::string prefix = "preprocess.";
  MethodParams pre;
  for (auto it = params.begin(); it != params.end();) {
    if (it->first.rfind(prefix, 0) == 0) {
      pre[it->first.substr(prefix.size())] = it->second;
      it = params.erase(it);
    } else {
      ++it;
    }
  }
  ViewPreprocess p;
  if (pre.empty()) return p;
  const std::string owner = "method '" + method + "' preprocess";
  ParamReader reader(owner, pre);
  bool noise_key = false;
  for (const char* key : {"noise_radius", "noise_k", "noise_error", "noise_relative", "noise_remove_isolated"})
    noise_key = noise_key || pre.count(key) > 0;
  reader.read("max_range", p.max_range);
  reader.read_bool("noise_filter", p.noise_filter);
  reader.read("noise_radius", p.noise.radius);
  reader.read_int("noise_k", p.noise.k, 1, 10000);
  reader.read("noise_error", p.noise.error);
  reader.read_bool("noise_relative", p.noise.relative);
  reader.read_bool("noise_remove_isolated", p.noise.remove_isolated);
  reader.read_int("sor_neighbors", p.sor_neighbors, 0, 10000);
  reader.read("sor_std_ratio", p.sor_std_ratio);
  reader.read("voxel_size", p.voxel_size);
  reader.finish();
  p.noise_filter = p.noise_filter || (noise_key && !pre.count("noise_filter"));
  if (!(p.max_range >= 0.0) || !(p.noise.radius >= 0.0) || !(p.noise.error > 0.0) || !(p.voxel_size >= 0.0) ||
      !(p.sor_std_ratio > 0.0))
    throw Error(owner + ": max_range, noise_radius, voxel_size must be >= 0; noise_error, sor_std_ratio > 0");
  return p;
}

Cloud prepare_view_cloud(const Cloud& cloud, const CloudNeeds& needs, bool keep_samples) {
  return prepare_view_cloud(cloud, needs, keep_samples, ViewPreprocess{});
}

Cloud prepare_view_cloud(const Cloud& input, const CloudNeeds& needs, bool keep_samples, const ViewPreprocess& pre) {
  Cloud cropped;
  const Cloud* cloud_ptr = &input;
  if (pre.max_range > 0.0) {
    std::vector<std::size_t> kept;
    const double r2 = pre.max_range * pre.max_range;
    for (std::size_t i = 0; i < input.size(); ++i)
      if (input.points[i].squaredNorm() <= r2) kept.push_back(i);
    cropped = select(input, kept);
    cloud_ptr = &cropped;
  }
  if (pre.noise_filter) {
    cropped = noise_filter(*cloud_ptr, pre.noise);
    cloud_ptr = &cropped;
  }
  if (pre.sor_neighbors > 0) {
    cropped = statistical_outlier_removal(*cloud_ptr, pre.sor_neighbors, pre.sor_std_ratio);
    cloud_ptr = &cropped;
  }
  const Cloud& cloud = *cloud_ptr;
  const double voxel = pre.voxel_size > 0.0 ? pre.voxel_size : needs.voxel_size;
  Cloud out = keep_samples ? voxel_select(cloud, voxel) : voxel_downsample(cloud, voxel);
  if (!needs.colors) out.colors.clear();
  constexpr int kNeighbours = 20;
  if (needs.normals) estimate_normals(out, kNeighbours, Vec3d::Zero());
  if (needs.covariances) estimate_covariances(out, kNeighbours);
  return out;
}

}  // namespace synthreg::reg
