// The weft executable's process policies (see process_policy.hpp): glibc mallopt thresholds and
// one MADV_HUGEPAGE heap region reserved by growing the heap once with a large top pad; the
// OpenBLAS thread count.
#include "process_policy.hpp"

#include <dlfcn.h>

#include <cstdint>
#include <cstdlib>
#include <cstring>

#if defined(__linux__) && defined(__GLIBC__)
#include <malloc.h>
#include <sys/mman.h>
#include <unistd.h>
#endif

namespace weft::app {

HeapTuning tuneHeapForLargeArrays(size_t reserveBytes) {
  HeapTuning out;
  if (const char* env = std::getenv("WEFT_HEAP_TUNING"); env && std::strcmp(env, "0") == 0) return out;
#if defined(__linux__) && defined(__GLIBC__)
  constexpr int kMmapThreshold = 32 << 20;  // glibc's maximum: larger blocks are still mmapped
  if (reserveBytes > (size_t(1) << 30)) reserveBytes = size_t(1) << 30;  // mallopt takes an int
  if (mallopt(M_MMAP_THRESHOLD, kMmapThreshold) != 1) return out;
  mallopt(M_TRIM_THRESHOLD, 1 << 30);  // beyond any peak of ours: freed heap memory is kept
  out.applied = true;
  // Grow the heap once by reserveBytes (the top pad applies to the next heap extension), mark the
  // whole heap for huge pages, give the block back (it stays in the heap: no trimming).
  mallopt(M_TOP_PAD, int(reserveBytes));
  void* volatile probe = std::malloc(size_t(1) << 20);  // volatile: the pair must not be elided
  char* end = static_cast<char*>(sbrk(0));
  const size_t arena = mallinfo2().arena;  // bytes of the main (sbrk) heap
  const uintptr_t huge = uintptr_t(2) << 20;
  const uintptr_t e = reinterpret_cast<uintptr_t>(end);
  if (probe && arena > 0 && arena <= e) {
    const uintptr_t a = (e - arena + huge - 1) & ~(huge - 1), b = e & ~(huge - 1);
    if (b > a && madvise(reinterpret_cast<void*>(a), b - a, MADV_HUGEPAGE) == 0) {
      out.hugePages = true;
      out.reservedBytes = size_t(b - a);
    }
  }
  std::free(probe);
  mallopt(M_TOP_PAD, 64 << 20);  // later extensions in large steps too
#else
  (void)reserveBytes;
#endif
  return out;
}

bool limitBlasThreads(int threads) {
  if (threads <= 0) return false;
  using SetThreads = void (*)(int);
  auto f = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"));
  if (!f) return false;
  f(threads);
  return true;
}

}  // namespace weft::app
