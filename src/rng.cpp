#include "synthreg/rng.hpp"

#include <cmath>
#include <numbers>

namespace synthreg {

std::array<std::uint32_t, 4> philox4x32(std::array<std::uint32_t, 4> ctr, std::array<std::uint32_t, 2> key) {
  // Constants from Salmon et al. 2011, Table 2 / Random123.
  constexpr std::uint32_t kM0 = 0xD2511F53u, kM1 = 0xCD9E8D57u;
  constexpr std::uint32_t kW0 = 0x9E3779B9u, kW1 = 0xBB67AE85u;
  for (int round = 0; round < 10; ++round) {
    const std::uint64_t p0 = static_cast<std::uint64_t>(kM0) * ctr[0];
    const std::uint64_t p1 = static_cast<std::uint64_t>(kM1) * ctr[2];
    ctr = {static_cast<std::uint32_t>(p1 >> 32) ^ ctr[1] ^ key[0], static_cast<std::uint32_t>(p1),
           static_cast<std::uint32_t>(p0 >> 32) ^ ctr[3] ^ key[1], static_cast<std::uint32_t>(p0)};
    key[0] += kW0;
    key[1] += kW1;
  }
  return ctr;
}

std::array<std::uint32_t, 4> KeyedRng::bits(std::uint64_t index, std::uint32_t block) const {
  // Counter = (index lo, index hi ^ block<<16, view, stream): distinct for every key tuple we use.
  return philox4x32({static_cast<std::uint32_t>(index), static_cast<std::uint32_t>(index >> 32) ^ (block << 16),
                     view_, stream_},
                    key_);
}

namespace {
double to_open_unit(std::uint32_t hi, std::uint32_t lo) {
  // 53 random bits mapped to the open interval (0, 1).
  const std::uint64_t x = (static_cast<std::uint64_t>(hi) << 21) ^ (lo >> 11);
  return (static_cast<double>(x & ((1ull << 53) - 1)) + 0.5) * 0x1.0p-53;
}
}  // namespace

double KeyedRng::uniform(std::uint64_t index, std::uint32_t k) const {
  const auto w = bits(index, k / 2);
  return (k % 2 == 0) ? to_open_unit(w[0], w[1]) : to_open_unit(w[2], w[3]);
}

double KeyedRng::normal(std::uint64_t index, std::uint32_t k) const {
  const auto w = bits(index, 0x8000u + k / 2);
  const double u1 = to_open_unit(w[0], w[1]);
  const double u2 = to_open_unit(w[2], w[3]);
  const double r = std::sqrt(-2.0 * std::log(u1));
  const double a = 2.0 * std::numbers::pi * u2;
  return (k % 2 == 0) ? r * std::cos(a) : r * std::sin(a);
}

}  // namespace synthreg
