#include "synthreg/noise/sensor_model.hpp"

#include "synthreg/error.hpp"
#include "synthreg/noise/gaussian.hpp"
#include "synthreg/noise/ideal.hpp"
#include "synthreg/noise/kinect_v1.hpp"
#include "synthreg/noise/lidar.hpp"
#include "synthreg/noise/tof.hpp"

namespace synthreg {

std::vector<std::string> sensor_model_names() { return {"ideal", "gaussian", "kinect_v1", "tof"}; }

std::unique_ptr<SensorModel> make_sensor_model(const std::string& name, const SensorParams& params) {
  if (name == "ideal") return std::make_unique<IdealSensor>(params);
  if (name == "gaussian") return std::make_unique<GaussianSensor>(params);
  if (name == "kinect_v1") return std::make_unique<KinectV1Sensor>(params);
  if (name == "tof") return std::make_unique<TofSensor>(params);
  if (is_scan_model(name))
    throw Error("sensor '" + name + "' is a scan model (LiDAR/TLS): it writes scans, not images (make_scan_model)");
  std::string known;
  for (const auto& n : sensor_model_names()) known += (known.empty() ? "" : ", ") + n;
  throw Error("unknown sensor model '" + name + "' (known: " + known + ")");
}

}  // namespace synthreg
