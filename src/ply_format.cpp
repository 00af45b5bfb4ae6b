#include "ply_format.hpp"

#include <array>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>

#include "synthreg/error.hpp"

namespace synthreg::ply {

namespace {

constexpr std::size_t kMaxHeaderBytes = std::size_t{1} << 16;

struct TypeInfo {
  const char* names[2];
  std::size_t size;
  double lo, hi;  ///< the range of an integer type; ±inf for floats
  bool integer;
};

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr std::array<TypeInfo, 8> kTypes = {{
    {{"char", "int8"}, 1, -128.0, 127.0, true},
    {{"uchar", "uint8"}, 1, 0.0, 255.0, true},
    {{"short", "int16"}, 2, -32768.0, 32767.0, true},
    {{"ushort", "uint16"}, 2, 0.0, 65535.0, true},
    {{"int", "int32"}, 4, -2147483648.0, 2147483647.0, true},
    {{"uint", "uint32"}, 4, 0.0, 4294967295.0, true},
    {{"float", "float32"}, 4, -kInf, kInf, false},
    {{"double", "float64"}, 8, -kInf, kInf, false},
}};

const TypeInfo& info(Type t) { return kTypes[static_cast<std::size_t>(t)]; }

bool parse_type(std::string_view word, Type& out) {
  for (std::size_t i = 0; i < kTypes.size(); ++i)
    if (word == kTypes[i].names[0] || word == kTypes[i].names[1]) {
      out = static_cast<Type>(i);
      return true;
    }
  return false;
}

std::vector<std::string_view> words_of(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    const std::size_t start = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
    if (i > start) out.push_back(line.substr(start, i - start));
  }
  return out;
}

bool parse_count(std::string_view word, std::uint64_t& out) {
  const auto [end, ec] = std::from_chars(word.data(), word.data() + word.size(), out);
  return ec == std::errc() && end == word.data() + word.size();
}

/// One header line (without its end of line): element, property or format; false if malformed.
bool parse_line(const std::vector<std::string_view>& w, Header& h, bool& have_format) {
  if (w[0] == "format") {
    if (w.size() != 3 || w[2] != "1.0" || have_format) return false;
    if (w[1] == "ascii") h.format = Format::kAscii;
    else if (w[1] == "binary_little_endian") h.format = Format::kBinaryLittleEndian;
    else if (w[1] == "binary_big_endian") h.format = Format::kBinaryBigEndian;
    else return false;
    have_format = true;
    return true;
  }
  if (w[0] == "element") {
    Element e;
    if (w.size() != 3 || !parse_count(w[2], e.count)) return false;
    e.name = std::string(w[1]);
    h.elements.push_back(std::move(e));
    return true;
  }
  if (w[0] == "property") {
    if (h.elements.empty()) return false;
    Property p;
    if (w.size() == 3 && parse_type(w[1], p.type)) {
      p.name = std::string(w[2]);
    } else if (w.size() == 5 && w[1] == "list" && parse_type(w[2], p.count_type) && parse_type(w[3], p.type) &&
               info(p.count_type).integer) {
      p.is_list = true;
      p.name = std::string(w[4]);
    } else {
      return false;
    }
    h.elements.back().properties.push_back(std::move(p));
    return true;
  }
  return false;
}

}  // namespace

int Element::find(std::string_view wanted) const {
  for (std::size_t i = 0; i < properties.size(); ++i)
    if (properties[i].name == wanted) return static_cast<int>(i);
  return -1;
}

Header parse_header(std::string_view bytes, const std::string& file) {
  Header h;
  bool have_format = false;
  std::size_t at = 0;
  for (std::size_t number = 1; at < bytes.size() && at < kMaxHeaderBytes; ++number) {
    std::size_t end = bytes.find('\n', at);
    if (end == std::string_view::npos) break;
    std::string_view line = bytes.substr(at, end - at);
    at = end + 1;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    const std::string element = "PLY header line " + std::to_string(number);
    if (number == 1) {
      if (line != "ply") throw file_error(file, element, "is not 'ply' (not a PLY file)");
      continue;
    }
    const std::vector<std::string_view> w = words_of(line);
    if (w.empty()) throw file_error(file, element, "is empty");
    if (w[0] == "comment" || w[0] == "obj_info") {
      if (w[0] == "comment") h.comments.emplace_back(line.substr(std::min(line.size(), line.find("comment") + 8)));
      continue;
    }
    if (w[0] == "end_header") {
      if (w.size() != 1) throw file_error(file, element, "has words after end_header");
      if (!have_format) throw file_error(file, "PLY header", "has no 'format' line");
      h.body_offset = at;
      return h;
    }
    if (number == 2 && w[0] != "format") throw file_error(file, element, "is not a 'format' line");
    if (w[0] != "format" && w[0] != "element" && w[0] != "property") {
      h.unknown_lines.push_back(number);
      continue;
    }
    if (!parse_line(w, h, have_format)) throw file_error(file, element, "is not a valid PLY header line");
  }
  throw file_error(file, "PLY header", "no 'end_header' line in the first 64 KiB (truncated or not PLY)");
}

BodyReader::BodyReader(std::string_view body, Format format, std::string file)
    : body_(body), format_(format), file_(std::move(file)) {}

void BodyReader::fail(const char* where, std::uint64_t index, const std::string& why) const {
  throw file_error(file_, std::string(where) + " " + std::to_string(index), why);
}

double BodyReader::binary(Type type, const char* where, std::uint64_t index) {
  const std::size_t size = info(type).size;
  if (body_.size() - at_ < size) fail(where, index, "the file ends early (truncated)");
  std::array<unsigned char, 8> b{};
  std::memcpy(b.data(), body_.data() + at_, size);
  at_ += size;
  const bool swap = (format_ == Format::kBinaryBigEndian) == (std::endian::native == std::endian::little);
  if (swap)
    for (std::size_t i = 0; i < size / 2; ++i) std::swap(b[i], b[size - 1 - i]);
  auto as = [&b]<class T>(T) {
    T v;
    std::memcpy(&v, b.data(), sizeof(T));
    return static_cast<double>(v);
  };
  switch (type) {
    case Type::kInt8: return as(std::int8_t{});
    case Type::kUint8: return as(std::uint8_t{});
    case Type::kInt16: return as(std::int16_t{});
    case Type::kUint16: return as(std::uint16_t{});
    case Type::kInt32: return as(std::int32_t{});
    case Type::kUint32: return as(std::uint32_t{});
    case Type::kFloat32: return as(float{});
    case Type::kFloat64: return as(double{});
  }
  return 0.0;
}

double BodyReader::ascii(Type type, const char* where, std::uint64_t index) {
  while (at_ < body_.size() && (body_[at_] == ' ' || body_[at_] == '\t' || body_[at_] == '\n' || body_[at_] == '\r')) ++at_;
  if (at_ == body_.size()) fail(where, index, "the file ends early (truncated)");
  double v = 0.0;
  const char* first = body_.data() + at_;
  const auto [end, ec] = std::from_chars(first, body_.data() + body_.size(), v);
  const std::size_t length = static_cast<std::size_t>(end - first);
  const bool separated = at_ + length == body_.size() || std::strchr(" \t\r\n", body_[at_ + length]) != nullptr;
  if (ec != std::errc() || length == 0 || !separated) fail(where, index, "a value is not a number");
  at_ += length;
  const TypeInfo& t = info(type);
  if (t.integer && (v != std::floor(v) || v < t.lo || v > t.hi))
    fail(where, index, "a value is not an integer of the property's type");
  if (!t.integer && type == Type::kFloat32 && std::isfinite(v)) v = static_cast<double>(static_cast<float>(v));
  return v;
}

double BodyReader::value(Type type, const char* where, std::uint64_t index) {
  return format_ == Format::kAscii ? ascii(type, where, index) : binary(type, where, index);
}

std::uint64_t BodyReader::count(Type type, const char* where, std::uint64_t index) {
  const double c = value(type, where, index);
  if (!(c >= 0)) fail(where, index, "a list length is negative");
  return static_cast<std::uint64_t>(c);
}

void BodyReader::skip(const Element& element, std::uint64_t index) {
  for (const Property& p : element.properties) {
    const std::uint64_t n = p.is_list ? count(p.count_type, element.name.c_str(), index) : 1;
    if (format_ != Format::kAscii) {
      const std::size_t size = info(p.type).size;
      if (n > (body_.size() - at_) / size) fail(element.name.c_str(), index, "the file ends early (truncated)");
      at_ += static_cast<std::size_t>(n) * size;
    } else {
      for (std::uint64_t k = 0; k < n; ++k) (void)ascii(p.type, element.name.c_str(), index);
    }
  }
}

}  // namespace synthreg::ply
