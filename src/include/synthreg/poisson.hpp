#pragma once
// Poisson-distributed counts from a counter-based generator (rng.hpp), for photon shot noise.
// A draw is a pure function of (rng key, index, first_k): the uniforms it consumes are draws
// first_k, first_k + 1, ... of `index`, however many the method needs.
//  - mean < 10: multiplication of uniforms (Knuth, TAOCP vol. 2, 3.4.1);
//  - mean >= 10: transformed rejection with squeeze, "PTRS" (W. Hörmann, "The transformed
//    rejection method for generating Poisson random variables", Insurance: Mathematics and
//    Economics 12, 1993), the method numpy uses above 10.
#include <cstdint>

#include "synthreg/rng.hpp"

namespace synthreg {

/// A Poisson(mean) count, mean >= 0 and finite (else 0).
[[nodiscard]] double poisson(const KeyedRng& rng, std::uint64_t index, std::uint32_t first_k, double mean);

}  // namespace synthreg
