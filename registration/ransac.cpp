// RANSAC over FPFH correspondences (Fischler & Bolles 1981; Open3D's feature-matching RANSAC
// conventions, see ransac.hpp) and the regrun method `ransac`.
#include "synthreg/registration/ransac.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include <Eigen/Geometry>

#include "method_common.hpp"
#include "synthreg/error.hpp"
#include "synthreg/params.hpp"
#include "synthreg/pose_io.hpp"
#include "synthreg/registration/kdtree.hpp"
#include "synthreg/rng.hpp"

namespace synthreg::reg {

namespace {

/// Samples scored per block; the stop test is applied in sample order after each block.
constexpr std::size_t kBlock = 1024;

struct Hypothesis {
  bool valid = false;
  Mat4d T = Mat4d::Identity();
  std::size_t inliers = 0;
  double fitness = 0.0;  ///< inlier correspondences / correspondences
  double rmse = 0.0;
};

/// Open3D's IsBetterRANSACThan: higher fitness, then lower RMSE.
bool better(const Hypothesis& a, const Hypothesis& b) {
  if (!a.valid) return false;
  if (!b.valid) return true;
  return a.fitness > b.fitness || (a.fitness == b.fitness && a.rmse < b.rmse);
}

/// Rigid fit (Umeyama 1991 without scale) of the matched points.
Mat4d fit(const Cloud& source, const Cloud& target, const std::vector<FeatureMatch>& matches,
          const std::size_t* which, std::size_t count) {
  Eigen::Matrix3Xd src(3, static_cast<Eigen::Index>(count)), dst(3, static_cast<Eigen::Index>(count));
  for (std::size_t k = 0; k < count; ++k) {
    const FeatureMatch& m = matches[which ? which[k] : k];
    src.col(static_cast<Eigen::Index>(k)) = source.points[m.first];
    dst.col(static_cast<Eigen::Index>(k)) = target.points[m.second];
  }
  return Eigen::umeyama(src, dst, false);
}

struct Checkers {
  const RansacOptions& o;
  double max_d2;
  double min_normal_cos;
  /// Open3D's CorrespondenceCheckerBasedOnEdgeLength / OnDistance / OnNormal, cheapest first.
  bool edges_ok(const Cloud& s, const Cloud& t, const std::vector<FeatureMatch>& m, const std::size_t* k) const {
    if (!(o.edge_length > 0.0)) return true;
    for (int a = 0; a < 3; ++a)
      for (int b = a + 1; b < 3; ++b) {
        const double ds = (s.points[m[k[a]].first] - s.points[m[k[b]].first]).norm();
        const double dt = (t.points[m[k[a]].second] - t.points[m[k[b]].second]).norm();
        if (ds < dt * o.edge_length || dt < ds * o.edge_length) return false;
      }
    return true;
  }
  bool pose_ok(const Cloud& s, const Cloud& t, const std::vector<FeatureMatch>& m, const std::size_t* k, const Mat4d& T) const {
    const Mat3d R = T.topLeftCorner<3, 3>();
    const Vec3d tr = T.topRightCorner<3, 1>();
    for (int a = 0; a < 3; ++a) {
      const FeatureMatch& c = m[k[a]];
      if (o.distance_check && (R * s.points[c.first] + tr - t.points[c.second]).squaredNorm() > max_d2) return false;
      if (o.normal_angle_deg > 0.0 && (R * s.normals[c.first]).dot(t.normals[c.second]) < min_normal_cos) return false;
    }
    return true;
  }
};

/// Inlier correspondences of a pose (Open3D's EvaluateRANSACBasedOnCorrespondence).
Hypothesis score(const Cloud& s, const Cloud& t, const std::vector<FeatureMatch>& m, const Mat4d& T, double max_d2) {
  Hypothesis h;
  h.valid = true;
  h.T = T;
  const Mat3d R = T.topLeftCorner<3, 3>();
  const Vec3d tr = T.topRightCorner<3, 1>();
  double sum = 0.0;
  for (const FeatureMatch& c : m) {
    const double d2 = (R * s.points[c.first] + tr - t.points[c.second]).squaredNorm();
    if (d2 < max_d2) {
      sum += d2;
      ++h.inliers;
    }
  }
  h.fitness = static_cast<double>(h.inliers) / static_cast<double>(m.size());
  h.rmse = h.inliers ? std::sqrt(sum / static_cast<double>(h.inliers)) : 0.0;
  return h;
}

/// Nearest-neighbour fitness and RMSE of the source under T (what the local methods report).
IterationLog nearest_neighbour_log(const Cloud& s, const KdTree& tree, const Mat4d& T, double max_d2, int iteration) {
  IterationLog l;
  l.iteration = iteration;
  const Mat3d R = T.topLeftCorner<3, 3>();
  const Vec3d tr = T.topRightCorner<3, 1>();
  std::size_t inliers = 0;
  double sum = 0.0;
  for (const Vec3d& p : s.points) {
    std::size_t j = 0;
    double d2 = 0.0;
    if (tree.nearest(R * p + tr, j, d2) && d2 <= max_d2) {
      ++inliers;
      sum += d2;
    }
  }
  l.fitness = s.empty() ? 0.0 : static_cast<double>(inliers) / static_cast<double>(s.size());
  l.rmse = inliers ? std::sqrt(sum / static_cast<double>(inliers)) : 0.0;
  return l;
}

std::string check_options(const RansacOptions& o) {
  if (!(o.max_correspondence_distance > 0.0)) return "max_correspondence_distance must be > 0";
  if (!(o.edge_length >= 0.0 && o.edge_length < 1.0)) return "edge_length must be in [0, 1)";
  if (!(o.normal_angle_deg >= 0.0 && o.normal_angle_deg <= 180.0)) return "normal_angle_deg must be in [0, 180]";
  if (o.max_iterations < 1) return "max_iterations must be >= 1";
  if (!(o.confidence > 0.0 && o.confidence < 1.0)) return "confidence must be in (0, 1)";
  if (o.threads < 0) return "threads must be >= 0";
  return "";
}

}  // namespace

RegistrationResult ransac_on_features(const Cloud& source, const Cloud& target, const std::vector<Fpfh>& source_features,
                                      const std::vector<Fpfh>& target_features, const RansacOptions& o) {
  const Mat4d identity = Mat4d::Identity();
  try {
    if (auto why = check_options(o); !why.empty()) return failed_result(identity, "ransac: " + why);
    if (source_features.size() != source.size() || target_features.size() != target.size())
      return failed_result(identity, "ransac: one descriptor per point is needed");
    if (source.size() < 3 || target.size() < 3)
      return failed_result(identity, "ransac: too few points for features (source " + std::to_string(source.size()) +
                                         ", target " + std::to_string(target.size()) + "; at least 3 each)");
    if (o.normal_angle_deg > 0.0 && (!source.has_normals() || !target.has_normals()))
      return failed_result(identity, "ransac: the normal checker needs normals on both clouds");

    std::vector<FeatureMatch> matches = match_features(source_features, target_features, o.mutual_filter, o.threads);
    if (o.mutual_filter && matches.size() < 9)  // as Open3D: too few mutual matches → all matches
      matches = match_features(source_features, target_features, false, o.threads);
    if (matches.size() < 3)
      return failed_result(identity, "ransac: " + std::to_string(matches.size()) + " feature correspondences, at least 3 are needed");

    const double max_d2 = o.max_correspondence_distance * o.max_correspondence_distance;
    const Checkers checkers{o, max_d2, std::cos(o.normal_angle_deg * M_PI / 180.0)};
    const KeyedRng rng(o.seed, 0, RngStream::kRansac);
    const KdTree tree(target.points);
    const std::size_t n_matches = matches.size();
    const std::size_t max_iter = static_cast<std::size_t>(o.max_iterations);

    RegistrationResult result;
    Hypothesis best;
    std::size_t exit_at = max_iter;  // samples to draw; lowered by the confidence test
    std::vector<Hypothesis> block(kBlock);
    std::size_t drawn = 0;
    for (std::size_t begin = 0; begin < exit_at; begin += kBlock) {
      const std::size_t end = std::min(begin + kBlock, max_iter);
      for_each_chunk(end - begin, o.threads, [&](std::size_t, std::size_t b0, std::size_t b1) {
        for (std::size_t b = b0; b < b1; ++b) {
          Hypothesis& h = block[b];
          h.valid = false;
          const std::array<std::uint32_t, 4> w = rng.bits(begin + b);
          const std::size_t k[3] = {w[0] % n_matches, w[1] % n_matches, w[2] % n_matches};
          if (k[0] == k[1] || k[0] == k[2] || k[1] == k[2]) continue;
          if (!checkers.edges_ok(source, target, matches, k)) continue;
          const Mat4d T = fit(source, target, matches, k, 3);
          if (!T.allFinite() || !checkers.pose_ok(source, target, matches, k, T)) continue;
          h = score(source, target, matches, T, max_d2);
        }
      });
      // Reduce in sample order, stopping exactly where a serial run would.
      for (std::size_t b = 0; b < end - begin && begin + b < exit_at; ++b) {
        drawn = begin + b + 1;
        if (!better(block[b], best)) continue;
        best = block[b];
        const double w3 = std::pow(best.fitness, 3.0);
        const double needed = w3 >= 1.0 ? 1.0 : std::log(1.0 - o.confidence) / std::log(1.0 - w3);
        if (needed < static_cast<double>(max_iter)) exit_at = std::max<std::size_t>(drawn, static_cast<std::size_t>(std::ceil(needed)));
        result.log.push_back(nearest_neighbour_log(source, tree, best.T, max_d2, static_cast<int>(drawn)));
      }
    }
    result.iterations = static_cast<int>(drawn);
    if (!best.valid || best.inliers < 3)
      return failed_result(identity, "ransac: no sample of the " + std::to_string(n_matches) +
                                         " feature correspondences passed the checkers with 3 inliers (" +
                                         std::to_string(drawn) + " samples)");

    // Refit on every inlier correspondence of the best hypothesis.
    std::vector<std::size_t> inliers;
    const Mat3d R = best.T.topLeftCorner<3, 3>();
    const Vec3d tr = best.T.topRightCorner<3, 1>();
    for (std::size_t c = 0; c < n_matches; ++c)
      if ((R * source.points[matches[c].first] + tr - target.points[matches[c].second]).squaredNorm() < max_d2)
        inliers.push_back(c);
    Mat4d T = fit(source, target, matches, inliers.data(), inliers.size());
    if (!T.allFinite()) T = best.T;
    const IterationLog final_log = nearest_neighbour_log(source, tree, T, max_d2, static_cast<int>(drawn));
    result.log.push_back(final_log);
    result.T_target_source = T;
    result.fitness = final_log.fitness;
    result.rmse = final_log.rmse;
    result.converged = true;
    return result;
  } catch (const std::exception& e) {
    return failed_result(identity, std::string("ransac: ") + e.what());
  }
}

namespace {

class Ransac final : public Registration {
 public:
  explicit Ransac(const MethodParams& params) {
    ParamReader reader("method 'ransac'", params);
    reader.read("voxel_size", cloud_.voxel_size);
    reader.read("normal_radius", cloud_.normal_radius);
    reader.read_int("normal_max_nn", cloud_.normal_max_nn, 3, 1'000'000);
    reader.read("feature_radius", features_.radius);
    reader.read_int("feature_max_nn", features_.max_nn, 2, 1'000'000);
    reader.read("max_correspondence_distance", options_.max_correspondence_distance);
    reader.read_bool("mutual_filter", options_.mutual_filter);
    reader.read("edge_length", options_.edge_length);
    reader.read_bool("distance_check", options_.distance_check);
    reader.read("normal_angle_deg", options_.normal_angle_deg);
    reader.read_int("max_iterations", options_.max_iterations, 1, 1'000'000'000);
    reader.read("confidence", options_.confidence);
    reader.read_uint64("seed", options_.seed, 0, std::uint64_t{1} << 53);
    reader.read_int("threads", options_.threads, 0, 4096);
    reader.finish();
    features_.threads = options_.threads;
    if (!(cloud_.voxel_size >= 0.0)) throw Error("method 'ransac': voxel_size must be >= 0");
    if (!(cloud_.normal_radius > 0.0)) throw Error("method 'ransac': normal_radius must be > 0");
    if (!(features_.radius > 0.0)) throw Error("method 'ransac': feature_radius must be > 0");
    if (auto why = check_options(options_); !why.empty()) throw Error("method 'ransac': " + why);
  }

  [[nodiscard]] std::string name() const override { return "ransac"; }
  [[nodiscard]] nlohmann::json parameters() const override {
    return {{"voxel_size", cloud_.voxel_size},
            {"normal_radius", cloud_.normal_radius},
            {"normal_max_nn", cloud_.normal_max_nn},
            {"feature_radius", features_.radius},
            {"feature_max_nn", features_.max_nn},
            {"max_correspondence_distance", options_.max_correspondence_distance},
            {"mutual_filter", options_.mutual_filter},
            {"edge_length", options_.edge_length},
            {"distance_check", options_.distance_check},
            {"normal_angle_deg", options_.normal_angle_deg},
            {"max_iterations", options_.max_iterations},
            {"confidence", options_.confidence},
            {"seed", options_.seed},
            {"threads", options_.threads},
            {"uses_initial_guess", false}};
  }
  /// The method prepares its own clouds (voxel_size > 0); with voxel_size = 0 it uses the input
  /// as given, which must then carry normals.
  [[nodiscard]] CloudNeeds needs() const override {
    CloudNeeds n;
    n.normals = !(cloud_.voxel_size > 0.0);
    return n;
  }

  [[nodiscard]] RegistrationResult align(const Cloud& source_in, const Cloud& target_in, const Mat4d& T_guess) const override {
    try {
      FeaturePair pair;
      if (auto why = prepare_feature_pair(source_in, target_in, cloud_, features_, options_.threads, pair); !why.empty())
        return failed_result(T_guess, "ransac: " + why);
      const Cloud& source = pair.source;
      const Cloud& target = pair.target;
      const std::vector<Fpfh>& fs = pair.source_features;
      const std::vector<Fpfh>& ft = pair.target_features;
      RegistrationResult r = ransac_on_features(source, target, fs, ft, options_);
      if (r.status != Status::ok) r.T_target_source = T_guess;
      return r;
    } catch (const std::exception& e) {
      return failed_result(T_guess, std::string("ransac: ") + e.what());
    }
  }

 private:
  FeatureCloudOptions cloud_;
  FpfhOptions features_;
  RansacOptions options_;
};

}  // namespace

std::unique_ptr<Registration> make_ransac(const MethodParams& params) { return std::make_unique<Ransac>(params); }

}  // namespace synthreg::reg
