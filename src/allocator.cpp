// keep_freed_memory: glibc's mallopt; see allocator.hpp.
#include "synthreg/allocator.hpp"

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
