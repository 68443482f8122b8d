// Process heap settings for the solver workloads (docs/sim.md §8.7). On this project's host (a
// virtual machine, Linux 6.x, glibc) a first touch of a fresh 4 KB page costs about 30 µs, i.e.
// a page fault costs as much as ~10^5 instructions: glibc's defaults (blocks >= 128 KB mmapped
// and unmapped on free, the heap top trimmed on free) then make every Newton iteration re-fault
// its temporary N-vectors, and the one-time arrays of a solve (assembly plan, ordering, factor)
// cost more in faults than in arithmetic (simple_hemoglobin_5_1: 25.6k faults per run).
// tuneHeapForLargeArrays() keeps blocks below 32 MB in the heap, never trims it, and reserves
// one large heap region marked for transparent huge pages (MADV_HUGEPAGE; the host's THP mode
// is "madvise"), so the heap's first touches fault per 2 MB and freed memory is reused without
// faults. Results are unchanged (only the addresses of allocations differ). Process-wide:
// call once from main(), before any threads start; the core never calls it itself.
#pragma once
#include <cstddef>

namespace weft {

struct HeapTuning {
  bool applied = false;       // the malloc thresholds were set (glibc on Linux; false elsewhere)
  bool hugePages = false;     // the reserved heap region was marked MADV_HUGEPAGE
  size_t reservedBytes = 0;   // size of that region (virtual; resident only once touched)
};

// Environment WEFT_HEAP_TUNING=0 turns it off (for A/B measurements); a no-op returning
// {false, false, 0} then, and on platforms other than glibc/Linux.
HeapTuning tuneHeapForLargeArrays(size_t reserveBytes = size_t(512) << 20);

}  // namespace weft
