#include "synthreg/camera.hpp"

#include <algorithm>
#include <cmath>
#include <mutex>

#include <tbb/parallel_for.h>

#include "synthreg/error.hpp"

namespace synthreg {

void PinholeIntrinsics::validate(const std::string& where) const {
  if (width <= 0 || height <= 0 || width > 16384 || height > 16384)
    throw Error(where + ": image size " + std::to_string(width) + "x" + std::to_string(height) +
                " must be between 1 and 16384");
  for (const auto& [name, value] : {std::pair{"fx", fx}, {"fy", fy}, {"cx", cx}, {"cy", cy}})
    if (!std::isfinite(value)) throw Error(where + ": " + name + " is not finite");
  if (fx <= 0 || fy <= 0) throw Error(where + ": focal lengths must be positive");
  if (distortion.is_none()) return;
  // The border holds the image's largest distorted radii (the normalised distorted point is
  // affine in the pixel): where the model inverts there with a positive Jacobian, within the
  // radius where it folds, every pixel inside has its own ray.
  const auto check = [&](int u, int v) {
    const Vec3d ray = ray_z1(u, v);
    if (!ray.allFinite() || !(distortion.jacobian_determinant({ray.x(), ray.y()}) > 0.0))
      throw Error(where + ": distortion " + distortion.name() + ": the lens model folds at pixel (" + std::to_string(u) + ", " +
                  std::to_string(v) + ") of the " + std::to_string(width) + "x" + std::to_string(height) +
                  " image (no unique ray through it): the coefficients do not describe a lens for this image");
  };
  for (int u = 0; u < width; ++u) {
    check(u, 0);
    check(u, height - 1);
  }
  for (int v = 0; v < height; ++v) {
    check(0, v);
    check(width - 1, v);
  }
}

PixelRays::PixelRays(const PinholeIntrinsics& k) : k_(k) {
  if (k.distortion.is_none()) return;
  xy_.resize(k.pixel_count());
  tbb::parallel_for(0, k.height, [&](int v) {
    for (int u = 0; u < k.width; ++u) {
      const Vec3d ray = k.ray_z1(u, v);
      xy_[static_cast<std::size_t>(v) * static_cast<std::size_t>(k.width) + static_cast<std::size_t>(u)] = ray.head<2>();
    }
  });
}

std::shared_ptr<const PixelRays> pixel_rays(const PinholeIntrinsics& k) {
  static std::mutex mutex;
  static std::vector<std::shared_ptr<const PixelRays>> recent;  // most recent last
  constexpr std::size_t kKept = 4;
  {
    const std::lock_guard lock(mutex);
    for (const auto& r : recent)
      if (r->intrinsics() == k) return r;
  }
  auto made = std::make_shared<const PixelRays>(k);  // outside the lock: two threads may both build one
  const std::lock_guard lock(mutex);
  recent.push_back(made);
  if (recent.size() > kKept) recent.erase(recent.begin());
  return made;
}

bool depth_sees(const PinholeIntrinsics& k, const std::vector<float>& depth, const Vec3d& p) {
  if (!(p.z() > 0.0)) return false;
  const Vec2d uv = k.project(p);
  const double u = std::floor(uv.x() + 0.5), v = std::floor(uv.y() + 0.5);
  if (!(u >= 0 && v >= 0 && u < k.width && v < k.height)) return false;  // also rejects NaN
  const float z = depth[static_cast<std::size_t>(v) * static_cast<std::size_t>(k.width) + static_cast<std::size_t>(u)];
  if (!(z > 0.f)) return false;
  return std::abs(p.z() - static_cast<double>(z)) <= std::max(0.01, 0.01 * p.z());
}

const std::vector<CameraPreset>& camera_presets() {
  // Nominal factory values; centred principal points follow the (W-1)/2 pixel-centre rule.
  static const std::vector<CameraPreset> presets = {
      {"kinect_v1", "Microsoft Kinect v1 / PrimeSense, 640x480, TUM RGB-D default intrinsics",
       {640, 480, 525.0, 525.0, 319.5, 239.5}},
      {"kinect_v2", "Microsoft Kinect v2 ToF depth camera, 512x424, ~70.6 x 60 deg FOV",
       {512, 424, 365.0, 365.0, 255.5, 211.5}},
      {"realsense_d435", "Intel RealSense D435 depth, 1280x720, ~87 x 58 deg FOV",
       {1280, 720, 640.0, 640.0, 639.5, 359.5}},
      {"realsense_d435_vga", "Intel RealSense D435 depth at 640x480",
       {640, 480, 383.0, 383.0, 319.5, 239.5}},
      {"azure_kinect_nfov", "Azure Kinect depth, NFOV unbinned 640x576",
       {640, 576, 504.0, 504.0, 319.5, 287.5}},
      {"primesense_qvga", "PrimeSense / Kinect v1 at 320x240",
       {320, 240, 262.5, 262.5, 159.5, 119.5}},
      // The TUM RGB-D benchmark's calibrations of its Kinect v1 colour cameras (Sturm et al.,
      // IROS 2012; the benchmark's "File Formats", intrinsic calibration table): OpenCV's
      // Brown–Conrady coefficients d0..d4 = k1, k2, p1, p2, k3 (its freiburg3 row has none).
      {"tum_fr1_rgb", "TUM RGB-D freiburg1 Kinect v1 colour camera, 640x480, Brown-Conrady distortion",
       {640, 480, 517.3, 516.5, 318.6, 255.3,
        LensDistortion::brown_conrady({0.2624, -0.9531, -0.0054, 0.0026, 1.1633}, "camera preset tum_fr1_rgb")}},
      {"tum_fr2_rgb", "TUM RGB-D freiburg2 Kinect v1 colour camera, 640x480, Brown-Conrady distortion",
       {640, 480, 520.9, 521.0, 325.1, 249.7,
        LensDistortion::brown_conrady({0.2312, -0.7849, -0.0033, -0.0001, 0.9172}, "camera preset tum_fr2_rgb")}},
  };
  return presets;
}

PinholeIntrinsics camera_preset(const std::string& name) {
  std::string known;
  for (const CameraPreset& p : camera_presets()) {
    if (p.name == name) return p.intrinsics;
    known += (known.empty() ? "" : ", ") + p.name;
  }
  throw Error("unknown camera preset '" + name + "' (known: " + known + ")");
}

}  // namespace synthreg
