#pragma once
// Clouds from a dataset's files: a view's measured depth back-projected with the intrinsics
// (docs/dataset_format.md: pixel (u, v) has the ray ((u − cx)/fx, (v − cy)/fy, 1)), its colour made linear,
// and a per-point anisotropic sensor covariance (docs/ikcp.md "Measurement model"):
//   C = σ_r² r rᵀ + σ_l² (I − r rᵀ),  r the unit ray,
// where σ_r = σ_a(z, θ)·|ray_z1| is the z-depth noise σ_a of the dataset's sensor model carried
// along the ray (a depth error δz moves the point by δz·ray_z1), and σ_l = z·σ_px/f.
#include <cstdint>
#include <filesystem>
#include <vector>

#include "synthreg/camera.hpp"
#include "synthreg/dataset.hpp"
#include "synthreg/registration/cloud.hpp"
#include "synthreg/registration/preprocess.hpp"
#include "synthreg/registration/registration.hpp"
#include "synthreg/sensor_noise.hpp"

namespace synthreg::reg {

/// Incidence angles above this are clamped for the covariance only (σ_a diverges at π/2).
inline constexpr double kMaxCovarianceIncidence = 1.4;  // rad, ≈ 80°

/// The sensor covariance of a point on the un-normalised ray `ray_z1` (z = 1), given its z-depth
/// noise σ_a (m) and lateral noise σ_l (m).
[[nodiscard]] Mat3d sensor_covariance(const Vec3d& ray_z1, double sigma_axial, double sigma_lateral);

/// Incidence angle at pixel i of a depth image from the normal of its back-projected
/// neighbours (central differences, one-sided at holes and borders); 0 when no neighbour pair
/// exists. Radians in [0, π/2].
[[nodiscard]] double incidence_angle(const std::vector<float>& depth, const PinholeIntrinsics& k, int u, int v);
/// The same with the camera's rays computed once (pixel_rays), for loops over every pixel.
[[nodiscard]] double incidence_angle(const std::vector<float>& depth, const PixelRays& rays, int u, int v);

/// Points (camera frame) of every valid pixel (finite depth > 0) in raster order with their pixel
/// indices, linear colours if `srgb` is non-empty (3 channels, interleaved), and sensor
/// covariances from `noise`. Throws synthreg::Error if a buffer's size does not match `k`.
[[nodiscard]] Cloud cloud_from_depth(const std::vector<float>& depth, const std::vector<std::uint8_t>& srgb,
                                     const PinholeIntrinsics& k, const DepthNoise& noise);

/// The sensor noise of a dataset (its manifest's sensor block and depth scale).
[[nodiscard]] DepthNoise dataset_depth_noise(const Dataset& dataset);

/// cloud_from_depth of a dataset view's measured depth and colour; for a scan dataset's view
/// (Dataset::is_scan) cloud_from_scan instead.
[[nodiscard]] Cloud cloud_from_view(const Dataset& dataset, std::size_t view);

/// A LiDAR / TLS view (scan/NNNNNN.ply, docs/dataset_format.md "Scans"): the measured points in
/// the sensor frame, their intensities, and a sensor covariance per point, σ_r² along the beam
/// (σ_r = the view's sensor `range_sigma`) and (r·div/2)² across it (the footprint radius of the
/// `divergence_mrad` beam at range r). No colours, no pixels.
[[nodiscard]] Cloud cloud_from_scan(const Dataset& dataset, std::size_t view);

/// A PLY's points, normals (if any) and colours (if any, made linear). No covariances, no pixels.
[[nodiscard]] Cloud cloud_from_ply(const std::filesystem::path& path);

}  // namespace synthreg::reg

namespace synthreg::reg {

/// Voxel downsampling that keeps real samples: of the points in each voxel of side `voxel`
/// (m), the one nearest the voxel's centroid survives with all its attributes (sensor
/// covariance, pixel index, colour, normal), so the output is a subset of the input and depth
/// refinement can still write back. Output in input order. `voxel` <= 0 returns the input.
[[nodiscard]] Cloud voxel_select(const Cloud& cloud, double voxel);

}  // namespace synthreg::reg

namespace synthreg::reg {

/// Preprocessing regrun applies to every view before a method's own needs (docs/regrun.md
/// "Preprocessing"), in this order: range crop, noise filter (Barnwal et al.'s CloudCompare filter),
/// statistical outlier removal, voxel downsampling. Zero / false = that step is off.
struct ViewPreprocess {
  double max_range = 0.0;              ///< m; drop points farther than this from the sensor origin
  bool noise_filter = false;
  NoiseFilterOptions noise;            ///< radius / k / relative / error / remove_isolated
  int sor_neighbors = 0;               ///< statistical_outlier_removal nb_neighbors (0 = off)
  double sor_std_ratio = 2.0;
  double voxel_size = 0.0;             ///< m; overrides the method's needs().voxel_size when > 0
  [[nodiscard]] nlohmann::json to_json() const;
};

/// Moves the `preprocess.*` keys out of a method's --param map into a ViewPreprocess:
/// preprocess.max_range, preprocess.noise_filter (0/1), preprocess.noise_radius, preprocess.noise_k,
/// preprocess.noise_error, preprocess.noise_relative (0/1), preprocess.noise_remove_isolated (0/1),
/// preprocess.sor_neighbors, preprocess.sor_std_ratio, preprocess.voxel_size. Setting any
/// noise_* key turns the noise filter on. Throws synthreg::Error for an unknown preprocess key or bad value.
[[nodiscard]] ViewPreprocess take_view_preprocess(const std::string& method, MethodParams& params);

/// A view's camera-frame cloud prepared for a method's needs with the shared preprocessing
/// (preprocess.hpp): voxel downsampling (voxel_select when `keep_samples` — IKCP, whose sensor
/// covariances and pixel indices must survive — else voxel_downsample), kNN-PCA normals oriented
/// toward the camera (k = 20), and, if asked, GICP local-surface covariances (k = 20) replacing
/// the sensor covariances. Colours are dropped unless asked for.
[[nodiscard]] Cloud prepare_view_cloud(const Cloud& cloud, const CloudNeeds& needs, bool keep_samples);
/// The same after `pre` (range crop, noise filter, SOR; its voxel_size replaces needs.voxel_size when > 0).
[[nodiscard]] Cloud prepare_view_cloud(const Cloud& cloud, const CloudNeeds& needs, bool keep_samples,
                                       const ViewPreprocess& pre);

}  // namespace synthreg::reg
