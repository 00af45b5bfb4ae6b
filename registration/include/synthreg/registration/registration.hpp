#pragma once
// One interface for every pairwise registration method. A method aligns a source cloud onto a
// target cloud starting from a guess and returns the full source→target estimate with a log
// of every iteration. Methods are pure: the same inputs give the same result at any thread
// count (parallel reductions sum per-chunk partials in a fixed order).
#include <cstdint>
#include <map>
#include <memory>
#include <ostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "synthreg/geometry.hpp"
#include "synthreg/params.hpp"
#include "synthreg/registration/cloud.hpp"

namespace synthreg::reg {

enum class RobustKernel { none, huber, tukey };

/// Options every local method shares. Defaults documented in docs/registration.md.
struct RegistrationOptions {
  double max_correspondence_distance = 0.05;  ///< m; pairs farther apart are not used
  int max_iterations = 50;
  double translation_tolerance = 1e-6;        ///< m; stop when the increment is smaller ...
  double rotation_tolerance = 1e-6;           ///< rad; ... in both translation and rotation
  RobustKernel kernel = RobustKernel::none;
  double kernel_scale = 0.01;                 ///< m; Huber / Tukey width
  int threads = 0;                            ///< 0 = all available
};

struct IterationLog {
  int iteration = 0;
  double rmse = 0.0;     ///< over inlier correspondences, m
  double fitness = 0.0;  ///< inliers / source points
};

/// How an alignment ended. Text ("ok", "failed") only where results are written: regrun's
/// estimates.csv, multiview's per-view status (status_name).
enum class Status { ok, failed };
[[nodiscard]] inline const char* status_name(Status s) { return s == Status::ok ? "ok" : "failed"; }
inline std::ostream& operator<<(std::ostream& os, Status s) { return os << status_name(s); }  // test and log messages

struct RegistrationResult {
  Mat4d T_target_source = Mat4d::Identity();
  bool converged = false;
  int iterations = 0;
  double rmse = 0.0;
  double fitness = 0.0;
  std::vector<IterationLog> log;
  Status status = Status::ok;  ///< failed: with `reason`
  std::string reason;
};

/// What a method needs its input clouds to carry. regrun prepares the clouds accordingly
/// (downsampling, normals, covariances) before calling align().
struct CloudNeeds {
  bool normals = false;
  bool colors = false;
  bool covariances = false;
  double voxel_size = 0.0;  ///< m; 0 = no downsampling
};

class Registration {
 public:
  virtual ~Registration() = default;
  [[nodiscard]] virtual std::string name() const = 0;
  /// Every parameter with its value, as written to method.json.
  [[nodiscard]] virtual nlohmann::json parameters() const = 0;
  [[nodiscard]] virtual CloudNeeds needs() const = 0;
  /// Aligns source onto target from `T_guess` (source → target). Degenerate input (too few
  /// points, a collinear cloud, missing attributes) gives Status::failed with the reason,
  /// never an exception or a crash.
  [[nodiscard]] virtual RegistrationResult align(const Cloud& source, const Cloud& target,
                                                 const Mat4d& T_guess) const = 0;
};

using MethodParams = KeyValues;

/// Creates a method by name (icp_p2p, icp_p2l, gicp, color_icp, color6d_icp, color6d_gicp,
/// multiscale_icp, ikcp_k1, ikcp_k5, ikcp_k10, ...) with key=value overrides of its preset.
/// Throws synthreg::Error for an unknown name, an unknown key or a bad value.
[[nodiscard]] std::unique_ptr<Registration> make_registration(const std::string& name, const MethodParams& params = {});
[[nodiscard]] std::vector<std::string> registration_names();

}  // namespace synthreg::reg
