#pragma once
// The tools' numeric options, for their command-line parsers only (this header needs CLI11, so
// the libraries never include it): decimal numbers as synthreg/number_text.hpp reads them, and
// lower bounds with plain messages.
#include <CLI/CLI.hpp>
#include <initializer_list>
#include <string>

#include "synthreg/error.hpp"
#include "synthreg/number_text.hpp"

namespace synthreg {

/// Every option in `names` takes decimal numbers only: no C base prefixes, no minus sign on an
/// unsigned one; a bad one is a usage error naming the option.
inline void decimal_numbers(CLI::App& app, NumberKind kind, std::initializer_list<const char*> names) {
  for (const char* name : names)
    app.get_option(name)->transform(CLI::Validator(
        [kind](std::string& text) {
          try {
            text = decimal_text(text, kind);
            return std::string();
          } catch (const Error& e) {
            return std::string(e.what());
          }
        },
        "", "decimal"));
}

/// A check that the (already decimal) value is >= `bound`, or > it when `strict`.
inline CLI::Validator at_least(double bound, bool strict = false) {
  return CLI::Validator(
      [bound, strict](std::string& text) {
        const double v = std::stod(text);
        return (strict ? v > bound : v >= bound) ? std::string() : std::string("must be ") + (strict ? "> " : ">= ") + CLI::detail::to_string(bound);
      },
      "", strict ? ">" : ">=");
}

}  // namespace synthreg
