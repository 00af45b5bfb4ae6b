// The exact sensor: the measurement is the ground truth.
#include "synthreg/noise/ideal.hpp"

#include "synthreg/params.hpp"

namespace synthreg {

IdealSensor::IdealSensor(const SensorParams& params) {
  ParamReader reader("sensor 'ideal'", params);
  reader.finish();
}

nlohmann::json IdealSensor::parameters() const { return nlohmann::json::object(); }

Measurement IdealSensor::measure(const Frame& exact, const SensorContext&) const {
  Measurement m;
  m.depth = exact.depth;
  m.valid.resize(exact.size());
  for (std::size_t i = 0; i < exact.size(); ++i) m.valid[i] = exact.depth[i] > 0.f ? 1 : 0;
  m.color = exact.color;
  return m;
}

}  // namespace synthreg
