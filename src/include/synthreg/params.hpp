#pragma once
// Reading `key=value` parameters of a sensor model or a registration method: every key must be
// known, every value must parse.
#include <map>
#include <set>
#include <string>

namespace synthreg {

using KeyValues = std::map<std::string, std::string>;

class ParamReader {
 public:
  /// `owner` names what is being configured in messages, e.g. "sensor 'tof'".
  ParamReader(std::string owner, const KeyValues& params) : owner_(std::move(owner)), params_(params) {}
  /// Overwrites `value` if `key` was given; throws synthreg::Error on a value that is not a finite number.
  void read(const std::string& key, double& value);
  /// Throws synthreg::Error naming any key that no read() asked for.
  void finish() const;

 private:
  std::string owner_;
  const KeyValues& params_;
  std::set<std::string> used_;
};

}  // namespace synthreg
