// Fast Global Registration (Zhou, Park, Koltun 2016, ECCV): FPFH correspondences filtered by the
// mutual test and the tuple test (Sec. 3.1, as Open3D's AdvancedMatching), then the Geman–McClure
// objective E(T) = Σ ρ(‖T p − q‖), ρ(x) = μ x² / (μ + x²) (eq. (6)) minimised through its line
// process: weights l = (μ / (μ + r²))² (eq. (7)) alternating with a weighted Gauss–Newton step on T
// (Sec. 3.2), with graduated non-convexity: μ starts at D² (D the larger cloud's radius about its
// centroid, as Open3D's normalisation) and is divided by `division_factor` every 4 iterations while
// above max_correspondence_distance² (Sec. 3.3).
//
// Deterministic: the tuple draws are KeyedRng(seed, k) in a fixed serial order and every sum runs
// serially in correspondence order, so the result does not depend on the thread count.
#include <algorithm>
#include <cmath>
#include <utility>
#include <string>

#include <Eigen/Cholesky>

#include "method_common.hpp"
#include "synthreg/error.hpp"
#include "synthreg/params.hpp"
#include "synthreg/pose_io.hpp"
#include "synthreg/registration/method_table.hpp"
#include "synthreg/registration/fgr.hpp"
#include "synthreg/registration/fpfh.hpp"
#include "synthreg/registration/kdtree.hpp"
#include "synthreg/rng.hpp"

namespace synthreg::reg {

namespace {

struct FgrOptions {
  double max_correspondence_distance = 0.025;  ///< m; δ: μ stops at δ² (Open3D's default value, here metric)
  double fitness_distance = 0.15;              ///< m; only for the reported fitness / RMSE
  double division_factor = 1.4;
  int iterations = 64;
  bool mutual_filter = true;
  bool tuple_test = true;
  double tuple_scale = 0.95;
  int max_tuples = 1000;
  std::uint64_t seed = 1;
  int threads = 0;
};

/// Mutual nearest descriptors, then the tuple test: random triples of correspondences whose three
/// edge lengths agree within tuple_scale on both sides (Zhou et al. 2016, Sec. 3.1); the accepted
/// triples' correspondences, with repeats, as Open3D.
std::vector<FeatureMatch> fgr_correspondences(const Cloud& s, const Cloud& t, const std::vector<Fpfh>& fs,
                                              const std::vector<Fpfh>& ft, const FgrOptions& o) {
  std::vector<FeatureMatch> matches = match_features(fs, ft, o.mutual_filter, o.threads);
  if (!o.tuple_test || matches.size() < 3) return matches;
  const KeyedRng rng(o.seed, 0, RngStream::kFgr);
  const std::size_t n = matches.size(), trials = n * 100;
  std::vector<FeatureMatch> kept;
  int tuples = 0;
  for (std::size_t k = 0; k < trials && tuples < o.max_tuples; ++k) {
    const std::array<std::uint32_t, 4> w = rng.bits(k);
    const FeatureMatch* c[3] = {&matches[w[0] % n], &matches[w[1] % n], &matches[w[2] % n]};
    bool ok = true;
    for (int a = 0; a < 3 && ok; ++a) {
      const int b = (a + 1) % 3;
      const double ls = (s.points[c[a]->first] - s.points[c[b]->first]).norm();
      const double lt = (t.points[c[a]->second] - t.points[c[b]->second]).norm();
      ok = ls * o.tuple_scale < lt && lt < ls / o.tuple_scale;
    }
    if (!ok) continue;
    for (const FeatureMatch* m : c) kept.push_back(*m);
    ++tuples;
  }
  return kept;
}

double radius_about_centroid(const std::vector<Vec3d>& points, const Vec3d& c) {
  double r2 = 0.0;
  for (const Vec3d& p : points) r2 = std::max(r2, (p - c).squaredNorm());
  return std::sqrt(r2);
}

IterationLog correspondence_log(const Cloud& s, const Cloud& t, const std::vector<FeatureMatch>& m, const Mat4d& T,
                                double max_d2, int iteration) {
  IterationLog l;
  l.iteration = iteration;
  std::size_t inliers = 0;
  double sum = 0.0;
  for (const FeatureMatch& c : m) {
    const double d2 = (rotation_of(T) * s.points[c.first] + translation_of(T) - t.points[c.second]).squaredNorm();
    if (d2 <= max_d2) {
      ++inliers;
      sum += d2;
    }
  }
  l.fitness = m.empty() ? 0.0 : static_cast<double>(inliers) / static_cast<double>(m.size());
  l.rmse = inliers ? std::sqrt(sum / static_cast<double>(inliers)) : 0.0;
  return l;
}

class Fgr final : public Registration {
 public:
  explicit Fgr(const MethodParams& params) {
    ParamReader reader("method 'fgr'", params);
    reader.read("voxel_size", cloud_.voxel_size);
    reader.read("normal_radius", cloud_.normal_radius);
    reader.read_int("normal_max_nn", cloud_.normal_max_nn, 3, 1'000'000);
    reader.read("feature_radius", features_.radius);
    reader.read_int("feature_max_nn", features_.max_nn, 2, 1'000'000);
    reader.read("max_correspondence_distance", o_.max_correspondence_distance);
    reader.read("fitness_distance", o_.fitness_distance);
    reader.read("division_factor", o_.division_factor);
    reader.read_int("iterations", o_.iterations, 1, 1'000'000);
    reader.read_bool("mutual_filter", o_.mutual_filter);
    reader.read_bool("tuple_test", o_.tuple_test);
    reader.read("tuple_scale", o_.tuple_scale);
    reader.read_int("max_tuples", o_.max_tuples, 1, 1'000'000'000);
    reader.read_uint64("seed", o_.seed, 0, std::uint64_t{1} << 53);
    reader.read_int("threads", o_.threads, 0, 4096);
    reader.finish();
    features_.threads = o_.threads;
    if (!(cloud_.voxel_size >= 0.0)) throw Error("method 'fgr': voxel_size must be >= 0");
    if (!(cloud_.normal_radius > 0.0) || !(features_.radius > 0.0))
      throw Error("method 'fgr': normal_radius and feature_radius must be > 0");
    if (!(o_.max_correspondence_distance > 0.0) || !(o_.fitness_distance > 0.0))
      throw Error("method 'fgr': max_correspondence_distance and fitness_distance must be > 0");
    if (!(o_.division_factor > 1.0)) throw Error("method 'fgr': division_factor must be > 1");
    if (!(o_.tuple_scale > 0.0 && o_.tuple_scale < 1.0)) throw Error("method 'fgr': tuple_scale must be in (0, 1)");
  }

  [[nodiscard]] std::string name() const override { return "fgr"; }
  [[nodiscard]] nlohmann::json parameters() const override {
    return {{"voxel_size", cloud_.voxel_size},
            {"normal_radius", cloud_.normal_radius},
            {"normal_max_nn", cloud_.normal_max_nn},
            {"feature_radius", features_.radius},
            {"feature_max_nn", features_.max_nn},
            {"max_correspondence_distance", o_.max_correspondence_distance},
            {"fitness_distance", o_.fitness_distance},
            {"division_factor", o_.division_factor},
            {"iterations", o_.iterations},
            {"mutual_filter", o_.mutual_filter},
            {"tuple_test", o_.tuple_test},
            {"tuple_scale", o_.tuple_scale},
            {"max_tuples", o_.max_tuples},
            {"seed", o_.seed},
            {"threads", o_.threads},
            {"uses_initial_guess", false}};
  }
  [[nodiscard]] CloudNeeds needs() const override {
    CloudNeeds n;
    n.normals = !(cloud_.voxel_size > 0.0);
    return n;
  }

  [[nodiscard]] RegistrationResult align(const Cloud& source_in, const Cloud& target_in, const Mat4d& T_guess) const override {
    try {
      FeaturePair pair;
      if (auto why = prepare_feature_pair(source_in, target_in, cloud_, features_, o_.threads, pair); !why.empty())
        return failed_result(T_guess, "fgr: " + why);
      const Cloud& source = pair.source;
      const Cloud& target = pair.target;
      const std::vector<Fpfh>& fs = pair.source_features;
      const std::vector<Fpfh>& ft = pair.target_features;
      const std::vector<FeatureMatch> corr = fgr_correspondences(source, target, fs, ft, o_);
      if (corr.size() < 10)  // as Open3D
        return failed_result(T_guess, "fgr: " + std::to_string(corr.size()) +
                                          " correspondences after the mutual and tuple tests (at least 10 are needed)");

      // Centred coordinates keep the 6×6 system well conditioned (Open3D normalises the same way).
      const Vec3d cs = centroid(source.points), ct = centroid(target.points);
      const double D = std::max(radius_about_centroid(source.points, cs), radius_about_centroid(target.points, ct));
      double mu = D * D;
      const double mu_min = o_.max_correspondence_distance * o_.max_correspondence_distance;
      Mat4d T = Mat4d::Identity();  // centred source → centred target
      RegistrationResult result;
      const double fit2 = o_.fitness_distance * o_.fitness_distance;
      const auto uncentred = [&](const Mat4d& Tc) {
        Mat4d A = Mat4d::Identity(), B = Mat4d::Identity();
        A.topRightCorner<3, 1>() = ct;
        B.topRightCorner<3, 1>() = -cs;
        return Mat4d(A * Tc * B);
      };
      for (int it = 0; it < o_.iterations; ++it) {
        Mat6d H = Mat6d::Zero();
        Vec6d b = Vec6d::Zero();
        const Mat3d R = rotation_of(T);
        const Vec3d t = translation_of(T);
        for (const FeatureMatch& c : corr) {
          const Vec3d p = R * (source.points[c.first] - cs) + t;
          const Vec3d r = p - (target.points[c.second] - ct);
          const double l = mu / (mu + r.squaredNorm());
          const double w = l * l;  // eq. (7): the optimal line process
          Eigen::Matrix<double, 3, 6> J;
          J.leftCols<3>() = -skew(p);
          J.rightCols<3>() = Mat3d::Identity();
          H.noalias() += w * J.transpose() * J;
          b.noalias() += w * J.transpose() * r;
        }
        const Eigen::LDLT<Mat6d> ldlt(H);
        const Vec6d delta = ldlt.solve(-b);
        if (ldlt.info() != Eigen::Success || !delta.allFinite())
          return failed_result(T_guess, "fgr: singular system at iteration " + std::to_string(it));
        T = se3_exp(delta) * T;
        // Graduated non-convexity, after the step as Open3D (the first step at μ = D²).
        if (it % 4 == 0 && mu > mu_min) mu = std::max(mu / o_.division_factor, mu_min);
        result.log.push_back(correspondence_log(source, target, corr, uncentred(T), fit2, it));
      }
      result.T_target_source = uncentred(T);
      result.iterations = o_.iterations;
      // Reported fitness / RMSE: nearest neighbours of the downsampled source within fitness_distance.
      const KdTree tree(target.points);
      std::size_t inliers = 0;
      double sum = 0.0;
      for (const Vec3d& p : source.points) {
        std::size_t j = 0;
        double d2 = 0.0;
        if (tree.nearest(rotation_of(result.T_target_source) * p + translation_of(result.T_target_source), j, d2) && d2 <= fit2) {
          ++inliers;
          sum += d2;
        }
      }
      result.fitness = static_cast<double>(inliers) / static_cast<double>(source.size());
      result.rmse = inliers ? std::sqrt(sum / static_cast<double>(inliers)) : 0.0;
      result.converged = true;
      if (!result.T_target_source.allFinite()) return failed_result(T_guess, "fgr: non-finite estimate");
      return result;
    } catch (const std::exception& e) {
      return failed_result(T_guess, std::string("fgr: ") + e.what());
    }
  }

 private:
  FeatureCloudOptions cloud_;
  FpfhOptions features_;
  FgrOptions o_;
};

}  // namespace

std::unique_ptr<Registration> make_fgr(const MethodParams& params) { return std::make_unique<Fgr>(params); }

}  // namespace synthreg::reg
