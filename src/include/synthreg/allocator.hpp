#pragma once
// Allocator settings for the command-line tools (docs/performance.md "Allocator").

namespace synthreg {

/// Keeps freed memory in the process for reuse instead of returning it to the system (glibc:
/// blocks up to 32 MiB come from the heap rather than fresh mmap()s, and up to 256 MiB of free
/// heap top is kept). The tools repeat the same work per problem or view, and on a virtual
/// machine the page faults of freshly mapped memory cost as much as the computation: regrun's
/// FPFH + RANSAC ran 25 % faster with it (280k → 44k page faults). The kept memory is what earlier
/// work freed; peak RSS grew 3–6 % on the runs measured (docs/performance.md "Allocator"; glibc
/// keeps it per arena). A no-op on other C libraries and under sanitizers (whose allocators ignore
/// mallopt); mallopt's return values are ignored (a refused setting only costs speed). Call first
/// thing in main().
void keep_freed_memory() noexcept;

}  // namespace synthreg
