#pragma once
// The registration methods, each declared once (registration/method_table.cpp): its name, how it
// is made, its kind, what its clouds must carry beyond CloudNeeds, and what it can do. The
// registry (make_registration, registration_names), regrun, --list-methods, the composite and
// the fixture library read this table; none of them tests a method's name.
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "synthreg/registration/registration.hpp"

namespace synthreg::reg {

enum class MethodKind {
  local,      ///< refines T_guess (ICP family, IKCP)
  global,     ///< ignores T_guess, finds the pose from the geometry alone (ransac, fgr)
  composite,  ///< GLOBAL+LOCAL: a global method, then a local one from its estimate
};

/// Makes a method by its (table or family) name from key=value overrides of its preset.
using MethodFactory = std::function<std::unique_ptr<Registration>(const std::string& name, const MethodParams& params)>;

struct MethodInfo {
  std::string name;
  MethodKind kind = MethodKind::local;
  MethodFactory factory;
  /// Voxel downsampling keeps one measured sample per voxel (voxel_select) instead of the voxel
  /// mean, so each point keeps its sensor covariance (cloud_from_view.hpp; IKCP).
  bool sensor_samples = false;
  bool refines_depth = false;  ///< regrun --refine-depth can run it (Algorithm 4: IKCP)
  /// Has the coarse-to-fine correspondence-distance schedule (coarse_correspondence_distance,
  /// distance_factor_per_stage; docs/registration.md), which a composite starts at its global
  /// stage's inlier distance.
  bool schedule = false;
  bool built = true;  ///< false: a peer whose backend was not built (every problem fails, saying why)
};

/// Every named method, built or not, in --list-methods order.
[[nodiscard]] const std::vector<MethodInfo>& method_table();

/// The method called `name`: a table entry, an IKCP family name (ikcp, ikcp_k<K>: the ikcp_k10
/// entry under that name) or a composite GLOBAL+LOCAL (kind composite; sensor samples as its
/// local stage; its factory builds both stages from their entries). nullopt for an unknown
/// name; throws synthreg::Error for a composite whose stages are not a global and a local method.
[[nodiscard]] std::optional<MethodInfo> find_method(const std::string& name);

/// As find_method, but an unknown name throws synthreg::Error listing the known ones.
[[nodiscard]] MethodInfo method_info(const std::string& name);

/// Whether `name` is a global method (ransac, fgr, open3d_ransac, open3d_fgr).
[[nodiscard]] bool is_global_method(const std::string& name);

}  // namespace synthreg::reg
