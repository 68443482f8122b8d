// The assembly plan of a WeaveModel: per stencil (one rod edge or rod vertex of one segment) the
// global variables it touches, how each local variable maps onto them (directly, through a
// crossing's joint map, through the rest-length map), and the sparse slots of their pairs; per
// segment the slots it shares with others. Built once per topology (weave_assembly_plan.cpp),
// read by the assembler (weave_assembler.cpp). Internal header (not installed).
#pragma once
#include <Eigen/SparseCore>
#include <array>
#include <utility>
#include <vector>

#include "weft/sim/weave_model.hpp"

namespace weft::sim {

// Assembly data: per stencil the global variables it touches and the sparse slots of their pairs.
struct WeaveModel::Stencil {
  int seg = 0, kind = 0, idx = 0;  // kind 0: edge stencil j = idx, 1: vertex stencil i = idx
  int nloc = 0;
  bool direct = false;         // every local variable is type 0 or 3 (one global, coefficient 1)
  std::array<int, 14> type{};  // 0 direct, 1 joint output, 2 rest-length list, 3 skipped
  std::array<int, 14> m{};     // direct: global-list index; joint: first of its 9; list: first
  std::array<int, 14> k{};     // joint: output index (0..6) ; list: count
  std::array<int, 14> end{};   // joint: segment end
  std::vector<int> rlM;
  std::vector<double> rlC;
  std::vector<int> globals;
  // M*M: where the upper entry of (globals[a], globals[b]) goes: >= 0 a CSC value slot owned by this
  // segment alone, -1 nowhere (lower triangle), <= -2 entry -2 - slot of the segment's private
  // accumulator for slots other segments also touch (joint blocks, shared design variables).
  std::vector<int> slots;
  std::vector<int> gidx;  // M: gradient index (owned) or -1 - k (private accumulator entry k)
  // Joint-driven stencils without rest-length expansions (endBlock): their driven-driven and
  // driven-free Hessian entries are summed per segment end in the driven coordinates and mapped
  // through the joint-map Jacobian once per end (Assembly::endFree); jend is that end, ef[a] the
  // index of local a (type 0) in the end's free list.
  bool endBlock = false;
  int jend = -1;
  std::array<int, 14> ef{};
  // Direct and end-block stencils: (local a, gradient index) of the type-0 locals and (a + nloc b,
  // slot) of their type-0 pairs that have an upper-triangle slot (the scatter without branches).
  std::vector<std::pair<int, int>> gPlan, hPlan;
  int hOwned = 0;  // hPlan's first hOwned entries go straight into H (slot >= 0), the rest are shared
};

struct WeaveModel::Assembly {
  bool withDesign = false;
  int n = 0;  // matrix size
  Eigen::SparseMatrix<double> pattern;
  std::vector<std::vector<Stencil>> segStencils;          // per segment
  std::vector<std::array<std::vector<int>, 2>> jointSlots;  // per segment end: 81 slots (9x9), encoded as Stencil::slots
  // Per segment: the CSC slots / gradient indices it shares with other segments, and private
  // accumulators for them, summed into the result serially (segment order) after the parallel
  // pass. Every other slot is written by exactly one segment, directly into the result: no
  // thread-local copies of the matrix, and a result independent of the thread count.
  std::vector<std::vector<int>> sharedSlots, sharedGrad;
  mutable std::vector<std::vector<double>> privH, privG;
  std::vector<int> diagSlot;                               // per x index
  std::vector<std::array<int, 6>> sampleSlots;             // upper 3x3 of each sample vertex
  // Per segment end: the free globals the end-block stencils couple to the driven variables, the
  // slots of (joint DoF d, free f) at d * nf + f (encoded as Stencil::slots) and the gradient
  // indices of the 9 joint DoFs (encoded as Stencil::gidx).
  std::vector<std::array<std::vector<int>, 2>> endFree, endSlots;
  std::vector<std::array<std::array<int, 9>, 2>> jointGidx;
};

// Index of the upper-triangle entry (min(r, c), max(r, c)) among P's values; throws
// std::logic_error when the pattern has no such entry.
int findSlot(const Eigen::SparseMatrix<double>& P, int r, int c);

}  // namespace weft::sim
