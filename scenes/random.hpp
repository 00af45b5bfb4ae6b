#pragma once
// Deterministic randomness for the scene author. Everything here is integer arithmetic
// plus IEEE double operations, so output is identical across standard libraries
// (std:: distributions are not: their algorithms are implementation-defined).
#include <cstdint>

namespace author {

/// One SplitMix64 step (Steele, Lea, Flood 2014): a good 64-bit mix of x.
constexpr std::uint64_t mix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

/// Hash of a small tuple of integers, for lattice noise and per-element choices.
constexpr std::uint64_t hash64(std::uint64_t seed, std::int64_t a, std::int64_t b = 0, std::int64_t c = 0) {
  std::uint64_t h = mix64(seed);
  h = mix64(h ^ static_cast<std::uint64_t>(a));
  h = mix64(h ^ static_cast<std::uint64_t>(b));
  return mix64(h ^ static_cast<std::uint64_t>(c));
}

/// The top 53 bits of h as a double in [0, 1).
constexpr double to_unit(std::uint64_t h) { return static_cast<double>(h >> 11) * 0x1.0p-53; }

/// A sequential SplitMix64 stream with a fixed seed.
class Rng {
 public:
  explicit constexpr Rng(std::uint64_t seed) : state_(seed) {}

  constexpr std::uint64_t next() {
    state_ += 0x9E3779B97F4A7C15ull;
    std::uint64_t z = state_;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  /// Uniform in [0, 1).
  constexpr double uniform() { return to_unit(next()); }
  /// Uniform in [lo, hi).
  constexpr double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  /// Uniform integer in [0, n), n > 0 (multiply-shift; the bias is below 2^-32 for small n).
  constexpr int index(int n) {
    return static_cast<int>(((next() >> 32) * static_cast<std::uint64_t>(n)) >> 32);
  }

 private:
  std::uint64_t state_;
};

/// Smooth value noise in [0, 1) on the integer lattice, C1 (smoothstep weights).
double value_noise(std::uint64_t seed, double x, double y);
double value_noise(std::uint64_t seed, double x, double y, double z);

/// Fractal sum of value noise: `octaves` octaves, each at twice the frequency and `gain`
/// times the amplitude of the last, normalised to [0, 1).
double fbm(std::uint64_t seed, double x, double y, int octaves, double gain = 0.5);
double fbm(std::uint64_t seed, double x, double y, double z, int octaves, double gain = 0.5);

/// Value noise that tiles with the given integer period in x and y (for repeating textures).
double tiled_noise(std::uint64_t seed, double x, double y, int period_x, int period_y);
double tiled_fbm(std::uint64_t seed, double x, double y, int period_x, int period_y, int octaves,
                 double gain = 0.5);

}  // namespace author
