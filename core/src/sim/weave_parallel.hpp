// Parallel loops over the segments of a WeaveModel (TBB), with results independent of the thread
// count and the schedule: each call touches only its own segment, sums are taken in segment order.
// threads <= 0: TBB's default arena. Internal header (not installed).
#pragma once
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <map>
#include <memory>
#include <mutex>
#include <vector>

namespace weft::sim::parallel {

// One arena per thread count for the whole process: constructing an arena per call costs more
// than a small assembly (measured: 3x the wall time of sphere_1 at resolution 5).
inline tbb::task_arena& arenaFor(int threads) {
  static std::mutex mutex;
  static std::map<int, std::unique_ptr<tbb::task_arena>> arenas;
  std::lock_guard<std::mutex> lock(mutex);
  auto& a = arenas[threads];
  if (!a) a = std::make_unique<tbb::task_arena>(threads);
  return *a;
}

template <class F>
void runParallel(int threads, F&& f) {
  if (threads > 0) {
    arenaFor(threads).execute(f);
  } else {
    f();
  }
}

// f(segment) for every segment, in parallel on `threads` threads (f must touch only its segment).
template <class Seg, class F>
void forEachSegmentOn(int threads, std::vector<Seg>& segs, F&& f) {
  const int S = int(segs.size());
  runParallel(threads, [&] {
    tbb::parallel_for(tbb::blocked_range<int>(0, S, 8), [&](const tbb::blocked_range<int>& r) {
      for (int s = r.begin(); s < r.end(); ++s) f(segs[size_t(s)]);
    });
  });
}

// Sum of f(s) over the segments: evaluated in parallel, summed in segment order, so the value does
// not depend on the thread count or the scheduling (the line search compares energies that differ
// by little more than round-off near convergence).
template <class F>
double reduceSegments(int threads, int S, F&& f) {
  std::vector<double> parts(size_t(S), 0.0);
  runParallel(threads, [&] {
    tbb::parallel_for(tbb::blocked_range<int>(0, S, 4), [&](const tbb::blocked_range<int>& r) {
      for (int s = r.begin(); s < r.end(); ++s) parts[size_t(s)] = f(s);
    });
  });
  double E = 0;
  for (double v : parts) E += v;
  return E;
}

}  // namespace weft::sim::parallel
