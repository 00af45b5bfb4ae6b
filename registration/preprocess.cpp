// Preprocessing: see preprocess.hpp for each function's contract.
#include "synthreg/registration/preprocess.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <compare>
#include <cstdint>
#include <numeric>

#include <Eigen/Eigenvalues>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "synthreg/error.hpp"
#include "synthreg/registration/kdtree.hpp"

namespace synthreg::reg {

namespace {

constexpr std::size_t kGrain = 1024;

/// Calls body(i, indices, squared_distances, found) for every point with its k nearest, in
/// parallel; scratch buffers are per chunk, never per point.
template <class Body>
void for_each_knn(const Cloud& cloud, const KdTree& tree, std::size_t k, Body&& body) {
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, cloud.size(), kGrain), [&](const auto& range) {
    std::vector<std::size_t> indices(k);
    std::vector<double> distances(k);
    for (std::size_t i = range.begin(); i != range.end(); ++i) {
      const std::size_t found = tree.knn(cloud.points[i], k, indices.data(), distances.data());
      body(i, indices.data(), distances.data(), found);
    }
  });
}

/// Mean and covariance (divided by n) of the points at `indices`.
void moments(const std::vector<Vec3d>& points, const std::size_t* indices, std::size_t n, Vec3d& mean, Mat3d& cov) {
  mean.setZero();
  for (std::size_t j = 0; j < n; ++j) mean += points[indices[j]];
  mean /= static_cast<double>(n);
  cov.setZero();
  for (std::size_t j = 0; j < n; ++j) {
    const Vec3d d = points[indices[j]] - mean;
    cov.noalias() += d * d.transpose();
  }
  cov /= static_cast<double>(n);
}

/// Orthonormal eigenvectors of a symmetric 3×3, columns in ascending eigenvalue order.
Mat3d eigenvectors(const Mat3d& cov) {
  const Eigen::SelfAdjointEigenSolver<Mat3d> solver(cov);
  return solver.eigenvectors();
}

struct VoxelKey {
  std::int64_t x, y, z;
  auto operator<=>(const VoxelKey&) const = default;
};

}  // namespace

Cloud select(const Cloud& cloud, const std::vector<std::size_t>& indices) {
  Cloud out;
  auto pick = [&](const auto& from, auto& to) {
    if (from.empty()) return;
    to.reserve(indices.size());
    for (std::size_t i : indices) to.push_back(from[i]);
  };
  pick(cloud.points, out.points);
  pick(cloud.normals, out.normals);
  pick(cloud.colors, out.colors);
  pick(cloud.covariances, out.covariances);
  pick(cloud.intensities, out.intensities);
  pick(cloud.pixels, out.pixels);
  return out;
}

Cloud voxel_downsample(const Cloud& cloud, double voxel_size) {
  cloud.validate("voxel_downsample");
  if (!(voxel_size > 0.0)) return cloud;
  const double inv = 1.0 / voxel_size;
  std::vector<std::pair<VoxelKey, std::size_t>> keyed;
  keyed.reserve(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Vec3d q = (cloud.points[i] * inv).array().floor();
    keyed.push_back({VoxelKey{static_cast<std::int64_t>(q.x()), static_cast<std::int64_t>(q.y()),
                              static_cast<std::int64_t>(q.z())},
                     i});
  }
  std::sort(keyed.begin(), keyed.end());

  Cloud out;
  for (std::size_t begin = 0; begin < keyed.size();) {
    std::size_t end = begin + 1;
    while (end < keyed.size() && keyed[end].first == keyed[begin].first) ++end;
    const double n = static_cast<double>(end - begin);
    Vec3d p = Vec3d::Zero(), normal = Vec3d::Zero();
    Eigen::Vector3d color = Eigen::Vector3d::Zero();
    Mat3d cov = Mat3d::Zero();
    double intensity = 0.0;
    for (std::size_t j = begin; j < end; ++j) {
      const std::size_t i = keyed[j].second;
      p += cloud.points[i];
      if (cloud.has_normals()) normal += cloud.normals[i];
      if (cloud.has_colors()) color += cloud.colors[i].cast<double>();
      if (cloud.has_covariances()) cov += cloud.covariances[i];
      if (!cloud.intensities.empty()) intensity += static_cast<double>(cloud.intensities[i]);
    }
    const std::size_t first = keyed[begin].second;
    out.points.push_back(p / n);
    if (cloud.has_normals()) {
      const double len = normal.norm();
      out.normals.push_back(len > 0.0 ? Vec3d(normal / len) : cloud.normals[first]);
    }
    if (cloud.has_colors()) out.colors.push_back((color / n).cast<float>());
    if (cloud.has_covariances()) out.covariances.push_back(cov / n);
    if (!cloud.intensities.empty()) out.intensities.push_back(static_cast<float>(intensity / n));
    if (!cloud.pixels.empty()) out.pixels.push_back(cloud.pixels[first]);
    begin = end;
  }
  return out;
}

void estimate_normals(Cloud& cloud, int k, const Vec3d& viewpoint) {
  cloud.validate("estimate_normals");
  if (k < 3) throw Error("estimate_normals: k = " + std::to_string(k) + " must be at least 3");
  cloud.normals.assign(cloud.size(), Vec3d::Zero());
  if (cloud.empty()) return;
  const KdTree tree(cloud.points);
  for_each_knn(cloud, tree, static_cast<std::size_t>(k), [&](std::size_t i, const std::size_t* idx, const double*,
                                                             std::size_t found) {
    Vec3d toward = viewpoint - cloud.points[i];
    Vec3d normal = toward.norm() > 0.0 ? Vec3d(toward.normalized()) : Vec3d::UnitZ();
    if (found >= 3) {
      Vec3d mean;
      Mat3d cov;
      moments(cloud.points, idx, found, mean, cov);
      const Vec3d n = eigenvectors(cov).col(0);
      normal = n.dot(toward) < 0.0 ? Vec3d(-n) : n;
    }
    cloud.normals[i] = normal;
  });
}

void estimate_covariances(Cloud& cloud, int k, double epsilon) {
  cloud.validate("estimate_covariances");
  if (k < 3) throw Error("estimate_covariances: k = " + std::to_string(k) + " must be at least 3");
  cloud.covariances.assign(cloud.size(), Mat3d::Identity());
  if (cloud.empty()) return;
  const KdTree tree(cloud.points);
  const Vec3d values(epsilon, 1.0, 1.0);  // ascending, matching the eigenvector order
  for_each_knn(cloud, tree, static_cast<std::size_t>(k), [&](std::size_t i, const std::size_t* idx, const double*,
                                                             std::size_t found) {
    if (found < 3) return;  // too few neighbours for a plane: keep an isotropic unit covariance
    Vec3d mean;
    Mat3d cov;
    moments(cloud.points, idx, found, mean, cov);
    const Mat3d U = eigenvectors(cov);
    cloud.covariances[i] = U * values.asDiagonal() * U.transpose();
  });
}

void covariances_from_normals(Cloud& cloud, double epsilon) {
  cloud.validate("covariances_from_normals");
  if (!cloud.has_normals()) throw Error("covariances_from_normals: the cloud has no normals");
  cloud.covariances.resize(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    // I − (1 − ε)·n·nᵀ equals R·diag(ε, 1, 1)·Rᵀ for any rotation R taking e1 to n.
    const Vec3d& n = cloud.normals[i];
    cloud.covariances[i] = Mat3d::Identity() - (1.0 - epsilon) * n * n.transpose();
  }
}

Cloud noise_filter(const Cloud& cloud, const NoiseFilterOptions& options) {
  cloud.validate("noise_filter");
  if (options.radius <= 0.0 && options.k < 1) throw Error("noise_filter: k must be positive");
  if (cloud.empty()) return cloud;
  const KdTree tree(cloud.points);
  std::vector<unsigned char> keep(cloud.size(), 0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, cloud.size(), kGrain), [&](const auto& range) {
    std::vector<std::size_t> idx(static_cast<std::size_t>(std::max(options.k, 1)) + 1);
    std::vector<double> d2(idx.size());
    std::vector<std::size_t> ridx;
    std::vector<double> rd2;
    for (std::size_t i = range.begin(); i != range.end(); ++i) {
      std::size_t* neighbours = nullptr;
      std::size_t found = 0;
      if (options.radius > 0.0) {
        tree.radius(cloud.points[i], options.radius * options.radius, ridx, rd2);
        neighbours = ridx.data();
        found = ridx.size();
      } else {
        found = tree.knn(cloud.points[i], idx.size(), idx.data(), d2.data());
        neighbours = idx.data();
      }
      // Exclude the point itself (k + 1 were asked for in the kNN case).
      std::size_t m = 0;
      for (std::size_t j = 0; j < found; ++j)
        if (neighbours[j] != i) neighbours[m++] = neighbours[j];
      found = options.radius > 0.0 ? m : std::min(m, static_cast<std::size_t>(options.k));
      if (found < 3) {
        keep[i] = options.remove_isolated ? 0 : 1;
        continue;
      }
      Vec3d mean;
      Mat3d cov;
      moments(cloud.points, neighbours, found, mean, cov);
      const Vec3d normal = eigenvectors(cov).col(0);
      double bound = options.error;
      if (options.relative) {
        double sum = 0.0, sum2 = 0.0;
        for (std::size_t j = 0; j < found; ++j) {
          const double d = normal.dot(cloud.points[neighbours[j]] - mean);
          sum += d;
          sum2 += d * d;
        }
        const double n = static_cast<double>(found);
        bound = options.error * std::sqrt(std::abs(sum2 * n - sum * sum)) / n;
      }
      keep[i] = std::abs(normal.dot(cloud.points[i] - mean)) <= bound ? 1 : 0;
    }
  });
  std::vector<std::size_t> kept;
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (keep[i]) kept.push_back(i);
  return select(cloud, kept);
}

Cloud statistical_outlier_removal(const Cloud& cloud, int nb_neighbors, double std_ratio) {
  cloud.validate("statistical_outlier_removal");
  if (nb_neighbors < 1) throw Error("statistical_outlier_removal: nb_neighbors must be positive");
  if (cloud.size() < 2) return cloud;
  const KdTree tree(cloud.points);
  std::vector<double> mean_distance(cloud.size(), 0.0);
  for_each_knn(cloud, tree, static_cast<std::size_t>(nb_neighbors),
               [&](std::size_t i, const std::size_t*, const double* d2, std::size_t found) {
                 double sum = 0.0;
                 for (std::size_t j = 0; j < found; ++j) sum += std::sqrt(d2[j]);
                 mean_distance[i] = found > 0 ? sum / static_cast<double>(found) : 0.0;
               });
  const double n = static_cast<double>(cloud.size());
  const double mean = std::accumulate(mean_distance.begin(), mean_distance.end(), 0.0) / n;
  double sq = 0.0;
  for (double d : mean_distance) sq += (d - mean) * (d - mean);
  const double threshold = mean + std_ratio * std::sqrt(sq / (n - 1.0));
  std::vector<std::size_t> kept;
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (!(mean_distance[i] > threshold)) kept.push_back(i);
  return select(cloud, kept);
}

Cloud crop(const Cloud& cloud, const Aabb& box) {
  cloud.validate("crop");
  std::vector<std::size_t> kept;
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if ((cloud.points[i].array() >= box.lo.array()).all() && (cloud.points[i].array() <= box.hi.array()).all())
      kept.push_back(i);
  return select(cloud, kept);
}

Cloud remove_non_finite(const Cloud& cloud) {
  std::vector<std::size_t> kept;
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (cloud.points[i].allFinite()) kept.push_back(i);
  return select(cloud, kept);
}

}  // namespace synthreg::reg
