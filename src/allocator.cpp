// keep_freed_memory: glibc's mallopt; see allocator.hpp.
#include "synthreg/allocator.hpp"

#include <cstdlib>  // defines __GLIBC__ (through <features.h>) on glibc; without a libc header first
                    // the test below was always false and the function did nothing

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace synthreg {

void keep_freed_memory() noexcept {
#if defined(__GLIBC__)
  // The largest M_MMAP_THRESHOLD glibc accepts on 64-bit (HEAP_MAX_SIZE / 2). Setting it also
  // stops glibc's dynamic threshold, which would start at 128 KiB every run.
  mallopt(M_MMAP_THRESHOLD, 32 * 1024 * 1024);
  mallopt(M_TRIM_THRESHOLD, 256 * 1024 * 1024);
#endif
}

}  // namespace synthreg
