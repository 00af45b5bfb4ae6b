// FPFH features (Rusu et al. 2009) with Open3D's conventions; see fpfh.hpp for the exact rules.
#include "synthreg/registration/fpfh.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <utility>

#include <Eigen/Eigenvalues>

#include "method_common.hpp"
#include "synthreg/error.hpp"
#include "synthreg/pose_io.hpp"
#include "synthreg/registration/kdtree.hpp"
#include "synthreg/registration/preprocess.hpp"
#include "synthreg/registration/solver.hpp"

namespace synthreg::reg {

namespace {

void check_inputs(const Cloud& cloud, const FpfhOptions& options, const char* where) {
  if (!(options.radius > 0.0) || !std::isfinite(options.radius))
    throw Error(std::string(where) + ": radius must be > 0, got " + std::to_string(options.radius));
  if (options.max_nn < 1) throw Error(std::string(where) + ": max_nn must be >= 1, got " + std::to_string(options.max_nn));
  if (!cloud.has_normals()) throw Error(std::string(where) + ": the cloud has no normals (FPFH needs them)");
  if (cloud.normals.size() != cloud.size())
    throw Error(std::string(where) + ": " + std::to_string(cloud.normals.size()) + " normals for " +
                std::to_string(cloud.size()) + " points");
}

/// Every point's neighbours as the hybrid search returns them: at most `max_nn` (the point
/// itself included in that count), nearest first, stored with the point itself left out, in
/// CSR form (point i's are [offset[i], offset[i + 1])). Filled per fixed chunk in parallel, then
/// joined in chunk order.
struct Neighbourhoods {
  std::vector<std::size_t> offset;
  std::vector<std::uint32_t> index;
  std::vector<double> squared;
  [[nodiscard]] std::uint32_t count(std::size_t i) const { return static_cast<std::uint32_t>(offset[i + 1] - offset[i]); }
};

Neighbourhoods find_neighbourhoods(const Cloud& cloud, const KdTree& tree, const FpfhOptions& options) {
  const std::size_t n = cloud.size();
  const std::size_t cap = static_cast<std::size_t>(options.max_nn);
  const double r2 = options.radius * options.radius;
  struct Part {
    std::size_t begin = 0;
    std::vector<std::size_t> count;
    std::vector<std::uint32_t> index;
    std::vector<double> squared;
  };
  std::vector<Part> parts((n + kChunkSize - 1) / kChunkSize);
  for_each_chunk(n, options.threads, [&](std::size_t chunk, std::size_t begin, std::size_t end) {
    Part& part = parts[chunk];
    part.begin = begin;
    std::vector<std::size_t> idx;
    std::vector<double> d2;
    for (std::size_t i = begin; i < end; ++i) {
      tree.radius(cloud.points[i], r2, idx, d2);
      const std::size_t kept = std::min(idx.size(), cap);
      std::size_t c = 0;
      bool self_skipped = false;
      for (std::size_t k = 0; k < kept; ++k) {
        // Open3D drops the first hit as the point itself; we drop the point itself by index
        // (the same thing unless the cloud has duplicate points).
        if (!self_skipped && idx[k] == i) {
          self_skipped = true;
          continue;
        }
        part.index.push_back(static_cast<std::uint32_t>(idx[k]));
        part.squared.push_back(d2[k]);
        ++c;
      }
      // The point itself beyond the max_nn nearest (duplicates): Open3D still drops one entry.
      if (!self_skipped && c > 0) {
        part.index.pop_back();
        part.squared.pop_back();
        --c;
      }
      part.count.push_back(c);
    }
  });
  Neighbourhoods nb;
  nb.offset.assign(n + 1, 0);
  for (const Part& part : parts) {
    for (std::size_t k = 0; k < part.count.size(); ++k) nb.offset[part.begin + k + 1] = nb.offset[part.begin + k] + part.count[k];
    nb.index.insert(nb.index.end(), part.index.begin(), part.index.end());
    nb.squared.insert(nb.squared.end(), part.squared.begin(), part.squared.end());
  }
  return nb;
}

int bin_of(double value, double lo, double hi) {
  const int b = static_cast<int>(std::floor(11.0 * (value - lo) / (hi - lo)));
  return std::clamp(b, 0, 10);
}

std::vector<Fpfh> spfh_of(const Cloud& cloud, const Neighbourhoods& nb, int threads) {
  const std::size_t n = cloud.size();
  std::vector<Fpfh> spfh(n);
  for_each_chunk(n, threads, [&](std::size_t, std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      Fpfh& h = spfh[i];
      h.fill(0.0);
      const std::uint32_t c = nb.count(i);
      if (c == 0) continue;
      const double increment = 100.0 / static_cast<double>(c);
      for (std::size_t k = nb.offset[i]; k < nb.offset[i + 1]; ++k) {
        const std::size_t j = nb.index[k];
        const std::array<double, 4> f = fpfh_pair_feature(cloud.points[i], cloud.normals[i], cloud.points[j], cloud.normals[j]);
        h[static_cast<std::size_t>(bin_of(f[0], -M_PI, M_PI))] += increment;
        h[static_cast<std::size_t>(11 + bin_of(f[1], -1.0, 1.0))] += increment;
        h[static_cast<std::size_t>(22 + bin_of(f[2], -1.0, 1.0))] += increment;
      }
    }
  });
  return spfh;
}

}  // namespace

std::array<double, 4> fpfh_pair_feature(const Vec3d& p1, const Vec3d& n1, const Vec3d& p2, const Vec3d& n2) {
  std::array<double, 4> f{0.0, 0.0, 0.0, 0.0};
  Vec3d d = p2 - p1;
  const double length = d.norm();
  if (length == 0.0) return f;
  // The frame sits on the point whose normal is closer to the line (smaller angle to ±d).
  const double c1 = n1.dot(d) / length, c2 = n2.dot(d) / length;
  const Vec3d* u = &n1;
  const Vec3d* other = &n2;
  double phi = c1;
  // The same test as Open3D (angles, not cosines), so that near-ties resolve the same way: at
  // |c1| = |c2| with c1 = c2 the two choices give φ of opposite signs.
  if (std::acos(std::abs(c1)) > std::acos(std::abs(c2))) {
    u = &n2;
    other = &n1;
    d = -d;
    phi = -c2;
  }
  Vec3d v = d.cross(*u);
  const double v_norm = v.norm();
  if (v_norm == 0.0) return f;
  v /= v_norm;
  const Vec3d w = u->cross(v);
  f[0] = std::atan2(w.dot(*other), u->dot(*other));
  f[1] = v.dot(*other);
  f[2] = phi;
  f[3] = length;
  return f;
}

std::vector<Fpfh> compute_spfh(const Cloud& cloud, const FpfhOptions& options) {
  check_inputs(cloud, options, "compute_spfh");
  const KdTree tree(cloud.points);
  return spfh_of(cloud, find_neighbourhoods(cloud, tree, options), options.threads);
}

std::vector<Fpfh> compute_fpfh(const Cloud& cloud, const FpfhOptions& options) {
  check_inputs(cloud, options, "compute_fpfh");
  const std::size_t n = cloud.size();
  std::vector<Fpfh> fpfh(n);
  if (n == 0) return fpfh;
  const KdTree tree(cloud.points);
  const Neighbourhoods nb = find_neighbourhoods(cloud, tree, options);
  const std::vector<Fpfh> spfh = spfh_of(cloud, nb, options.threads);
  for_each_chunk(n, options.threads, [&](std::size_t, std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      Fpfh& h = fpfh[i];
      h.fill(0.0);
      if (nb.count(i) == 0) continue;
      // Rusu 2009 eq. (4): FPFH(p) = SPFH(p) + (1/k) Σ SPFH(p_k) / ω_k, here with ω_k = d_k² and
      // the weighted sum re-normalised to 100 per sub-histogram instead of the 1/k factor.
      double sum[3] = {0.0, 0.0, 0.0};
      for (std::size_t k = nb.offset[i]; k < nb.offset[i + 1]; ++k) {
        const double d2 = nb.squared[k];
        if (d2 == 0.0) continue;
        const Fpfh& s = spfh[nb.index[k]];
        for (std::size_t b = 0; b < static_cast<std::size_t>(kFpfhBins); ++b) {
          const double value = s[b] / d2;
          sum[b / 11] += value;
          h[b] += value;
        }
      }
      for (double& s : sum)
        if (s != 0.0) s = 100.0 / s;
      for (std::size_t b = 0; b < static_cast<std::size_t>(kFpfhBins); ++b) h[b] = h[b] * sum[b / 11] + spfh[i][b];
    }
  });
  return fpfh;
}

void estimate_normals_radius(Cloud& cloud, double radius, int max_nn, const Vec3d& viewpoint, int threads) {
  if (!(radius > 0.0) || max_nn < 1) throw Error("estimate_normals_radius: radius must be > 0 and max_nn >= 1");
  const std::size_t n = cloud.size();
  cloud.normals.assign(n, Vec3d::UnitZ());
  if (n == 0) return;
  const KdTree tree(cloud.points);
  const double r2 = radius * radius;
  const std::size_t cap = static_cast<std::size_t>(max_nn);
  for_each_chunk(n, threads, [&](std::size_t, std::size_t begin, std::size_t end) {
    std::vector<std::size_t> idx;
    std::vector<double> d2;
    for (std::size_t i = begin; i < end; ++i) {
      const Vec3d& p = cloud.points[i];
      Vec3d to_view = viewpoint - p;
      const double view_norm = to_view.norm();
      to_view = view_norm > 0.0 ? Vec3d(to_view / view_norm) : Vec3d(Vec3d::UnitZ());
      tree.radius(p, r2, idx, d2);
      const std::size_t k = std::min(idx.size(), cap);
      Vec3d normal = to_view;
      if (k >= 3) {
        Vec3d mean = Vec3d::Zero();
        for (std::size_t a = 0; a < k; ++a) mean += cloud.points[idx[a]] - p;
        mean /= static_cast<double>(k);
        Mat3d cov = Mat3d::Zero();
        for (std::size_t a = 0; a < k; ++a) {
          const Vec3d q = cloud.points[idx[a]] - p - mean;
          cov.noalias() += q * q.transpose();
        }
        const Eigen::SelfAdjointEigenSolver<Mat3d> eig(cov);
        const Vec3d e = eig.eigenvectors().col(0);
        if (eig.info() == Eigen::Success && e.allFinite() && eig.eigenvalues()(1) > 0.0) normal = e.normalized();
      }
      if (normal.dot(to_view) < 0.0) normal = -normal;
      cloud.normals[i] = normal;
    }
  });
}

}  // namespace synthreg::reg

namespace synthreg::reg {

Cloud prepare_feature_cloud(const Cloud& cloud, const FeatureCloudOptions& options, int threads) {
  if (!(options.voxel_size > 0.0)) return cloud;
  Cloud down = voxel_downsample(cloud, options.voxel_size);
  estimate_normals_radius(down, options.normal_radius, options.normal_max_nn, Vec3d::Zero(), threads);
  return down;
}

std::string prepare_feature_clouds(const Cloud& source_in, const Cloud& target_in, const FeatureCloudOptions& cloud_options,
                                   int threads, Cloud& source_out, Cloud& target_out) {
  if (auto why = check_cloud(source_in, "source", 3); !why.empty()) return why;
  if (auto why = check_cloud(target_in, "target", 3); !why.empty()) return why;
  if (!(cloud_options.voxel_size > 0.0) && (!source_in.has_normals() || !target_in.has_normals()))
    return "FPFH needs normals (voxel_size = 0 uses the input clouds as given)";
  source_out = prepare_feature_cloud(source_in, cloud_options, threads);
  target_out = prepare_feature_cloud(target_in, cloud_options, threads);
  if (auto why = check_cloud(source_out, "downsampled source", 3); !why.empty()) return why;
  if (auto why = check_cloud(target_out, "downsampled target", 3); !why.empty()) return why;
  return "";
}

std::string check_described(std::size_t described, std::size_t total, const char* which, double radius) {
  if (described >= 3) return "";
  return "degenerate features: " + std::to_string(described) + " of the " + std::to_string(total) + " downsampled " +
         which + " points have neighbours within feature_radius " + exact_number(radius) + " m (at least 3 are needed)";
}

std::string prepare_feature_pair(const Cloud& source_in, const Cloud& target_in, const FeatureCloudOptions& cloud_options,
                                 const FpfhOptions& feature_options, int threads, FeaturePair& out) {
  if (auto why = prepare_feature_clouds(source_in, target_in, cloud_options, threads, out.source, out.target); !why.empty())
    return why;
  out.source_features = compute_fpfh(out.source, feature_options);
  out.target_features = compute_fpfh(out.target, feature_options);
  for (const auto& [which, f] : {std::pair{"source", &out.source_features}, std::pair{"target", &out.target_features}}) {
    std::size_t described = 0;
    for (const Fpfh& h : *f) described += std::any_of(h.begin(), h.end(), [](double v) { return v != 0.0; });
    if (auto why = check_described(described, f->size(), which, feature_options.radius); !why.empty()) return why;
  }
  return "";
}

namespace {

/// Index of the nearest of `candidates` to `query` (squared L2 with partial-distance early exit:
/// a candidate is dropped as soon as its running sum exceeds the best; exact, ties to the lower index).
std::uint32_t nearest_descriptor(const Fpfh& query, const std::vector<Fpfh>& candidates) {
  double best = std::numeric_limits<double>::infinity();
  std::uint32_t best_index = 0;
  for (std::size_t j = 0; j < candidates.size(); ++j) {
    const Fpfh& c = candidates[j];
    double sum = 0.0;
    std::size_t b = 0;
    for (; b < static_cast<std::size_t>(kFpfhBins); b += 11) {
      for (std::size_t e = b; e < b + 11; ++e) {
        const double d = query[e] - c[e];
        sum += d * d;
      }
      if (sum >= best) break;
    }
    if (b >= static_cast<std::size_t>(kFpfhBins) && sum < best) {
      best = sum;
      best_index = static_cast<std::uint32_t>(j);
    }
  }
  return best_index;
}

std::vector<std::uint32_t> nearest_all(const std::vector<Fpfh>& queries, const std::vector<Fpfh>& candidates, int threads) {
  std::vector<std::uint32_t> nearest(queries.size(), 0);
  for_each_chunk(queries.size(), threads, [&](std::size_t, std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) nearest[i] = nearest_descriptor(queries[i], candidates);
  });
  return nearest;
}

}  // namespace

std::vector<FeatureMatch> match_features(const std::vector<Fpfh>& source, const std::vector<Fpfh>& target, bool mutual,
                                         int threads) {
  std::vector<FeatureMatch> matches;
  if (source.empty() || target.empty()) return matches;
  const std::vector<std::uint32_t> forward = nearest_all(source, target, threads);
  std::vector<std::uint32_t> backward;
  if (mutual) backward = nearest_all(target, source, threads);
  for (std::size_t i = 0; i < source.size(); ++i)
    if (!mutual || backward[forward[i]] == i) matches.emplace_back(static_cast<std::uint32_t>(i), forward[i]);
  return matches;
}

}  // namespace synthreg::reg
