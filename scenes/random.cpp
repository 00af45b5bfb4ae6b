#include "random.hpp"

#include <cmath>

namespace author {
namespace {

constexpr double smooth(double t) { return t * t * (3.0 - 2.0 * t); }

double lattice(std::uint64_t seed, std::int64_t x, std::int64_t y, std::int64_t z = 0) {
  return to_unit(hash64(seed, x, y, z));
}

std::int64_t wrap(std::int64_t i, int period) {
  const std::int64_t p = period;
  return ((i % p) + p) % p;
}

}  // namespace

double value_noise(std::uint64_t seed, double x, double y) {
  const double fx = std::floor(x), fy = std::floor(y);
  const auto ix = static_cast<std::int64_t>(fx), iy = static_cast<std::int64_t>(fy);
  const double tx = smooth(x - fx), ty = smooth(y - fy);
  const double a = lattice(seed, ix, iy), b = lattice(seed, ix + 1, iy);
  const double c = lattice(seed, ix, iy + 1), d = lattice(seed, ix + 1, iy + 1);
  return (a + (b - a) * tx) + ((c + (d - c) * tx) - (a + (b - a) * tx)) * ty;
}

double value_noise(std::uint64_t seed, double x, double y, double z) {
  const double fx = std::floor(x), fy = std::floor(y), fz = std::floor(z);
  const auto ix = static_cast<std::int64_t>(fx), iy = static_cast<std::int64_t>(fy),
             iz = static_cast<std::int64_t>(fz);
  const double tx = smooth(x - fx), ty = smooth(y - fy), tz = smooth(z - fz);
  double layer[2];
  for (int k = 0; k < 2; ++k) {
    const double a = lattice(seed, ix, iy, iz + k), b = lattice(seed, ix + 1, iy, iz + k);
    const double c = lattice(seed, ix, iy + 1, iz + k), d = lattice(seed, ix + 1, iy + 1, iz + k);
    const double ab = a + (b - a) * tx, cd = c + (d - c) * tx;
    layer[k] = ab + (cd - ab) * ty;
  }
  return layer[0] + (layer[1] - layer[0]) * tz;
}

double fbm(std::uint64_t seed, double x, double y, int octaves, double gain) {
  double sum = 0.0, amplitude = 1.0, norm = 0.0, frequency = 1.0;
  for (int o = 0; o < octaves; ++o) {
    sum += amplitude * value_noise(seed + static_cast<std::uint64_t>(o), x * frequency, y * frequency);
    norm += amplitude;
    amplitude *= gain;
    frequency *= 2.0;
  }
  return sum / norm;
}

double fbm(std::uint64_t seed, double x, double y, double z, int octaves, double gain) {
  double sum = 0.0, amplitude = 1.0, norm = 0.0, frequency = 1.0;
  for (int o = 0; o < octaves; ++o) {
    sum += amplitude *
           value_noise(seed + static_cast<std::uint64_t>(o), x * frequency, y * frequency, z * frequency);
    norm += amplitude;
    amplitude *= gain;
    frequency *= 2.0;
  }
  return sum / norm;
}

double tiled_noise(std::uint64_t seed, double x, double y, int period_x, int period_y) {
  const double fx = std::floor(x), fy = std::floor(y);
  const auto ix = static_cast<std::int64_t>(fx), iy = static_cast<std::int64_t>(fy);
  const double tx = smooth(x - fx), ty = smooth(y - fy);
  const std::int64_t x0 = wrap(ix, period_x), x1 = wrap(ix + 1, period_x);
  const std::int64_t y0 = wrap(iy, period_y), y1 = wrap(iy + 1, period_y);
  const double a = lattice(seed, x0, y0), b = lattice(seed, x1, y0);
  const double c = lattice(seed, x0, y1), d = lattice(seed, x1, y1);
  const double ab = a + (b - a) * tx, cd = c + (d - c) * tx;
  return ab + (cd - ab) * ty;
}

double tiled_fbm(std::uint64_t seed, double x, double y, int period_x, int period_y, int octaves,
                 double gain) {
  double sum = 0.0, amplitude = 1.0, norm = 0.0;
  int scale = 1;
  for (int o = 0; o < octaves; ++o) {
    sum += amplitude * tiled_noise(seed + static_cast<std::uint64_t>(o), x * scale, y * scale,
                                   period_x * scale, period_y * scale);
    norm += amplitude;
    amplitude *= gain;
    scale *= 2;
  }
  return sum / norm;
}

}  // namespace author
