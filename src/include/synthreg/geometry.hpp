#pragma once
// Poses and small geometric helpers. A pose is a 4x4 double matrix named by its frames:
// T_world_camera maps camera coordinates into world coordinates (camera-to-world).
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>

namespace synthreg {

using Vec2d = Eigen::Vector2d;
using Vec3d = Eigen::Vector3d;
using Vec3f = Eigen::Vector3f;
using Vec4f = Eigen::Vector4f;
using Mat3d = Eigen::Matrix3d;
using Mat4d = Eigen::Matrix4d;

/// Rigid transform from rotation and translation.
[[nodiscard]] Mat4d make_pose(const Mat3d& R, const Vec3d& t);

/// Inverse of a rigid transform (R^T, -R^T t), exact for orthonormal R.
[[nodiscard]] Mat4d rigid_inverse(const Mat4d& T);

/// Camera-to-world pose of a camera at `eye` looking at `target`, OpenCV axes
/// (x right, y down, z forward); `up` is the world's up direction.
[[nodiscard]] Mat4d look_at(const Vec3d& eye, const Vec3d& target, const Vec3d& up);

/// Quaternion (x, y, z, w) of the rotation part, w >= 0 (TUM convention).
[[nodiscard]] std::array<double, 4> rotation_to_quaternion_xyzw(const Mat4d& T);
[[nodiscard]] Mat3d quaternion_xyzw_to_rotation(double qx, double qy, double qz, double qw);

/// Rotation angle of R in radians, by the atan2 form (precise near 0 and pi).
[[nodiscard]] double rotation_angle(const Mat3d& R);

/// Axis-aligned bounding box.
struct Aabb {
  Vec3d lo = Vec3d::Constant(std::numeric_limits<double>::infinity());
  Vec3d hi = Vec3d::Constant(-std::numeric_limits<double>::infinity());
  void extend(const Vec3d& p) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  [[nodiscard]] bool empty() const { return !(lo.array() <= hi.array()).all(); }
  [[nodiscard]] Vec3d center() const { return 0.5 * (lo + hi); }
  [[nodiscard]] Vec3d extent() const { return hi - lo; }
};

}  // namespace synthreg
