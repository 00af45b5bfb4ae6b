#include "synthreg/noise/gaussian.hpp"

#include "synthreg/error.hpp"
#include "synthreg/params.hpp"
#include "synthreg/rng.hpp"

namespace synthreg {

GaussianSensor::GaussianSensor(const SensorParams& params) {
  ParamReader reader("sensor 'gaussian'", params);
  reader.read("a", a_);
  reader.read("b", b_);
  reader.read("min_depth", min_depth_);
  reader.read("max_depth", max_depth_);
  reader.finish();
  if (a_ < 0 || b_ < 0) throw Error("sensor 'gaussian': a and b must be >= 0");
  if (min_depth_ < 0 || max_depth_ <= min_depth_) throw Error("sensor 'gaussian': need 0 <= min_depth < max_depth");
}

nlohmann::json GaussianSensor::parameters() const {
  return {{"a", a_}, {"b", b_}, {"min_depth", min_depth_}, {"max_depth", max_depth_},
          {"sigma", "a + b*z^2 metres, axial, independent per pixel"}};
}

Measurement GaussianSensor::measure(const Frame& exact, const SensorContext& context) const {
  const KeyedRng rng(context.seed, context.view, RngStream::kDepthNoise);
  Measurement m;
  m.depth.assign(exact.size(), 0.f);
  m.valid.assign(exact.size(), 0);
  m.color = exact.color;
  for (std::size_t i = 0; i < exact.size(); ++i) {
    const double z = exact.depth[i];
    if (!(z > 0.0) || z < min_depth_ || z > max_depth_) continue;
    const double noisy = z + sigma(z) * rng.normal(i);
    if (noisy <= 0.0) continue;
    m.depth[i] = static_cast<float>(noisy);
    m.valid[i] = 1;
  }
  return m;
}

}  // namespace synthreg
