#include "synthreg/registration/cloud.hpp"

#include <cmath>
#include <string>

#include "synthreg/error.hpp"

namespace synthreg::reg {

namespace {

template <class V>
void check_size(const V& attribute, std::size_t n, const char* where, const char* name) {
  if (!attribute.empty() && attribute.size() != n)
    throw Error(std::string(where) + ": " + name + " has " + std::to_string(attribute.size()) + " entries for " +
                std::to_string(n) + " points");
}

}  // namespace

void Cloud::validate(const char* where) const {
  const std::size_t n = points.size();
  check_size(normals, n, where, "normals");
  check_size(colors, n, where, "colors");
  check_size(covariances, n, where, "covariances");
  check_size(intensities, n, where, "intensities");
  check_size(pixels, n, where, "pixels");
  for (std::size_t i = 0; i < n; ++i)
    if (!points[i].allFinite()) throw Error(std::string(where) + ": point " + std::to_string(i) + " is not finite");
}

Cloud transformed(const Cloud& cloud, const Mat4d& T_target_source) {
  Cloud out = cloud;
  const Mat3d R = T_target_source.topLeftCorner<3, 3>();
  const Vec3d t = T_target_source.topRightCorner<3, 1>();
  for (Vec3d& p : out.points) p = R * p + t;
  for (Vec3d& n : out.normals) n = R * n;
  for (Mat3d& c : out.covariances) c = R * c * R.transpose();
  return out;
}

}  // namespace synthreg::reg
