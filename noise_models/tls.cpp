// Terrestrial laser scanner, RIEGL VZ-400 class (docs/sensors/lidar.md; Helios++
// data/scanners_tls.xml riegl_vz400: accuracy 0.005 m, divergence 0.3 mrad, 100/300 kHz,
// range from 1.5 m). A rotating mirror sweeps vertical lines while the head turns: beams go
// column by column (azimuth), bottom to top within a column, one pulse every 1/pulse_rate s.
#include <cmath>
#include <numbers>
#include <sstream>

#include "synthreg/error.hpp"
#include "synthreg/noise/lidar.hpp"

namespace synthreg {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

void require(bool ok, const std::string& key, double value, const char* rule) {
  if (ok) return;
  std::ostringstream s;
  s << "sensor 'tls': parameter " << key << "=" << value << " " << rule;
  throw Error(s.str());
}

}  // namespace

TerrestrialScanner::TerrestrialScanner(const KeyValues& params) {
  const std::string owner = "sensor 'tls'";
  model_.min_range = 1.5;
  model_.max_range = 350.0;  // VZ-400 at 300 kHz, bright targets (datasheet class value)
  model_.range_sigma = 0.005;
  model_.divergence_mrad = 0.3;
  model_.beam_samples = 1;  // dense: the footprint (0.3 mrad) is below the point spacing at most ranges
  model_.min_reflectivity = 0.05;
  KeyValues numeric = params;
  numeric.erase("return_mode");
  ParamReader reader(owner, numeric);
  reader.read("step_deg", step_deg_);
  reader.read("elevation_min_deg", elevation_min_deg_);
  reader.read("elevation_max_deg", elevation_max_deg_);
  reader.read("azimuth_fov_deg", azimuth_fov_deg_);
  reader.read("azimuth_start_deg", azimuth_start_deg_);
  reader.read("pulse_rate_hz", pulse_rate_hz_);
  model_.read(reader, params, owner);
  reader.finish();
  require(step_deg_ >= 0.001 && step_deg_ <= 10.0, "step_deg", step_deg_, "must be in [0.001, 10]");
  require(elevation_min_deg_ >= -90.0 && elevation_min_deg_ < elevation_max_deg_, "elevation_min_deg", elevation_min_deg_,
          "must be >= -90 and < elevation_max_deg");
  require(elevation_max_deg_ <= 90.0, "elevation_max_deg", elevation_max_deg_, "must be <= 90");
  require(azimuth_fov_deg_ > 0.0 && azimuth_fov_deg_ <= 360.0, "azimuth_fov_deg", azimuth_fov_deg_, "must be in (0, 360]");
  require(pulse_rate_hz_ > 0.0, "pulse_rate_hz", pulse_rate_hz_, "must be > 0");
  columns_ = std::max<std::size_t>(1, static_cast<std::size_t>(std::llround(azimuth_fov_deg_ / step_deg_)));
  rows_ = static_cast<std::size_t>(std::floor((elevation_max_deg_ - elevation_min_deg_) / step_deg_ + 1e-9)) + 1;
  require(rows_ <= 65535, "step_deg", step_deg_, "gives more than 65535 rows (ring is 16-bit)");
  require(double(columns_) * double(rows_) <= 2e8, "step_deg", step_deg_, "gives more than 2e8 beams per scan");
}

Beam TerrestrialScanner::beam(std::size_t index) const {
  const std::size_t column = index / rows_, row = index % rows_;
  const double el = (elevation_min_deg_ + double(row) * step_deg_) * kDeg;
  double az = std::fmod((azimuth_start_deg_ + double(column) * step_deg_) * kDeg, 2.0 * std::numbers::pi);
  if (az < 0.0) az += 2.0 * std::numbers::pi;
  Beam b;
  b.direction = Vec3d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
  b.azimuth = az;
  b.time = double(index) / pulse_rate_hz_;
  b.ring = static_cast<std::uint16_t>(row);
  return b;
}

double TerrestrialScanner::angular_spacing() const { return step_deg_ * kDeg; }

nlohmann::json TerrestrialScanner::parameters() const {
  nlohmann::json j = model_.json();
  j["kind"] = "terrestrial_scanner";
  j["step_deg"] = step_deg_;
  j["elevation_min_deg"] = elevation_min_deg_;
  j["elevation_max_deg"] = elevation_max_deg_;
  j["azimuth_fov_deg"] = azimuth_fov_deg_;
  j["azimuth_start_deg"] = azimuth_start_deg_;
  j["pulse_rate_hz"] = pulse_rate_hz_;
  j["columns"] = columns_;
  j["rows"] = rows_;
  j["beams_per_scan"] = beam_count();
  j["scan_seconds"] = double(beam_count()) / pulse_rate_hz_;
  j["frame"] = "sensor: x forward, y left, z up; azimuth counter-clockwise from +x";
  return j;
}

}  // namespace synthreg
