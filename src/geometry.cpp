#include "synthreg/geometry.hpp"

#include <cmath>

#include "synthreg/error.hpp"

namespace synthreg {

Mat4d make_pose(const Mat3d& R, const Vec3d& t) {
  Mat4d T = Mat4d::Identity();
  T.topLeftCorner<3, 3>() = R;
  T.topRightCorner<3, 1>() = t;
  return T;
}

Mat4d rigid_inverse(const Mat4d& T) {
  const Mat3d Rt = T.topLeftCorner<3, 3>().transpose();
  return make_pose(Rt, -Rt * T.topRightCorner<3, 1>());
}

Mat4d look_at(const Vec3d& eye, const Vec3d& target, const Vec3d& up) {
  const Vec3d z = (target - eye).normalized();
  Vec3d x = z.cross(up);  // OpenCV: x right = forward × up (up is -y)
  if (x.norm() < 1e-9) x = z.cross(std::abs(z.x()) < 0.9 ? Vec3d::UnitX() : Vec3d::UnitY());
  x.normalize();
  const Vec3d y = z.cross(x);
  Mat3d R;
  R.col(0) = x;
  R.col(1) = y;
  R.col(2) = z;
  return make_pose(R, eye);
}

std::array<double, 4> rotation_to_quaternion_xyzw(const Mat4d& T) {
  Eigen::Quaterniond q(Mat3d(T.topLeftCorner<3, 3>()));
  q.normalize();
  if (q.w() < 0) q.coeffs() *= -1.0;
  return {q.x(), q.y(), q.z(), q.w()};
}

Mat3d quaternion_xyzw_to_rotation(double qx, double qy, double qz, double qw) {
  Eigen::Quaterniond q(qw, qx, qy, qz);
  const double n = q.norm();
  if (!(n > 1e-12) || !std::isfinite(n)) throw Error("quaternion has zero or non-finite norm");
  q.coeffs() /= n;
  return q.toRotationMatrix();
}

double rotation_angle(const Mat3d& R) {
  // atan2(|axis·sinθ|·2, trace-1) is accurate everywhere, unlike acos((trace-1)/2) near 0.
  const Vec3d v(R(2, 1) - R(1, 2), R(0, 2) - R(2, 0), R(1, 0) - R(0, 1));
  return std::atan2(v.norm(), R.trace() - 1.0);
}

}  // namespace synthreg
