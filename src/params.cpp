#include "synthreg/params.hpp"

#include <charconv>
#include <cmath>

#include "synthreg/error.hpp"

namespace synthreg {

void ParamReader::read(const std::string& key, double& value) {
  used_.insert(key);
  const auto it = params_.find(key);
  if (it == params_.end()) return;
  const std::string& text = it->second;
  double parsed = 0.0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), parsed);
  if (ec != std::errc() || end != text.data() + text.size() || !std::isfinite(parsed))
    throw Error(owner_ + ": parameter " + key + "=" + text + " is not a finite number");
  value = parsed;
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
