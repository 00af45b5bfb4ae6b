#pragma once
// Allocator settings for the command-line tools (docs/performance.md "Allocator").

namespace synthreg {

/// Keeps freed memory in the process for reuse instead of returning it to the system (glibc:
/// blocks up to 32 MiB come from the heap rather than fresh mmap()s, and up to 256 MiB of free
/// heap top is kept). The tools repeat the same work per problem or view, and on a virtual
/// machine the page faults of freshly mapped memory cost as much as the computation: regrun's
/// FPFH + RANSAC spent ~20 % of its time in them. Peak memory is unchanged (the kept memory is
/// what the previous problem freed). A no-op on other C libraries. Call first thing in main().
void keep_freed_memory() noexcept;

}  // namespace synthreg
