#pragma once
// Numbers as the command lines take them: decimal only. "010" is ten (not C's octal eight),
// "0x10", "1e", "inf", "nan" and "" are not numbers; an unsigned option refuses a minus sign
// (so that "-1" never wraps to 18446744073709551615). The tools' option parsers run every numeric
// option through `decimal_text` before converting it (README.md, synthreg/cli_numbers.hpp).
#include <string>

namespace synthreg {

enum class NumberKind { kUnsigned, kInteger, kReal };

/// `text` with leading zeros of its integer part removed ("007" -> "7", "-0.50" -> "-0.50"),
/// ready for a converter that would read a leading 0 as octal; throws synthreg::Error saying
/// what a number of this kind looks like when `text` is not one.
[[nodiscard]] std::string decimal_text(const std::string& text, NumberKind kind);

}  // namespace synthreg
