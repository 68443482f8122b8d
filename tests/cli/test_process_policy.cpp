// The weft executable's heap tuning (app/process_policy.hpp): the switch-off variable is honoured, and
// once applied a freed multi-megabyte block is reused without new page faults (glibc's default
// mmaps such a block and unmaps it on free, so every reuse faults again).
#include <catch2/catch.hpp>

#include <cstdlib>
#include <cstring>
#include <vector>

#include "process_policy.hpp"

#if defined(__linux__) && defined(__GLIBC__)
#include <sys/resource.h>
#endif

// Sanitizer builds (the CI's ASan + UBSan job) replace malloc: glibc's mallopt is not the
// allocator's, tuning reports not applied, and the fault count measures the sanitizer's heap.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define WEFT_TEST_MALLOC_REPLACED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || __has_feature(memory_sanitizer)
#define WEFT_TEST_MALLOC_REPLACED 1
#endif
#endif

namespace {
#if defined(__linux__) && defined(__GLIBC__)
long minorFaults() {
  rusage r{};
  getrusage(RUSAGE_SELF, &r);
  return r.ru_minflt;
}
#endif
}  // namespace

TEST_CASE("heap tuning: off switch, and freed large blocks are reused without page faults", "[process]") {
  ::setenv("WEFT_HEAP_TUNING", "0", 1);
  const weft::app::HeapTuning off = weft::app::tuneHeapForLargeArrays();
  CHECK_FALSE(off.applied);
  CHECK_FALSE(off.hugePages);
  ::unsetenv("WEFT_HEAP_TUNING");
#if defined(WEFT_TEST_MALLOC_REPLACED)
  const weft::app::HeapTuning on = weft::app::tuneHeapForLargeArrays();
  CHECK((on.applied || !on.hugePages));  // consistent, whatever the sanitizer's allocator allows
  WARN("sanitizer build: malloc is replaced, the page-fault check runs in the Release build only");
#elif defined(__linux__) && defined(__GLIBC__)
  const weft::app::HeapTuning on = weft::app::tuneHeapForLargeArrays();
  REQUIRE(on.applied);
  const size_t bytes = size_t(24) << 20;  // 6144 pages of 4 KB; glibc's default would mmap it
  double sum = 0;
  long second = 0;
  for (int round = 0; round < 2; ++round) {
    const long f0 = minorFaults();
    {
      std::vector<double> v(bytes / sizeof(double));
      for (size_t i = 0; i < v.size(); i += 512) v[i] = double(i);
      for (size_t i = 0; i < v.size(); i += 512) sum += v[i];
    }
    if (round == 1) second = minorFaults() - f0;
  }
  CHECK(sum > 0);
  // the second round touches the same heap memory again: no new pages (a few for unrelated work)
  CHECK(second < 32);
#endif
}
