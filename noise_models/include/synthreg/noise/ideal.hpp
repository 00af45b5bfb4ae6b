#pragma once
#include "synthreg/noise/sensor_model.hpp"

namespace synthreg {

/// Exact depth and colour; every pixel with a surface is valid. Takes no parameters.
class IdealSensor final : public SensorModel {
 public:
  explicit IdealSensor(const SensorParams& params = {});
  [[nodiscard]] std::string name() const override { return "ideal"; }
  [[nodiscard]] nlohmann::json parameters() const override;
  [[nodiscard]] Measurement measure(const Frame& exact, const SensorContext& context) const override;
};

}  // namespace synthreg
