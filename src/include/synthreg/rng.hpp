#pragma once
// Counter-based random numbers (Philox4x32-10, Salmon et al. 2011, "Parallel random numbers:
// as easy as 1, 2, 3"). A value is a pure function of (seed, view, stream, index), so output
// never depends on which thread produced it or in what order.
#include <array>
#include <cstdint>

namespace synthreg {

/// Named streams so that models never share random numbers by accident.
enum class RngStream : std::uint32_t {
  kDepthNoise = 1,
  kLateralNoise = 2,
  kDropout = 3,
  kColorNoise = 4,
  kRig = 5,
  kProblems = 6,
  kLidar = 7,  ///< scan models: range noise, dropout (noise_models/lidar.cpp)
  kTime = 8,   ///< the colour-depth time jitter of a view (generator/timing.cpp)
  kRansac = 0x52414e53,  ///< "RANS": RANSAC's samples (registration/ransac.cpp)
  kFgr = 0x46475252,     ///< "FGRR": FGR's tuple test (registration/fgr.cpp)
};

[[nodiscard]] std::array<std::uint32_t, 4> philox4x32(std::array<std::uint32_t, 4> counter,
                                                      std::array<std::uint32_t, 2> key);

/// A keyed generator: draw k of item `index` in `stream` for `view`.
class KeyedRng {
 public:
  KeyedRng(std::uint64_t seed, std::uint32_t view, RngStream stream)
      : key_{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32)},
        view_(view),
        stream_(static_cast<std::uint32_t>(stream)) {}

  /// Four independent 32-bit words for (index, block).
  [[nodiscard]] std::array<std::uint32_t, 4> bits(std::uint64_t index, std::uint32_t block = 0) const;
  /// Uniform in (0, 1): never 0 or 1, so log() and inverse CDFs are safe.
  [[nodiscard]] double uniform(std::uint64_t index, std::uint32_t k = 0) const;
  /// Standard normal by Box-Muller over the pair (2k, 2k+1) of item `index`.
  [[nodiscard]] double normal(std::uint64_t index, std::uint32_t k = 0) const;

 private:
  std::array<std::uint32_t, 2> key_;
  std::uint32_t view_;
  std::uint32_t stream_;
};

}  // namespace synthreg
