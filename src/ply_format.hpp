#pragma once
// The PLY format (Turk, "The PLY Polygon File Format", 1994; as Stanford's and Paul Bourke's
// descriptions give it): an ASCII header naming elements and their scalar or list properties,
// then a body in ASCII, binary little-endian or binary big-endian. This unit reads the header
// and walks the body value by value; what the elements mean is for its callers (scene_ply.cpp).
// Internal to synthreg_core.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace synthreg::ply {

enum class Type : std::uint8_t { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };
enum class Format : std::uint8_t { kAscii, kBinaryLittleEndian, kBinaryBigEndian };

struct Property {
  std::string name;
  Type type = Type::kFloat32;        ///< the value type (of the items, for a list)
  bool is_list = false;
  Type count_type = Type::kUint8;    ///< a list's length type
};

struct Element {
  std::string name;
  std::uint64_t count = 0;
  std::vector<Property> properties;
  /// Index of the property called `name`, or -1.
  [[nodiscard]] int find(std::string_view name) const;
};

struct Header {
  Format format = Format::kAscii;
  std::vector<Element> elements;
  std::vector<std::string> comments;
  /// Header lines that are neither comments nor PLY keywords (some exporters write a bare
  /// sentence): skipped, as assimp skipped them, and reported by the caller as a warning.
  std::vector<std::size_t> unknown_lines;
  std::size_t body_offset = 0;  ///< first byte after the end_header line
};

/// Parses the header at the start of `bytes`. Throws synthreg::Error naming `file` and the
/// header line on anything but a well-formed PLY 1.0 header of at most 64 KiB.
[[nodiscard]] Header parse_header(std::string_view bytes, const std::string& file);

/// Reads the body value by value, in the header's format. Every read checks the end of the
/// data and, for ASCII, that the token is a number of the property's type; a failure throws
/// synthreg::Error naming the file and what the caller says is being read (`where`).
class BodyReader {
 public:
  BodyReader(std::string_view body, Format format, std::string file);

  /// The next value of type `type`, as a double (exact for every PLY type).
  [[nodiscard]] double value(Type type, const char* where, std::uint64_t index);
  /// The next list length, checked to be a non-negative integer.
  [[nodiscard]] std::uint64_t count(Type type, const char* where, std::uint64_t index);
  /// Skips one element record (every property, lists included).
  void skip(const Element& element, std::uint64_t index);

 private:
  [[noreturn]] void fail(const char* where, std::uint64_t index, const std::string& why) const;
  [[nodiscard]] double binary(Type type, const char* where, std::uint64_t index);
  [[nodiscard]] double ascii(Type type, const char* where, std::uint64_t index);

  std::string_view body_;
  std::size_t at_ = 0;
  Format format_;
  std::string file_;
};

}  // namespace synthreg::ply
