#pragma once
// Allocator settings for the command-line tools (docs/performance.md "Allocator").

namespace synthreg {

/// Keeps freed memory in the process for reuse instead of returning it to the system (glibc:
/// blocks up to 32 MiB come from the heap rather than fresh mmap()s, and up to 256 MiB of free
/// heap top is kept). The tools repeat the same work per problem or view, and on a virtual
/// machine the page faults of freshly mapped memory cost as much as the computation: regrun's
/// FPFH + RANSAC spent ~20 % of its time in them. The kept memory is what earlier work freed, so
/// peak memory stays that of the largest step (measured on small runs; glibc keeps it per arena).
/// A no-op on other C libraries and under ASan (whose allocator ignores mallopt); mallopt's
/// return values are ignored (a refused setting only costs speed). Call first thing in main().
void keep_freed_memory() noexcept;

}  // namespace synthreg
