#include "synthreg/params.hpp"

#include <charconv>
#include <cmath>

#include "synthreg/error.hpp"

namespace synthreg {

namespace {

/// `x` as the shortest text that reads back to it ("2.5", "30", "1e+20").
std::string number_text(double x) {
  char buffer[64];
  const auto [end, ec] = std::to_chars(buffer, buffer + sizeof buffer, x);
  return ec == std::errc() ? std::string(buffer, end) : std::string("?");
}

}  // namespace

bool ParamReader::number(const std::string& key, double& value) {
  used_.insert(key);
  const auto it = params_.find(key);
  if (it == params_.end()) return false;
  const std::string& text = it->second;
  double parsed = 0.0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), parsed);
  if (ec != std::errc() || end != text.data() + text.size() || !std::isfinite(parsed))
    throw Error(owner_ + ": parameter " + key + "=" + text + " is not a finite number");
  value = parsed;
  return true;
}

void ParamReader::read(const std::string& key, double& value) { number(key, value); }

void ParamReader::read_int(const std::string& key, int& value, int lo, int hi) {
  double x = 0.0;
  if (!number(key, x)) return;
  if (x != std::floor(x) || x < lo || x > hi)
    throw Error(owner_ + ": parameter " + key + " must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                "], got " + number_text(x));
  value = static_cast<int>(x);
}

void ParamReader::read_uint64(const std::string& key, std::uint64_t& value, std::uint64_t lo, std::uint64_t hi) {
  double x = 0.0;
  if (!number(key, x)) return;
  if (x != std::floor(x) || x < static_cast<double>(lo) || x > static_cast<double>(hi))
    throw Error(owner_ + ": parameter " + key + " must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                "], got " + number_text(x));
  value = static_cast<std::uint64_t>(x);
}

void ParamReader::read_bool(const std::string& key, bool& value) {
  used_.insert(key);
  const auto it = params_.find(key);
  if (it == params_.end()) return;
  const std::string& text = it->second;
  if (text == "true" || text == "false") {
    value = text == "true";
    return;
  }
  double x = 0.0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), x);
  if (ec != std::errc() || end != text.data() + text.size() || (x != 0.0 && x != 1.0))
    throw Error(owner_ + ": parameter " + key + " is a flag (0 or 1), got " + text);
  value = x == 1.0;
}

void ParamReader::read_choice(const std::string& key, std::string& value, const std::vector<std::string>& choices) {
  used_.insert(key);
  const auto it = params_.find(key);
  if (it == params_.end()) return;
  std::string known;
  for (const std::string& c : choices) {
    if (c == it->second) {
      value = c;
      return;
    }
    known += (known.empty() ? "" : ", ") + c;
  }
  throw Error(owner_ + ": parameter " + key + "=" + it->second + " is not one of " + known);
}

void ParamReader::finish() const {
  for (const auto& [key, value] : params_)
    if (!used_.count(key)) {
      std::string known;
      for (const auto& k : used_) known += (known.empty() ? "" : ", ") + k;
      throw Error(owner_ + ": unknown parameter '" + key + "' (known: " + (known.empty() ? "none" : known) + ")");
    }
}

}  // namespace synthreg
