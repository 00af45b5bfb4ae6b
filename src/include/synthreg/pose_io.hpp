#pragma once
// Trajectory files. Every pose here is camera-to-world (T_world_camera).
#include <filesystem>
#include <string>
#include <vector>

#include "synthreg/geometry.hpp"

namespace synthreg {

struct StampedPose {
  double stamp = 0.0;  ///< TUM timestamp; we write the view index
  Mat4d T_world_camera = Mat4d::Identity();
};

/// TUM RGB-D: "timestamp tx ty tz qx qy qz qw" per line, '#' comments.
/// `what` names the trajectory in the header comment ("ground truth trajectory", "estimated …").
void write_tum(const std::filesystem::path& path, const std::vector<StampedPose>& poses, const std::string& what = "ground truth trajectory");
[[nodiscard]] std::vector<StampedPose> read_tum(const std::filesystem::path& path);

/// Redwood / Open3D .log: a line "i i i+1" then four rows of the 4x4 matrix, per pose.
void write_log(const std::filesystem::path& path, const std::vector<Mat4d>& poses);
[[nodiscard]] std::vector<Mat4d> read_log(const std::filesystem::path& path);

/// Formats a double so it reads back to the same value (17 significant digits).
[[nodiscard]] std::string exact_number(double value);

}  // namespace synthreg
