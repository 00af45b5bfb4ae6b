// The open3d_* regrun methods: Open3D's own C++ implementations (libopen3d-dev 0.16) behind our
// Registration interface, so a study runs the peer on exactly our clouds, parameters, initial
// guesses and timing (issue 6; docs/registration.md "Peer backends"). Built only when CMake
// finds Open3D (SYNTHREG_WITH_OPEN3D).
//
// Local methods (open3d_icp_p2p, open3d_icp_p2l, open3d_gicp, open3d_color_icp) run Open3D's
// registration_icp / _generalized_icp / _colored_icp once per stage of our correspondence-distance
// schedule (method_common.hpp), with Open3D's own stopping rule (relative fitness and RMSE change,
// 1e-6 each) and our preset's max_iterations per stage. GICP gets our per-point covariances (as
// our gicp uses them), colored ICP our normals and linear colours.
//
// Global methods (open3d_ransac, open3d_fgr) prepare the clouds as ours do (prepare_feature_cloud:
// voxel grid, radius normals) and then run Open3D's FPFH and its RANSAC / FGR.
//
// Determinism: every call runs Open3D's OpenMP regions on `threads` threads (default 1; more can
// change the last bits through its reductions); RANSAC and FGR draw from Open3D's global random
// engine, so they are serialised and re-seeded with `seed` before each run.
//
// Per-iteration log: Open3D 0.16's C++ API returns no iteration count, but its ICP loop logs each
// iteration at debug level ("ICP Iteration #k: Fitness f, RMSE r", 4 decimals). We route Open3D's
// logger through a thread-local sink while our call runs and keep those rows; everything else
// Open3D says at warning level or above goes to stderr as before.
#include <omp.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <mutex>
#include <regex>

#include <open3d/Open3DConfig.h>
#include <open3d/geometry/KDTreeSearchParam.h>
#include <open3d/geometry/PointCloud.h>
#include <open3d/pipelines/registration/ColoredICP.h>
#include <open3d/pipelines/registration/CorrespondenceChecker.h>
#include <open3d/pipelines/registration/FastGlobalRegistration.h>
#include <open3d/pipelines/registration/Feature.h>
#include <open3d/pipelines/registration/GeneralizedICP.h>
#include <open3d/pipelines/registration/Registration.h>
#include <open3d/pipelines/registration/RobustKernel.h>
#include <open3d/pipelines/registration/TransformationEstimation.h>
#include <open3d/utility/Logging.h>
#include <open3d/utility/Random.h>

#include "../method_common.hpp"
#include "peers.hpp"
#include "synthreg/error.hpp"
#include "synthreg/params.hpp"
#include "synthreg/registration/fpfh.hpp"
#include "synthreg/registration/solver.hpp"

namespace synthreg::reg {

namespace {

namespace o3r = open3d::pipelines::registration;

// ---- Open3D's logger, per calling thread --------------------------------------------------------

thread_local std::vector<std::string>* log_sink = nullptr;

void install_logger() {
  static std::once_flag once;
  std::call_once(once, [] {
    auto& logger = open3d::utility::Logger::GetInstance();
    logger.SetPrintFunction([](const std::string& line) {
      if (line.find("[Open3D DEBUG]") != std::string::npos) {
        if (log_sink != nullptr) log_sink->push_back(line);
        return;
      }
      std::cerr << line << '\n';
    });
    logger.SetVerbosityLevel(open3d::utility::VerbosityLevel::Debug);
  });
}

/// Collects Open3D's debug lines of this thread while alive; sets the OpenMP thread count.
class Call {
 public:
  explicit Call(int threads) {
    install_logger();
    log_sink = &lines_;
    omp_set_num_threads(threads);
  }
  ~Call() { log_sink = nullptr; }
  Call(const Call&) = delete;
  Call& operator=(const Call&) = delete;
  /// The "ICP Iteration #k: Fitness f, RMSE r" rows, numbered from `first`.
  [[nodiscard]] std::vector<IterationLog> iterations(int first) const {
    static const std::regex row(R"(ICP Iteration #(\d+): Fitness ([0-9.eE+-]+), RMSE ([0-9.eE+-]+))");
    std::vector<IterationLog> out;
    std::smatch m;
    for (const std::string& line : lines_)
      if (std::regex_search(line, m, row))
        out.push_back({first + static_cast<int>(out.size()), std::stod(m[3].str()), std::stod(m[2].str())});
    return out;
  }

 private:
  std::vector<std::string> lines_;
};

// ---- clouds ---------------------------------------------------------------------------------------

open3d::geometry::PointCloud to_open3d(const Cloud& c, bool normals, bool colors, bool covariances) {
  open3d::geometry::PointCloud o;
  o.points_ = c.points;
  if (normals) o.normals_ = c.normals;
  if (colors) {
    o.colors_.reserve(c.colors.size());
    for (const Vec3f& rgb : c.colors) o.colors_.push_back(rgb.cast<double>());
  }
  if (covariances) o.covariances_ = c.covariances;
  return o;
}

RegistrationResult from_open3d(const o3r::RegistrationResult& r) {
  RegistrationResult out;
  out.T_target_source = r.transformation_;
  out.rmse = r.inlier_rmse_;
  out.fitness = r.fitness_;
  out.converged = true;  // the local methods set it from the iteration count
  if (r.correspondence_set_.empty()) {
    out.status = Status::failed;
    out.reason = "no correspondences within max_correspondence_distance";
  }
  return out;
}

std::shared_ptr<o3r::RobustKernel> open3d_kernel(RobustKernel kernel, double scale) {
  switch (kernel) {
    case RobustKernel::huber: return std::make_shared<o3r::HuberLoss>(scale);
    case RobustKernel::tukey: return std::make_shared<o3r::TukeyLoss>(scale);
    case RobustKernel::none: break;
  }
  return std::make_shared<o3r::L2Loss>();
}

// ---- local methods ----------------------------------------------------------------------------

enum class Local { p2p, p2l, gicp, color };

class Open3dLocal final : public Registration {
 public:
  Open3dLocal(std::string name, Local kind, const MethodParams& params) : name_(std::move(name)), kind_(kind) {
    // Open3D's defaults, which are ours too: GICP epsilon 1e-3, colored ICP lambda_geometric 0.968.
    extra_ = kind_ == Local::gicp ? 1e-3 : kind_ == Local::color ? 0.968 : 0.0;
    ParamReader reader("method '" + name_ + "'", params);
    std::string kernel = kernel_name(kernel_);
    reader.read_choice("kernel", kernel, {"none", "huber", "tukey"});
    kernel_ = parse_kernel(kernel);
    if (kind_ == Local::p2p && kernel_ != RobustKernel::none)
      throw Error("method '" + name_ + "': Open3D's point-to-point estimation takes no robust kernel");
    max_iterations_ = kind_ == Local::p2p ? 100 : 50;
    reader.read("max_correspondence_distance", max_distance_);
    reader.read_int("max_iterations", max_iterations_, 1, 1'000'000);
    reader.read("relative_fitness", relative_fitness_);
    reader.read("relative_rmse", relative_rmse_);
    reader.read("kernel_scale", kernel_scale_);
    reader.read("coarse_correspondence_distance", schedule_.coarse);
    reader.read("distance_factor_per_stage", schedule_.factor);
    reader.read_int("threads", threads_, 1, 4096);
    if (kind_ == Local::gicp) reader.read("epsilon", extra_);
    if (kind_ == Local::color) reader.read("lambda_geometric", extra_);
    reader.finish();
    check_schedule(name_, schedule_);
    if (!(max_distance_ > 0.0)) throw Error("method '" + name_ + "': max_correspondence_distance must be > 0");
    if (!(relative_fitness_ >= 0.0) || !(relative_rmse_ >= 0.0))
      throw Error("method '" + name_ + "': relative_fitness and relative_rmse must be >= 0");
    if (!(kernel_scale_ > 0.0)) throw Error("method '" + name_ + "': kernel_scale must be > 0");
    if (kind_ == Local::color && !(extra_ >= 0.0 && extra_ <= 1.0))
      throw Error("method '" + name_ + "': lambda_geometric must be in [0, 1]");
    if (kind_ == Local::gicp && !(extra_ > 0.0)) throw Error("method '" + name_ + "': epsilon must be > 0");
  }

  [[nodiscard]] std::string name() const override { return name_; }
  [[nodiscard]] nlohmann::json parameters() const override {
    nlohmann::json j = {{"backend", std::string("Open3D ") + OPEN3D_VERSION},
                        {"max_correspondence_distance", max_distance_},
                        {"max_iterations", max_iterations_},
                        {"relative_fitness", relative_fitness_},
                        {"relative_rmse", relative_rmse_},
                        {"kernel", kernel_name(kernel_)},
                        {"kernel_scale", kernel_scale_},
                        {"threads", threads_}};
    schedule_json(schedule_, j);
    if (kind_ == Local::gicp) j["epsilon"] = extra_;
    if (kind_ == Local::color) j["lambda_geometric"] = extra_;
    return j;
  }
  [[nodiscard]] CloudNeeds needs() const override {
    CloudNeeds n;
    n.normals = kind_ == Local::p2l || kind_ == Local::color;
    n.colors = kind_ == Local::color;
    n.covariances = kind_ == Local::gicp;
    return n;
  }

  [[nodiscard]] RegistrationResult align(const Cloud& source, const Cloud& target, const Mat4d& T_guess) const override {
    if (auto why = check_cloud(source, "source", 6); !why.empty()) return failed_result(T_guess, why);
    if (auto why = check_cloud(target, "target", 6); !why.empty()) return failed_result(T_guess, why);
    const CloudNeeds n = needs();
    if (n.normals && !target.has_normals()) return failed_result(T_guess, name_ + " needs target normals");
    if (n.colors && (!source.has_colors() || !target.has_colors()))
      return failed_result(T_guess, name_ + " needs colours on both clouds");
    if (n.covariances && (!source.has_covariances() || !target.has_covariances()))
      return failed_result(T_guess, name_ + " needs covariances on both clouds");
    try {
      const auto src = to_open3d(source, n.normals && source.has_normals(), n.colors, n.covariances);
      const auto tgt = to_open3d(target, n.normals, n.colors, n.covariances);
      SolverSettings settings;
      settings.options.max_correspondence_distance = max_distance_;
      return run_schedule(settings, schedule_, T_guess, [&](const SolverSettings& stage, const Mat4d& T0, std::size_t, bool) {
        const double d = stage.options.max_correspondence_distance;
        const o3r::ICPConvergenceCriteria criteria(relative_fitness_, relative_rmse_, max_iterations_);
        const Call call(threads_);
        o3r::RegistrationResult r;
        switch (kind_) {
          case Local::p2p:
            r = o3r::RegistrationICP(src, tgt, d, T0, o3r::TransformationEstimationPointToPoint(false), criteria);
            break;
          case Local::p2l:
            r = o3r::RegistrationICP(src, tgt, d, T0,
                                     o3r::TransformationEstimationPointToPlane(open3d_kernel(kernel_, kernel_scale_)),
                                     criteria);
            break;
          case Local::gicp:
            r = o3r::RegistrationGeneralizedICP(
                src, tgt, d, T0, o3r::TransformationEstimationForGeneralizedICP(extra_, open3d_kernel(kernel_, kernel_scale_)),
                criteria);
            break;
          case Local::color:
            r = o3r::RegistrationColoredICP(
                src, tgt, d, T0, o3r::TransformationEstimationForColoredICP(extra_, open3d_kernel(kernel_, kernel_scale_)),
                criteria);
            break;
        }
        RegistrationResult out = from_open3d(r);
        out.log = call.iterations(0);
        out.iterations = static_cast<int>(out.log.size());
        out.converged = out.iterations < max_iterations_;  // Open3D stopped on its relative criteria
        return out;
      });
    } catch (const std::exception& e) {
      return failed_result(T_guess, name_ + ": Open3D: " + e.what());
    }
  }

 private:
  std::string name_;
  Local kind_;
  RobustKernel kernel_ = RobustKernel::none;
  double max_distance_ = 0.05, relative_fitness_ = 1e-6, relative_rmse_ = 1e-6, kernel_scale_ = 0.01;
  double extra_ = 0.0;  // gicp: epsilon; color: lambda_geometric
  int max_iterations_ = 50, threads_ = 1;
  DistanceSchedule schedule_;

};

// ---- global methods -----------------------------------------------------------------------------

std::mutex& random_engine_mutex() {
  static std::mutex m;
  return m;
}

enum class Global { ransac, fgr };

class Open3dGlobal final : public Registration {
 public:
  Open3dGlobal(std::string name, Global kind, const MethodParams& params) : name_(std::move(name)), kind_(kind) {
    ParamReader reader("method '" + name_ + "'", params);
    iterations_ = kind_ == Global::ransac ? 100000 : 64;
    max_distance_ = kind_ == Global::ransac ? 0.15 : 0.025;
    reader.read("voxel_size", cloud_.voxel_size);
    reader.read("normal_radius", cloud_.normal_radius);
    reader.read_int("normal_max_nn", cloud_.normal_max_nn, 3, 1'000'000);
    reader.read("feature_radius", feature_radius_);
    reader.read_int("feature_max_nn", feature_max_nn_, 2, 1'000'000);
    reader.read("max_correspondence_distance", max_distance_);
    reader.read_int("seed", seed_, 0, 2147483647);
    reader.read_int("threads", threads_, 1, 4096);
    if (kind_ == Global::ransac) {
      reader.read_bool("mutual_filter", mutual_);
      reader.read("edge_length", edge_length_);
      reader.read_bool("distance_check", distance_check_);
      reader.read("normal_angle_deg", normal_angle_deg_);
      reader.read_int("max_iterations", iterations_, 1, 1'000'000'000);
      reader.read("confidence", confidence_);
    } else {
      reader.read("fitness_distance", fitness_distance_);
      reader.read("division_factor", division_factor_);
      reader.read_int("iterations", iterations_, 1, 1'000'000'000);
      reader.read_bool("tuple_test", tuple_test_);
      reader.read("tuple_scale", tuple_scale_);
      reader.read_int("max_tuples", max_tuples_, 1, 1'000'000'000);
    }
    reader.finish();
    if (!(cloud_.voxel_size >= 0.0)) throw Error("method '" + name_ + "': voxel_size must be >= 0");
    if (!(cloud_.normal_radius > 0.0) || !(feature_radius_ > 0.0))
      throw Error("method '" + name_ + "': normal_radius and feature_radius must be > 0");
    if (!(max_distance_ > 0.0) || !(fitness_distance_ > 0.0))
      throw Error("method '" + name_ + "': max_correspondence_distance and fitness_distance must be > 0");
    if (!(confidence_ > 0.0 && confidence_ < 1.0)) throw Error("method '" + name_ + "': confidence must be in (0, 1)");
    if (!(edge_length_ >= 0.0 && edge_length_ < 1.0)) throw Error("method '" + name_ + "': edge_length must be in [0, 1)");
    if (!(normal_angle_deg_ >= 0.0 && normal_angle_deg_ < 180.0))
      throw Error("method '" + name_ + "': normal_angle_deg must be in [0, 180)");
    if (!(division_factor_ > 1.0)) throw Error("method '" + name_ + "': division_factor must be > 1");
    if (!(tuple_scale_ > 0.0 && tuple_scale_ < 1.0)) throw Error("method '" + name_ + "': tuple_scale must be in (0, 1)");
  }

  [[nodiscard]] std::string name() const override { return name_; }
  [[nodiscard]] nlohmann::json parameters() const override {
    nlohmann::json j = {{"backend", std::string("Open3D ") + OPEN3D_VERSION},
                        {"voxel_size", cloud_.voxel_size},
                        {"normal_radius", cloud_.normal_radius},
                        {"normal_max_nn", cloud_.normal_max_nn},
                        {"feature_radius", feature_radius_},
                        {"feature_max_nn", feature_max_nn_},
                        {"max_correspondence_distance", max_distance_},
                        {"seed", seed_},
                        {"threads", threads_},
                        {"uses_initial_guess", false}};
    if (kind_ == Global::ransac) {
      j["mutual_filter"] = mutual_;
      j["edge_length"] = edge_length_;
      j["distance_check"] = distance_check_;
      j["normal_angle_deg"] = normal_angle_deg_;
      j["max_iterations"] = iterations_;
      j["confidence"] = confidence_;
    } else {
      j["fitness_distance"] = fitness_distance_;
      j["division_factor"] = division_factor_;
      j["iterations"] = iterations_;
      j["tuple_test"] = tuple_test_;
      j["tuple_scale"] = tuple_scale_;
      j["max_tuples"] = max_tuples_;
    }
    return j;
  }
  [[nodiscard]] CloudNeeds needs() const override {
    CloudNeeds n;
    n.normals = !(cloud_.voxel_size > 0.0);
    return n;
  }

  [[nodiscard]] RegistrationResult align(const Cloud& source_in, const Cloud& target_in, const Mat4d& T_guess) const override {
    try {
      // Our methods' clouds and checks (fpfh.hpp), Open3D's features.
      Cloud source, target;
      if (auto why = prepare_feature_clouds(source_in, target_in, cloud_, threads_, source, target); !why.empty())
        return failed_result(T_guess, name_ + ": " + why);
      const auto src = to_open3d(source, true, false, false);
      const auto tgt = to_open3d(target, true, false, false);
      const Call call(threads_);
      const open3d::geometry::KDTreeSearchParamHybrid search(feature_radius_, feature_max_nn_);
      const auto fs = o3r::ComputeFPFHFeature(src, search);
      const auto ft = o3r::ComputeFPFHFeature(tgt, search);
      for (const auto& [which, f] : {std::pair{"source", fs.get()}, std::pair{"target", ft.get()}}) {
        const auto described = static_cast<std::size_t>((f->data_.array() != 0.0).colwise().any().count());
        if (auto why = check_described(described, static_cast<std::size_t>(f->Num()), which, feature_radius_); !why.empty())
          return failed_result(T_guess, name_ + ": " + why);
      }
      o3r::RegistrationResult r;
      {
        const std::lock_guard<std::mutex> lock(random_engine_mutex());
        open3d::utility::random::Seed(seed_);
        std::srand(static_cast<unsigned>(seed_));
        if (kind_ == Global::ransac) {
          const o3r::CorrespondenceCheckerBasedOnEdgeLength edge(edge_length_);
          const o3r::CorrespondenceCheckerBasedOnDistance distance(max_distance_);
          const o3r::CorrespondenceCheckerBasedOnNormal normal(normal_angle_deg_ * M_PI / 180.0);
          std::vector<std::reference_wrapper<const o3r::CorrespondenceChecker>> checkers;
          if (edge_length_ > 0.0) checkers.emplace_back(edge);
          if (distance_check_) checkers.emplace_back(distance);
          if (normal_angle_deg_ > 0.0) checkers.emplace_back(normal);
          r = o3r::RegistrationRANSACBasedOnFeatureMatching(src, tgt, *fs, *ft, mutual_, max_distance_,
                                                             o3r::TransformationEstimationPointToPoint(false), 3,
                                                             checkers, o3r::RANSACConvergenceCriteria(iterations_, confidence_));
        } else {
          const o3r::FastGlobalRegistrationOption option(division_factor_, true, true, max_distance_, iterations_,
                                                         tuple_scale_, max_tuples_, tuple_test_);
          r = o3r::FastGlobalRegistrationBasedOnFeatureMatching(src, tgt, *fs, *ft, option);
        }
      }
      // Fitness and RMSE of the final pose as our methods report them: nearest neighbours within
      // the inlier bound (RANSAC: max_correspondence_distance; FGR: fitness_distance).
      const double bound = kind_ == Global::ransac ? max_distance_ : fitness_distance_;
      const o3r::RegistrationResult e = o3r::EvaluateRegistration(src, tgt, bound, r.transformation_);
      RegistrationResult out = from_open3d(e);
      out.T_target_source = r.transformation_;
      out.iterations = 1;
      out.log.push_back({1, out.rmse, out.fitness});
      return out;
    } catch (const std::exception& e) {
      return failed_result(T_guess, name_ + ": Open3D: " + e.what());
    }
  }

 private:
  std::string name_;
  Global kind_;
  FeatureCloudOptions cloud_;
  double feature_radius_ = 0.25;
  int feature_max_nn_ = 100;
  double max_distance_ = 0.15, fitness_distance_ = 0.15, edge_length_ = 0.9, normal_angle_deg_ = 0.0;
  double confidence_ = 0.999, division_factor_ = 1.4, tuple_scale_ = 0.95;
  int iterations_ = 0, max_tuples_ = 1000, seed_ = 1, threads_ = 1;
  bool mutual_ = true, distance_check_ = true, tuple_test_ = true;
};

}  // namespace

std::unique_ptr<Registration> make_open3d(const std::string& name, const MethodParams& params) {
  if (name == "open3d_icp_p2p") return std::make_unique<Open3dLocal>(name, Local::p2p, params);
  if (name == "open3d_icp_p2l") return std::make_unique<Open3dLocal>(name, Local::p2l, params);
  if (name == "open3d_gicp") return std::make_unique<Open3dLocal>(name, Local::gicp, params);
  if (name == "open3d_color_icp") return std::make_unique<Open3dLocal>(name, Local::color, params);
  if (name == "open3d_ransac") return std::make_unique<Open3dGlobal>(name, Global::ransac, params);
  if (name == "open3d_fgr") return std::make_unique<Open3dGlobal>(name, Global::fgr, params);
  return nullptr;
}

}  // namespace synthreg::reg
