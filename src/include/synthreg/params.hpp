#pragma once
// Reading `key=value` parameters of a sensor model or a registration method: every key must be
// known, every value must parse as its type (a finite number, an integer in bounds, a flag, one
// of named choices). Modelled on pbrt-v4's ParameterDictionary (GetOneFloat, GetOneInt,
// GetOneBool, unused keys reported).
#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <vector>

namespace synthreg {

using KeyValues = std::map<std::string, std::string>;

class ParamReader {
 public:
  /// `owner` names what is being configured in messages, e.g. "sensor 'tof'".
  ParamReader(std::string owner, const KeyValues& params) : owner_(std::move(owner)), params_(params) {}
  /// Overwrites `value` if `key` was given; throws synthreg::Error on a value that is not a finite number.
  void read(const std::string& key, double& value);
  /// An integer in [lo, hi] (written as a number without a fractional part: "30", "30.0", "3e1").
  /// Throws synthreg::Error naming the key, the bounds and the value otherwise.
  void read_int(const std::string& key, int& value, int lo, int hi);
  /// As read_int, for counts and seeds beyond int's range (hi at most 2^53, exact in a double).
  void read_uint64(const std::string& key, std::uint64_t& value, std::uint64_t lo, std::uint64_t hi);
  /// A flag: 0 / 1 (as numbers, so "1.0" too) or false / true; anything else throws synthreg::Error.
  void read_bool(const std::string& key, bool& value);
  /// One of `choices`; anything else throws synthreg::Error listing them.
  void read_choice(const std::string& key, std::string& value, const std::vector<std::string>& choices);
  /// Throws synthreg::Error naming any key that no read*() asked for.
  void finish() const;

 private:
  /// The finite number given for `key`, or false if it was not given.
  bool number(const std::string& key, double& value);
  std::string owner_;
  const KeyValues& params_;
  std::set<std::string> used_;
};

}  // namespace synthreg
