// Process-wide policies of the `weft` executable. They belong to the program, not to the
// libraries (a program that embeds weft_core chooses its own), and are set once in main(), after
// the command line is parsed and before any work or thread starts:
//
//   Heap tuning (default on; `weft --no-heap-tuning` or the environment WEFT_HEAP_TUNING=0 turn it
//     off). On virtual machines a first touch of a fresh 4 KB page can cost as much as ~10^5
//     instructions; glibc's defaults (blocks >= 128 KB mmapped and unmapped on free, the heap top
//     trimmed) then make every Newton iteration re-fault its temporary N-vectors, and the one-time
//     arrays of a solve (assembly plan, ordering, factor) cost more in faults than in arithmetic.
//     tuneHeapForLargeArrays() keeps blocks below 32 MB in the heap, never trims it, and reserves
//     one large heap region marked for transparent huge pages (MADV_HUGEPAGE, for the THP mode
//     "madvise"), so first touches fault per 2 MB and freed memory is reused without faults.
//     Results are unchanged (only addresses differ); the process keeps its peak resident size.
//     Judge it by an A/B run of `weft bench equilibrium` or `weft bench design` with and without
//     --no-heap-tuning (CPU seconds, page faults).
//   BLAS threads (default 1; `weft --blas-threads N`, 0 = OpenBLAS's own choice). CHOLMOD's
//     supernodal BLAS calls are small at weft's sizes and OpenBLAS worker threads only spin; it
//     matters only with `--solver cholmod` (or above the auto cut-over) and only when OpenBLAS is
//     the BLAS loaded. Judge it by `weft bench equilibrium --solver cholmod` (system time).
#pragma once
#include <cstddef>

namespace weft::app {

struct HeapTuning {
  bool applied = false;       // the malloc thresholds were set (glibc on Linux; false elsewhere)
  bool hugePages = false;     // the reserved heap region was marked MADV_HUGEPAGE
  size_t reservedBytes = 0;   // size of that region (virtual; resident only once touched)
};

// The heap tuning above. WEFT_HEAP_TUNING=0 in the environment makes it a no-op returning
// {false, false, 0}; so are platforms other than glibc/Linux.
HeapTuning tuneHeapForLargeArrays(size_t reserveBytes = size_t(512) << 20);

// openblas_set_num_threads(threads) when OpenBLAS is loaded in this process (threads > 0);
// returns whether it was called.
bool limitBlasThreads(int threads);

}  // namespace weft::app
