#pragma once
// Reading `key=value` sensor parameters: every key must be known, every value must parse.
#include <set>
#include <string>

#include "synthreg/noise/sensor_model.hpp"

namespace synthreg {

class ParamReader {
 public:
  ParamReader(std::string model, const SensorParams& params) : model_(std::move(model)), params_(params) {}
  /// Overwrites `value` if `key` was given; throws synthreg::Error on a value that is not a finite number.
  void read(const std::string& key, double& value);
  /// Throws synthreg::Error naming any key that no read() asked for.
  void finish() const;

 private:
  std::string model_;
  const SensorParams& params_;
  std::set<std::string> used_;
};

}  // namespace synthreg
