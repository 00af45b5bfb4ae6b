#pragma once
#include "synthreg/noise/sensor_model.hpp"

namespace synthreg {

/// Independent axial Gaussian noise on the z-depth, σ(z) = a + b·z² (metres), the quadratic
/// growth of triangulation-based sensors. Range limits invalidate pixels outside
/// [min_depth, max_depth]. Colour is exact.
class GaussianSensor final : public SensorModel {
 public:
  explicit GaussianSensor(const SensorParams& params = {});
  [[nodiscard]] std::string name() const override { return "gaussian"; }
  [[nodiscard]] nlohmann::json parameters() const override;
  [[nodiscard]] Measurement measure(const Frame& exact, const SensorContext& context) const override;
  [[nodiscard]] double sigma(double z) const { return a_ + b_ * z * z; }

 private:
  double a_ = 0.001;
  double b_ = 0.0019;
  double min_depth_ = 0.0;
  double max_depth_ = 1e9;
};

}  // namespace synthreg
