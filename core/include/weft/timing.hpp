// Clocks for reports and benchmarks: wall seconds (steady clock) and this process's CPU seconds
// (user + system over all threads, getrusage). On a shared machine CPU seconds are the fairer
// measure of work; wall seconds are what a user waits. Header-only, no state.
#pragma once

#include <sys/resource.h>

#include <chrono>

namespace weft {

inline double wallSeconds() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

inline double processCpuSeconds() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_utime.tv_sec + ru.ru_stime.tv_sec + 1e-6 * (ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
}

}  // namespace weft
