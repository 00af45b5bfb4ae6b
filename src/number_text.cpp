#include "synthreg/number_text.hpp"

#include <regex>

#include "synthreg/error.hpp"

namespace synthreg {

std::string decimal_text(const std::string& text, NumberKind kind) {
  static const std::regex kUnsigned(R"(\+?[0-9]+)"), kInteger(R"([+-]?[0-9]+)"),
      kReal(R"([+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?)");
  const std::regex& form = kind == NumberKind::kUnsigned ? kUnsigned : kind == NumberKind::kInteger ? kInteger : kReal;
  if (!std::regex_match(text, form)) {
    const char* want = kind == NumberKind::kUnsigned ? "a whole number >= 0 in decimal digits"
                       : kind == NumberKind::kInteger ? "a whole number in decimal digits"
                                                      : "a decimal number (digits, an optional point and exponent)";
    throw Error("'" + text + "' is not " + want);
  }
  std::size_t sign = text[0] == '+' || text[0] == '-' ? 1 : 0;
  std::size_t first = sign;
  while (first + 1 < text.size() && text[first] == '0' && text[first + 1] >= '0' && text[first + 1] <= '9') ++first;
  std::string out = sign && text[0] == '-' ? "-" : "";
  out += text.substr(first);
  return out;
}

}  // namespace synthreg
