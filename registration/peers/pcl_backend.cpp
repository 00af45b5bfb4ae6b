// The pcl_* regrun methods: PCL's own implementations (libpcl-dev 1.13) behind our Registration
// interface, so a study runs the peer on exactly our clouds, parameters, initial guesses and
// timing (issue 6; docs/registration.md "Peer backends"). Built only when CMake finds PCL
// (SYNTHREG_WITH_PCL); this is the only file that includes PCL headers (its own object library).
//
// pcl_gicp    pcl::GeneralizedIterativeClosestPoint<PointXYZ, PointXYZ> (Segal et al. 2009)
// pcl_gicp6d  pcl::GeneralizedIterativeClosestPoint6D (Korn et al. 2014, "Color supported
//             generalized-ICP": nearest neighbours in (x, y, z, w·L*, w·a*, w·b*))
// pcl_ndt     pcl::NormalDistributionsTransform<PointXYZ, PointXYZ> (Magnusson 2009)
//
// Both GICPs get our per-point covariances (setSourceCovariances / setTargetCovariances), so they
// optimise the same cost terms as our gicp / color6d_gicp; they run once per stage of our
// correspondence-distance schedule (method_common.hpp). NDT has no correspondence distance: one
// run at its voxel resolution; max_correspondence_distance is then only the scoring bound.
//
// PCL starts every run from the identity on a source cloud we place at the guess in double
// precision (covariances rotated with it), and we compose the result with the guess: PCL 1.13's
// GICP6D mixes up a non-identity guess (its Mahalanobis terms use R·R_guess but its BFGS step
// and its final composition treat the guess as a pure offset), and PCL works in float.
//
// RMSE and fitness are ours at the final pose (nearest target point within the stage's
// max_correspondence_distance, RMSE over those inliers, fitness = inliers / source points), as
// the Open3D peers report Open3D's equivalent; the log has one row per stage. PCL runs single-
// threaded here and is deterministic.
#include <pcl/console/print.h>
#include <pcl/exceptions.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/gicp.h>
#include <pcl/registration/gicp6d.h>
#include <pcl/registration/ndt.h>

#include <Eigen/Geometry>
#include <cmath>
#include <memory>
#include <mutex>
#include <type_traits>

#include "../method_common.hpp"
#include "peers.hpp"
#include "synthreg/color.hpp"
#include "synthreg/error.hpp"
#include "synthreg/params.hpp"
#include "synthreg/registration/kdtree.hpp"
#include "synthreg/registration/solver.hpp"

namespace synthreg::reg {

namespace {

using Covariances = pcl::GeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ>::MatricesVector;

// The iteration counters PCL keeps protected (the GICPs have no getFinalNumIteration).
class Gicp3d final : public pcl::GeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> {
 public:
  [[nodiscard]] int iterations() const { return nr_iterations_; }
};

class Gicp6d final : public pcl::GeneralizedIterativeClosestPoint6D {
 public:
  explicit Gicp6d(float lab_weight) : pcl::GeneralizedIterativeClosestPoint6D(lab_weight) {}
  [[nodiscard]] int iterations() const { return nr_iterations_; }
};

using Ndt = pcl::NormalDistributionsTransform<pcl::PointXYZ, pcl::PointXYZ>;

/// PCL prints its own errors (empty clouds, too few correspondences) to stderr; every one of them
/// comes back to us as a result (status and reason), and the library never prints (STYLE.md).
void silence_pcl() {
  static std::once_flag once;
  std::call_once(once, [] { pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS); });
}

void put_xyz(pcl::PointXYZ& p, const Vec3d& x) {
  p.x = static_cast<float>(x.x());
  p.y = static_cast<float>(x.y());
  p.z = static_cast<float>(x.z());
}

void put_xyz(pcl::PointXYZRGBA& p, const Vec3d& x) {
  p.x = static_cast<float>(x.x());
  p.y = static_cast<float>(x.y());
  p.z = static_cast<float>(x.z());
}

/// `c` as PCL points placed by T (source at the guess; identity for the target). GICP6D converts
/// 8-bit sRGB to L*a*b* itself, so our linear colours go back to sRGB.
template <class Point>
typename pcl::PointCloud<Point>::Ptr to_pcl(const Cloud& c, const Mat4d& T) {
  auto out = std::make_shared<pcl::PointCloud<Point>>();
  out->resize(c.size());
  const Mat3d R = T.topLeftCorner<3, 3>();
  const Vec3d t = T.topRightCorner<3, 1>();
  for (std::size_t i = 0; i < c.size(); ++i) {
    Point& p = (*out)[i];
    put_xyz(p, R * c.points[i] + t);
    if constexpr (std::is_same_v<Point, pcl::PointXYZRGBA>) {
      p.r = linear_to_srgb8(c.colors[i].x());
      p.g = linear_to_srgb8(c.colors[i].y());
      p.b = linear_to_srgb8(c.colors[i].z());
      p.a = 255;
    }
  }
  return out;
}

std::shared_ptr<Covariances> covariances(const Cloud& c, const Mat4d& T) {
  auto out = std::make_shared<Covariances>(c.size());
  const Mat3d R = T.topLeftCorner<3, 3>();
  for (std::size_t i = 0; i < c.size(); ++i) (*out)[i] = R * c.covariances[i] * R.transpose();
  return out;
}

/// PCL's float result as a rigid double transform (rotation re-orthonormalised).
Mat4d from_pcl(const Eigen::Matrix4f& T_pcl) {
  const Mat4d T = T_pcl.cast<double>();
  Mat4d out = Mat4d::Identity();
  out.topLeftCorner<3, 3>() = Eigen::Quaterniond(Mat3d(T.topLeftCorner<3, 3>())).normalized().toRotationMatrix();
  out.topRightCorner<3, 1>() = T.topRightCorner<3, 1>();
  return out;
}

/// Our RMSE / fitness of `T_target_source` within `max_distance`, as the other methods report them.
void score(const Cloud& source, const KdTree& target_tree, const Mat4d& T_target_source, double max_distance,
           RegistrationResult& r) {
  const Mat3d R = T_target_source.topLeftCorner<3, 3>();
  const Vec3d t = T_target_source.topRightCorner<3, 1>();
  const double max_d2 = max_distance * max_distance;
  double sum = 0.0;
  std::size_t inliers = 0;
  for (const Vec3d& p : source.points) {
    std::size_t j = 0;
    double d2 = 0.0;
    if (target_tree.nearest_within(R * p + t, max_d2, j, d2)) {
      sum += d2;
      ++inliers;
    }
  }
  r.rmse = inliers > 0 ? std::sqrt(sum / static_cast<double>(inliers)) : 0.0;
  r.fitness = static_cast<double>(inliers) / static_cast<double>(source.size());
  if (inliers == 0) {
    r.status = Status::failed;
    r.converged = false;
    r.reason = "no correspondences within max_correspondence_distance";
  }
}

enum class Kind { gicp, gicp6d, ndt };

class PclMethod final : public Registration {
 public:
  PclMethod(std::string name, Kind kind, const MethodParams& params) : name_(std::move(name)), kind_(kind) {
    ParamReader reader("method '" + name_ + "'", params);
    reader.read("max_correspondence_distance", max_distance_);
    reader.read_int("max_iterations", max_iterations_, 1, 1'000'000);
    reader.read("translation_tolerance", translation_tolerance_);
    reader.read("rotation_tolerance", rotation_tolerance_);
    if (kind_ == Kind::ndt) {
      reader.read("resolution", resolution_);
      reader.read("step_size", step_size_);
      reader.read("outlier_ratio", outlier_ratio_);
    } else {
      reader.read("coarse_correspondence_distance", schedule_.coarse);
      reader.read("distance_factor_per_stage", schedule_.factor);
      reader.read_int("max_optimizer_iterations", max_optimizer_iterations_, 1, 1'000'000);
    }
    if (kind_ == Kind::gicp6d) reader.read("lab_weight", lab_weight_);
    reader.finish();
    if (kind_ != Kind::ndt) check_schedule(name_, schedule_);
    if (!(max_distance_ > 0.0)) throw Error("method '" + name_ + "': max_correspondence_distance must be > 0");
    if (!(translation_tolerance_ > 0.0) || !(rotation_tolerance_ > 0.0))
      throw Error("method '" + name_ + "': translation_tolerance and rotation_tolerance must be > 0");
    if (!(rotation_tolerance_ < M_PI)) throw Error("method '" + name_ + "': rotation_tolerance must be < pi");
    if (!(lab_weight_ >= 0.0)) throw Error("method '" + name_ + "': lab_weight must be >= 0");
    if (!(resolution_ > 0.0) || !(step_size_ > 0.0))
      throw Error("method '" + name_ + "': resolution and step_size must be > 0");
    if (!(outlier_ratio_ >= 0.0 && outlier_ratio_ < 1.0))
      throw Error("method '" + name_ + "': outlier_ratio must be in [0, 1)");
  }

  [[nodiscard]] std::string name() const override { return name_; }
  [[nodiscard]] nlohmann::json parameters() const override {
    nlohmann::json j = {{"backend", "PCL " PCL_VERSION_PRETTY},
                        {"max_correspondence_distance", max_distance_},
                        {"max_iterations", max_iterations_},
                        {"translation_tolerance", translation_tolerance_},
                        {"rotation_tolerance", rotation_tolerance_},
                        {"threads", 1}};
    if (kind_ == Kind::ndt) {
      j["resolution"] = resolution_;
      j["step_size"] = step_size_;
      j["outlier_ratio"] = outlier_ratio_;
    } else {
      schedule_json(schedule_, j);
      j["max_optimizer_iterations"] = max_optimizer_iterations_;
    }
    if (kind_ == Kind::gicp6d) j["lab_weight"] = lab_weight_;
    return j;
  }
  [[nodiscard]] CloudNeeds needs() const override {
    CloudNeeds n;
    n.colors = kind_ == Kind::gicp6d;
    n.covariances = kind_ != Kind::ndt;
    return n;
  }

  [[nodiscard]] RegistrationResult align(const Cloud& source, const Cloud& target, const Mat4d& T_guess) const override {
    if (auto why = check_cloud(source, "source", 6); !why.empty()) return failed_result(T_guess, why);
    if (auto why = check_cloud(target, "target", 6); !why.empty()) return failed_result(T_guess, why);
    if (!T_guess.allFinite()) return failed_result(T_guess, "the initial guess is not finite");
    const CloudNeeds n = needs();
    if (n.colors && (!source.has_colors() || !target.has_colors()))
      return failed_result(T_guess, name_ + " needs colours on both clouds");
    if (n.covariances && (!source.has_covariances() || !target.has_covariances()))
      return failed_result(T_guess, name_ + " needs covariances on both clouds");
    silence_pcl();
    try {
      const KdTree tree(target.points);
      switch (kind_) {
        case Kind::gicp: {
          Gicp3d gicp;  // PCL's registration objects capture `this`: never copied
          return align_gicp<pcl::PointXYZ>(gicp, source, target, tree, T_guess);
        }
        case Kind::gicp6d: {
          Gicp6d gicp(static_cast<float>(lab_weight_));
          return align_gicp<pcl::PointXYZRGBA>(gicp, source, target, tree, T_guess);
        }
        case Kind::ndt: return align_ndt(source, target, tree, T_guess);
      }
      return failed_result(T_guess, name_ + ": unknown kind");
    } catch (const pcl::PCLException& e) {
      return failed_result(T_guess, name_ + ": PCL: " + e.detailedMessage());
    } catch (const std::exception& e) {
      return failed_result(T_guess, name_ + ": PCL: " + e.what());
    }
  }

 private:
  template <class Point, class Method>
  RegistrationResult align_gicp(Method& method, const Cloud& source, const Cloud& target, const KdTree& tree,
                                const Mat4d& T_guess) const {
    // One PCL object for all stages: its target trees (and GICP6D's L*a*b* tree) are built once.
    method.setInputTarget(to_pcl<Point>(target, Mat4d::Identity()));
    method.setTargetCovariances(covariances(target, Mat4d::Identity()));
    method.setMaximumIterations(max_iterations_);
    method.setMaximumOptimizerIterations(max_optimizer_iterations_);
    // PCL stops when no element of the iteration's change in T exceeds these: rotation-matrix
    // entries (≈ rad for small angles) and translation (m).
    method.setTransformationEpsilon(translation_tolerance_);
    method.setRotationEpsilon(rotation_tolerance_);
    SolverSettings settings;
    settings.options.max_correspondence_distance = max_distance_;
    return run_schedule(settings, schedule_, T_guess, [&](const SolverSettings& stage, const Mat4d& T0, std::size_t, bool) {
      const double d = stage.options.max_correspondence_distance;
      method.setInputSource(to_pcl<Point>(source, T0));
      method.setSourceCovariances(covariances(source, T0));  // after setInputSource, which resets them
      method.setMaxCorrespondenceDistance(d);
      pcl::PointCloud<Point> aligned;
      method.align(aligned);
      RegistrationResult out;
      out.iterations = method.iterations();
      if (!method.hasConverged() && out.iterations == 0)
        return failed_result(T0, name_ + ": PCL found fewer than 4 correspondences within " + std::to_string(d) + " m");
      out.T_target_source = from_pcl(method.getFinalTransformation()) * T0;
      out.converged = method.hasConverged() && out.iterations < max_iterations_;
      score(source, tree, out.T_target_source, d, out);
      out.log.push_back({out.iterations, out.rmse, out.fitness});
      return out;
    });
  }

  RegistrationResult align_ndt(const Cloud& source, const Cloud& target, const KdTree& tree, const Mat4d& T_guess) const {
    Ndt ndt;
    ndt.setResolution(static_cast<float>(resolution_));
    ndt.setStepSize(step_size_);
    ndt.setOulierRatio(outlier_ratio_);  // sic: PCL 1.13's spelling
    ndt.setMaximumIterations(max_iterations_);
    // NDT compares the squared translation of a step with its epsilon, and the step's
    // cos(rotation angle) with its rotation epsilon.
    ndt.setTransformationEpsilon(translation_tolerance_ * translation_tolerance_);
    ndt.setTransformationRotationEpsilon(std::cos(rotation_tolerance_));
    ndt.setInputTarget(to_pcl<pcl::PointXYZ>(target, Mat4d::Identity()));
    ndt.setInputSource(to_pcl<pcl::PointXYZ>(source, T_guess));
    pcl::PointCloud<pcl::PointXYZ> aligned;
    ndt.align(aligned);
    RegistrationResult out;
    out.iterations = ndt.getFinalNumIteration();
    if (!ndt.hasConverged() && out.iterations == 0)
      return failed_result(T_guess, name_ + ": PCL NDT made no step (no target voxel with enough points at resolution " +
                                        std::to_string(resolution_) + " m, or a non-finite step)");
    out.T_target_source = from_pcl(ndt.getFinalTransformation()) * T_guess;
    out.converged = ndt.hasConverged() && out.iterations < max_iterations_;
    score(source, tree, out.T_target_source, max_distance_, out);
    out.log.push_back({out.iterations, out.rmse, out.fitness});
    return out;
  }

  std::string name_;
  Kind kind_;
  double max_distance_ = 0.05, translation_tolerance_ = 1e-6, rotation_tolerance_ = 1e-6;
  int max_iterations_ = 50, max_optimizer_iterations_ = 20;
  DistanceSchedule schedule_;
  double lab_weight_ = 0.032;                                      // PCL's default
  double resolution_ = 0.15, step_size_ = 0.1, outlier_ratio_ = 0.55;  // NDT
};

}  // namespace

std::unique_ptr<Registration> make_pcl(const std::string& name, const MethodParams& params) {
  if (name == "pcl_gicp") return std::make_unique<PclMethod>(name, Kind::gicp, params);
  if (name == "pcl_gicp6d") return std::make_unique<PclMethod>(name, Kind::gicp6d, params);
  if (name == "pcl_ndt") return std::make_unique<PclMethod>(name, Kind::ndt, params);
  return nullptr;
}

}  // namespace synthreg::reg
