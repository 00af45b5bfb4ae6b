// FPFH features (Rusu et al. 2009) with Open3D's conventions; see fpfh.hpp for the exact rules.
#include "synthreg/registration/fpfh.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <utility>

#include <Eigen/Eigenvalues>

#include "method_common.hpp"
#include "synthreg/error.hpp"
#include "synthreg/pose_io.hpp"
#include "synthreg/registration/preprocess.hpp"
#include "synthreg/registration/solver.hpp"
#include "descriptor_tree.hpp"
#include "fpfh_bins.hpp"
#include "radius_grid.hpp"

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
/// itself included in that count), nearest first, stored with the point itself left out. Kept in
/// the fixed chunks of for_each_chunk, each in CSR form and filled by one task, so nothing is
/// joined or copied afterwards (on a 2-core VM the copies and page faults of one joined array
/// cost as much as the searches).
struct Neighbourhoods {
  struct Part {
    std::vector<std::size_t> offset{0};  ///< the chunk's k-th point: [offset[k], offset[k + 1])
    std::vector<std::uint32_t> index;
    std::vector<double> squared;
  };
  std::vector<Part> parts;
  struct List {
    const std::uint32_t* index;
    const double* squared;
    std::size_t count;
  };
  [[nodiscard]] List of(std::size_t i) const {
    const Part& p = parts[i / kChunkSize];
    const std::size_t k = i % kChunkSize;
    return {p.index.data() + p.offset[k], p.squared.data() + p.offset[k], p.offset[k + 1] - p.offset[k]};
  }
};

Neighbourhoods find_neighbourhoods(const Cloud& cloud, const FpfhOptions& options) {
  const std::size_t n = cloud.size();
  const std::size_t cap = static_cast<std::size_t>(options.max_nn);
  const detail::RadiusGrid grid(cloud.points, options.radius);
  Neighbourhoods nb;
  nb.parts.resize((n + kChunkSize - 1) / kChunkSize);
  for_each_chunk(n, options.threads, [&](std::size_t chunk, std::size_t begin, std::size_t end) {
    Neighbourhoods::Part& part = nb.parts[chunk];
    std::vector<std::uint32_t> idx;
    std::vector<double> d2;
    part.offset.reserve(end - begin + 1);
    part.index.reserve((end - begin) * std::min<std::size_t>(cap, 128));
    part.squared.reserve((end - begin) * std::min<std::size_t>(cap, 128));
    for (std::size_t i = begin; i < end; ++i) {
      grid.hybrid_of(i, cap, idx, d2);
      const std::size_t kept = idx.size();
      const std::size_t first = part.index.size();
      bool self_skipped = false;
      for (std::size_t k = 0; k < kept; ++k) {
        // Open3D drops the first hit as the point itself; we drop the point itself by index
        // (the same thing unless the cloud has duplicate points).
        if (!self_skipped && idx[k] == i) {
          self_skipped = true;
          continue;
        }
        part.index.push_back(idx[k]);
        part.squared.push_back(d2[k]);
      }
      // The point itself beyond the max_nn nearest (duplicates): Open3D still drops one entry.
      if (!self_skipped && part.index.size() > first) {
        part.index.pop_back();
        part.squared.pop_back();
      }
      part.offset.push_back(part.index.size());
    }
  });
  return nb;
}

/// The pair feature before θ's atan2: θ = atan2(theta_y, theta_x). Not `defined` for a coincident
/// pair or an undefined frame (all four features 0 then).
struct PairParts {
  bool defined = false;
  double theta_y = 0.0, theta_x = 0.0, alpha = 0.0, phi = 0.0, length = 0.0;
};

PairParts pair_parts(const Vec3d& p1, const Vec3d& n1, const Vec3d& p2, const Vec3d& n2) {
  PairParts f;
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
  // acos is decreasing with a slope of magnitude >= 1, so when both cosines are <= 1 and differ
  // by more than 1e-14 (far above the error of two libm acos values, < 1e-15) the angle test is
  // decided without them; otherwise (near-ties, a cosine rounded above 1: NaN compares false, as
  // in Open3D) it is computed.
  const double a1 = std::abs(c1), a2 = std::abs(c2);
  const bool far_apart = a1 <= 1.0 && a2 <= 1.0 && std::abs(a2 - a1) > 1e-14;
  if (far_apart ? a2 > a1 : std::acos(a1) > std::acos(a2)) {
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
  f.defined = true;
  f.theta_y = w.dot(*other);
  f.theta_x = u->dot(*other);
  f.alpha = v.dot(*other);
  f.phi = phi;
  f.length = length;
  return f;
}

std::vector<Fpfh> spfh_of(const Cloud& cloud, const Neighbourhoods& nb, int threads) {
  const std::size_t n = cloud.size();
  std::vector<Fpfh> spfh(n);
  for_each_chunk(n, threads, [&](std::size_t, std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      Fpfh& h = spfh[i];
      h.fill(0.0);
      const Neighbourhoods::List list = nb.of(i);
      if (list.count == 0) continue;
      const double increment = 100.0 / static_cast<double>(list.count);
      for (std::size_t k = 0; k < list.count; ++k) {
        const std::size_t j = list.index[k];
        const PairParts f = pair_parts(cloud.points[i], cloud.normals[i], cloud.points[j], cloud.normals[j]);
        // An undefined pair counts as all features 0, as fpfh_pair_feature reports it.
        h[static_cast<std::size_t>(f.defined ? detail::theta_bin(f.theta_y, f.theta_x) : detail::bin_of(0.0, -M_PI, M_PI))] += increment;
        h[static_cast<std::size_t>(11 + detail::bin_of(f.alpha, -1.0, 1.0))] += increment;
        h[static_cast<std::size_t>(22 + detail::bin_of(f.phi, -1.0, 1.0))] += increment;
      }
    }
  });
  return spfh;
}

}  // namespace

std::array<double, 4> fpfh_pair_feature(const Vec3d& p1, const Vec3d& n1, const Vec3d& p2, const Vec3d& n2) {
  const PairParts f = pair_parts(p1, n1, p2, n2);
  if (!f.defined) return {0.0, 0.0, 0.0, 0.0};
  return {std::atan2(f.theta_y, f.theta_x), f.alpha, f.phi, f.length};
}

std::vector<Fpfh> compute_spfh(const Cloud& cloud, const FpfhOptions& options) {
  check_inputs(cloud, options, "compute_spfh");
  return spfh_of(cloud, find_neighbourhoods(cloud, options), options.threads);
}

std::vector<Fpfh> compute_fpfh(const Cloud& cloud, const FpfhOptions& options) {
  check_inputs(cloud, options, "compute_fpfh");
  const std::size_t n = cloud.size();
  std::vector<Fpfh> fpfh(n);
  if (n == 0) return fpfh;
  const Neighbourhoods nb = find_neighbourhoods(cloud, options);
  const std::vector<Fpfh> spfh = spfh_of(cloud, nb, options.threads);
  std::vector<std::array<double, 3>> totals(n);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t b = 0; b < static_cast<std::size_t>(kFpfhBins); ++b) totals[i][b / 11] += spfh[i][b];
  for_each_chunk(n, options.threads, [&](std::size_t, std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      Fpfh& h = fpfh[i];
      h.fill(0.0);
      const Neighbourhoods::List list = nb.of(i);
      if (list.count == 0) continue;
      // Rusu 2009 eq. (4): FPFH(p) = SPFH(p) + (1/k) Σ SPFH(p_k) / ω_k, here with ω_k = d_k² and
      // the weighted sum re-normalised to 100 per sub-histogram instead of the 1/k factor.
      // Per neighbour: w = 1 / d², h += w · SPFH (independent across bins, so it vectorises) and
      // each sub-histogram's total += w · (that SPFH sub-histogram's own total, computed once).
      double sum[3] = {0.0, 0.0, 0.0};
      for (std::size_t k = 0; k < list.count; ++k) {
        const double d2 = list.squared[k];
        if (d2 == 0.0) continue;
        const double w = 1.0 / d2;
        const std::size_t j = list.index[k];
        const Fpfh& s = spfh[j];
        for (std::size_t b = 0; b < static_cast<std::size_t>(kFpfhBins); ++b) h[b] += s[b] * w;
        for (std::size_t t = 0; t < 3; ++t) sum[t] += totals[j][t] * w;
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
  const detail::RadiusGrid grid(cloud.points, radius);
  const std::size_t cap = static_cast<std::size_t>(max_nn);
  for_each_chunk(n, threads, [&](std::size_t, std::size_t begin, std::size_t end) {
    std::vector<std::uint32_t> idx;
    std::vector<double> d2;
    for (std::size_t i = begin; i < end; ++i) {
      const Vec3d& p = cloud.points[i];
      Vec3d to_view = viewpoint - p;
      const double view_norm = to_view.norm();
      to_view = view_norm > 0.0 ? Vec3d(to_view / view_norm) : Vec3d(Vec3d::UnitZ());
      grid.hybrid_of(i, cap, idx, d2);
      const std::size_t k = idx.size();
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

std::vector<std::uint32_t> nearest_all(const std::vector<Fpfh>& queries, const std::vector<Fpfh>& candidates, int threads) {
  std::vector<std::uint32_t> nearest(queries.size(), 0);
  const detail::DescriptorTree tree(candidates);
  for_each_chunk(queries.size(), threads, [&](std::size_t, std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) nearest[i] = tree.nearest(queries[i]);
  });
  return nearest;
}

}  // namespace

std::vector<FeatureMatch> match_features(const std::vector<Fpfh>& source, const std::vector<Fpfh>& target, bool mutual,
                                         int threads) {
  std::vector<FeatureMatch> matches;
  if (source.empty() || target.empty()) return matches;
  const std::vector<std::uint32_t> forward = nearest_all(source, target, threads);
  if (!mutual) {
    for (std::size_t i = 0; i < source.size(); ++i) matches.emplace_back(static_cast<std::uint32_t>(i), forward[i]);
    return matches;
  }
  // The way back is needed only from the target points some source point chose.
  std::vector<std::uint32_t> chosen(forward);
  std::sort(chosen.begin(), chosen.end());
  chosen.erase(std::unique(chosen.begin(), chosen.end()), chosen.end());
  std::vector<Fpfh> chosen_features(chosen.size());
  for (std::size_t c = 0; c < chosen.size(); ++c) chosen_features[c] = target[chosen[c]];
  const std::vector<std::uint32_t> back = nearest_all(chosen_features, source, threads);
  for (std::size_t i = 0; i < source.size(); ++i) {
    const auto c = static_cast<std::size_t>(std::lower_bound(chosen.begin(), chosen.end(), forward[i]) - chosen.begin());
    if (back[c] == i) matches.emplace_back(static_cast<std::uint32_t>(i), forward[i]);
  }
  return matches;
}

}  // namespace synthreg::reg
