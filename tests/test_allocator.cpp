// keep_freed_memory() (src/allocator.cpp): after it, memory the process freed is reused without
// new page faults. The pattern is the tools' in small: a working set of 1 MiB blocks allocated,
// touched and freed over and over. glibc's defaults give the freed heap top (here 64 MiB) back to
// the system on every round (its trim threshold follows the mmap threshold, 2 MiB here), so each
// round faults every page in again; with the setting the pages stay.
#include <gtest/gtest.h>

#include <sys/resource.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "synthreg/allocator.hpp"

namespace synthreg {
namespace {

long minor_faults() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_minflt;
}

/// Allocates `blocks` blocks of `size` bytes, writes every byte, frees them; returns the minor
/// page faults that took.
long round_of(std::size_t blocks, std::size_t size) {
  const long before = minor_faults();
  std::vector<char*> held;
  for (std::size_t b = 0; b < blocks; ++b) {
    auto* p = static_cast<char*>(std::malloc(size));
    if (p == nullptr) return -1;
    std::memset(p, static_cast<int>(b), size);
    held.push_back(p);
  }
  for (char* p : held) std::free(p);
  return minor_faults() - before;
}

// Sanitizers replace malloc, which then ignores glibc's settings (GCC defines __SANITIZE_*__,
// clang answers __has_feature).
#if defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || __has_feature(memory_sanitizer)
#define SYNTHREG_OWN_MALLOC 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define SYNTHREG_OWN_MALLOC 1
#endif

TEST(Allocator, FreedMemoryIsReusedWithoutPageFaults) {
#if defined(SYNTHREG_OWN_MALLOC) || !defined(__GLIBC__)
  GTEST_SKIP() << "keep_freed_memory() is a no-op here (a sanitizer's allocator, or not glibc)";
#else
  keep_freed_memory();
  constexpr std::size_t kBlocks = 64, kSize = 1 << 20;
  const long pages = static_cast<long>(kBlocks * kSize / 4096);
  ASSERT_GE(round_of(kBlocks, kSize), 0);  // the first round maps the memory
  long worst = 0;
  for (int round = 0; round < 3; ++round) worst = std::max(worst, round_of(kBlocks, kSize));
  std::printf("[ measured ] page faults of a 64 MiB round after the first: %ld (of %ld pages)\n", worst, pages);
  EXPECT_LT(worst, pages / 20);
#endif
}

}  // namespace
}  // namespace synthreg
