// The assembly planner of a WeaveModel: the Hessian sparsity pattern for one topology (x only, or
// x and p), every stencil's local-to-global map and slots, the end blocks (joint-driven stencils
// summed per segment end in the driven coordinates), slot ownership (a slot written by one segment
// goes straight into the result, shared ones through per-segment accumulators summed in segment
// order) and the branch-free scatter plans. Built once, cached in the model (see
// weave_assembly.hpp). Conventions: weave_model.hpp.
#include <algorithm>
#include <map>
#include <memory>
#include <stdexcept>

#include "sim/weave_assembly.hpp"
#include "sim/weave_parallel.hpp"

namespace weft::sim {

using parallel::runParallel;

int findSlot(const Eigen::SparseMatrix<double>& P, int r, int c) {
  if (r > c) std::swap(r, c);
  const int* inner = P.innerIndexPtr();
  const int b = P.outerIndexPtr()[c], e = P.outerIndexPtr()[c + 1];
  const int* it = std::lower_bound(inner + b, inner + e, r);
  if (it == inner + e || *it != r) throw std::logic_error("WeaveModel: sparsity slot missing");
  return int(it - inner);
}

void WeaveModel::buildAssembly(bool withDesign) const {
  auto as = std::make_shared<Assembly>();
  as->withDesign = withDesign;
  as->n = m_nx + (withDesign ? m_np : 0);
  const int n = m_n, S = numSegments();
  as->segStencils.resize(S);
  as->jointSlots.resize(S);
  std::vector<std::vector<int>> cols(as->n);
  auto addPairs = [&](const std::vector<int>& g) {
    for (int a : g)
      for (int b : g)
        if (a <= b) cols[b].push_back(a);
  };
  for (int s = 0; s < S; ++s) {
    const Segment& sg = m_segs[s];
    auto& list = as->segStencils[s];
    for (int kind = 0; kind < 2; ++kind) {
      const int count = kind == 0 ? n : n - 1;
      for (int q = 0; q < count; ++q) {
        Stencil st;
        st.seg = s;
        st.kind = kind;
        st.idx = kind == 0 ? q : q + 1;
        auto globalIndex = [&](int g) {
          for (size_t m = 0; m < st.globals.size(); ++m)
            if (st.globals[m] == g) return int(m);
          st.globals.push_back(g);
          return int(st.globals.size() - 1);
        };
        int a = 0;
        auto addVertex = [&](int v) {
          for (int c = 0; c < 3; ++c, ++a) {
            if (sg.vdof[v] >= 0) {
              st.type[a] = 0;
              st.m[a] = globalIndex(sg.vdof[v] + c);
            } else {
              const int e = v <= 1 ? 0 : 1;
              const int o = m_jointOffset + 9 * sg.end[e].crossing;
              int first = -1;
              for (int d = 0; d < 9; ++d) {
                const int mm = globalIndex(o + d);
                if (d == 0) first = mm;
              }
              st.type[a] = 1;
              st.m[a] = first;
              st.end[a] = e;
              st.k[a] = (v == sg.end[e].edge ? 0 : 3) + c;
            }
          }
        };
        auto addTheta = [&](int j) {
          if (sg.tdof[j] >= 0) {
            st.type[a] = 0;
            st.m[a] = globalIndex(sg.tdof[j]);
          } else {
            const int e = j == 0 ? 0 : 1;
            const int o = m_jointOffset + 9 * sg.end[e].crossing;
            int first = -1;
            for (int d = 0; d < 9; ++d) {
              const int mm = globalIndex(o + d);
              if (d == 0) first = mm;
            }
            st.type[a] = 1;
            st.m[a] = first;
            st.end[a] = e;
            st.k[a] = 6;
          }
          ++a;
        };
        auto addRestLen = [&](int j) {
          if (!withDesign) {
            st.type[a++] = 3;
            return;
          }
          st.type[a] = 2;
          st.m[a] = int(st.rlM.size());
          st.k[a] = int(sg.restLenMap[j].size());
          for (auto [c, w] : sg.restLenMap[j]) {
            st.rlM.push_back(globalIndex(m_nx + (n - 1) * S + c));
            st.rlC.push_back(w);
          }
          ++a;
        };
        if (kind == 0) {
          addVertex(st.idx);
          addVertex(st.idx + 1);
          addRestLen(st.idx);
        } else {
          const int i = st.idx;
          addVertex(i - 1);
          addVertex(i);
          addVertex(i + 1);
          addTheta(i - 1);
          addTheta(i);
          addRestLen(i - 1);
          addRestLen(i);
          if (withDesign) {
            st.type[a] = 0;
            st.m[a] = globalIndex(m_nx + (n - 1) * s + (i - 1));
          } else {
            st.type[a] = 3;
          }
          ++a;
        }
        // a joint block must be contiguous: globalIndex adds the 9 DoFs in one go the first time
        st.nloc = a;
        st.direct = true;
        for (int q = 0; q < a; ++q) st.direct = st.direct && (st.type[q] == 0 || st.type[q] == 3);
        addPairs(st.globals);
        list.push_back(std::move(st));
      }
    }
    for (int e = 0; e < 2; ++e) {
      if (sg.end[e].crossing < 0) continue;
      std::vector<int> g;
      for (int d = 0; d < 9; ++d) g.push_back(m_jointOffset + 9 * sg.end[e].crossing + d);
      addPairs(g);
    }
  }
  // pattern
  std::vector<int> outer(as->n + 1, 0);
  std::vector<int> inner;
  for (int c = 0; c < as->n; ++c) {
    auto& v = cols[c];
    v.push_back(c);  // always a diagonal
    std::sort(v.begin(), v.end());
    v.erase(std::unique(v.begin(), v.end()), v.end());
    outer[c + 1] = outer[c] + int(v.size());
    inner.insert(inner.end(), v.begin(), v.end());
  }
  std::vector<double> zeros(inner.size(), 0.0);
  as->pattern = Eigen::Map<const Eigen::SparseMatrix<double>>(as->n, as->n, int(inner.size()), outer.data(),
                                                                inner.data(), zeros.data());
  // The per-segment passes below write only their segment's stencils and lists (and read the
  // pattern), so they run in parallel over segments (the result does not depend on the schedule).
  auto forSegments = [&](auto&& f) {
    runParallel(m_threads, [&] {
      tbb::parallel_for(tbb::blocked_range<int>(0, S, 4), [&](const tbb::blocked_range<int>& r) {
        for (int s = r.begin(); s < r.end(); ++s) f(s);
      });
    });
  };
  forSegments([&](int s) {
    for (auto& st : as->segStencils[s]) {
      const int M = int(st.globals.size());
      st.slots.resize(M * M);
      for (int a = 0; a < M; ++a)
        for (int b = 0; b < M; ++b)
          st.slots[a * M + b] =
              st.globals[a] <= st.globals[b] ? findSlot(as->pattern, st.globals[a], st.globals[b]) : -1;
    }
    for (int e = 0; e < 2; ++e) {
      const SegEnd& se = m_segs[s].end[e];
      if (se.crossing < 0) continue;
      auto& js = as->jointSlots[s][e];
      js.resize(81);
      const int o = m_jointOffset + 9 * se.crossing;
      for (int a = 0; a < 9; ++a)
        for (int b = 0; b < 9; ++b) js[a * 9 + b] = findSlot(as->pattern, o + a, o + b);
    }
  });
  // end blocks (see Stencil::endBlock)
  as->endFree.assign(S, {});
  as->endSlots.assign(S, {});
  as->jointGidx.assign(S, {});
  forSegments([&](int s) {
    for (auto& st : as->segStencils[s]) {
      if (st.direct) continue;
      bool eligible = true;
      int e = -1;
      for (int a = 0; a < st.nloc; ++a) {
        if (st.type[a] == 2) eligible = false;
        if (st.type[a] == 1) {
          if (e >= 0 && st.end[a] != e) eligible = false;
          e = st.end[a];
        }
      }
      if (!eligible || e < 0) continue;
      if (as->endFree[s][e].size() + 14 > 32) continue;  // the fixed-capacity end buffers
      st.endBlock = true;
      st.jend = e;
      auto& fl = as->endFree[s][e];
      for (int a = 0; a < st.nloc; ++a) {
        if (st.type[a] != 0) continue;
        const int gl = st.globals[st.m[a]];
        auto it = std::find(fl.begin(), fl.end(), gl);
        st.ef[a] = int(it - fl.begin());
        if (it == fl.end()) fl.push_back(gl);
      }
    }
    for (int e = 0; e < 2; ++e) {
      const SegEnd& se = m_segs[s].end[e];
      if (se.crossing < 0) continue;
      const int o = m_jointOffset + 9 * se.crossing;
      const auto& fl = as->endFree[s][e];
      auto& sl = as->endSlots[s][e];
      sl.resize(9 * fl.size());
      for (int d = 0; d < 9; ++d)
        for (size_t f = 0; f < fl.size(); ++f) sl[d * fl.size() + f] = findSlot(as->pattern, o + d, fl[f]);
    }
  });
  // ownership: a slot (gradient index) touched by the stencils/joint blocks of one segment only is
  // written directly; the others go through the segments' private accumulators
  {
    const int nnz = int(as->pattern.nonZeros());
    std::vector<int> ownerH(nnz, -1), ownerG(as->n, -1);
    auto claim = [](std::vector<int>& owner, int i, int s) {
      if (owner[i] == -1) owner[i] = s;
      else if (owner[i] != s) owner[i] = -2;
    };
    for (int s = 0; s < S; ++s) {
      for (const auto& st : as->segStencils[s]) {
        for (int sl : st.slots)
          if (sl >= 0) claim(ownerH, sl, s);
        for (int gi : st.globals) claim(ownerG, gi, s);
      }
      for (int e = 0; e < 2; ++e)
        for (int sl : as->jointSlots[s][e]) claim(ownerH, sl, s);
    }
    as->sharedSlots.assign(S, {});
    as->sharedGrad.assign(S, {});
    forSegments([&](int s) {
      std::map<int, int> hIndex, gIndex;
      auto privSlot = [&](int sl) {
        if (sl < 0 || ownerH[sl] != -2) return sl;
        auto it = hIndex.find(sl);
        if (it == hIndex.end()) {
          it = hIndex.emplace(sl, int(as->sharedSlots[s].size())).first;
          as->sharedSlots[s].push_back(sl);
        }
        return -2 - it->second;
      };
      for (auto& st : as->segStencils[s]) {
        for (int& sl : st.slots) sl = privSlot(sl);
        st.gidx.resize(st.globals.size());
        for (size_t m = 0; m < st.globals.size(); ++m) {
          const int gi = st.globals[m];
          if (ownerG[gi] != -2) {
            st.gidx[m] = gi;
            continue;
          }
          auto it = gIndex.find(gi);
          if (it == gIndex.end()) {
            it = gIndex.emplace(gi, int(as->sharedGrad[s].size())).first;
            as->sharedGrad[s].push_back(gi);
          }
          st.gidx[m] = -1 - it->second;
        }
      }
      for (int e = 0; e < 2; ++e) {
        for (int& sl : as->jointSlots[s][e]) sl = privSlot(sl);
        for (int& sl : as->endSlots[s][e]) sl = privSlot(sl);
        const SegEnd& se = m_segs[s].end[e];
        if (se.crossing < 0) continue;
        for (int d = 0; d < 9; ++d) {
          const int gi = m_jointOffset + 9 * se.crossing + d;
          if (ownerG[gi] != -2) {
            as->jointGidx[s][e][d] = gi;
            continue;
          }
          auto it = gIndex.find(gi);
          if (it == gIndex.end()) {
            it = gIndex.emplace(gi, int(as->sharedGrad[s].size())).first;
            as->sharedGrad[s].push_back(gi);
          }
          as->jointGidx[s][e][d] = -1 - it->second;
        }
      }
    });
    as->privH.resize(S);
    as->privG.resize(S);
    for (int s = 0; s < S; ++s) {
      as->privH[s].assign(as->sharedSlots[s].size(), 0.0);
      as->privG[s].assign(as->sharedGrad[s].size(), 0.0);
    }
  }
  as->diagSlot.resize(m_nx);
  for (int i = 0; i < m_nx; ++i) as->diagSlot[i] = findSlot(as->pattern, i, i);
  as->sampleSlots.resize(m_samples.size());
  for (size_t i = 0; i < m_samples.size(); ++i) {
    const int d = m_segs[m_samples[i].first].vdof[m_samples[i].second];
    int k = 0;
    for (int a = 0; a < 3; ++a)
      for (int b = a; b < 3; ++b) as->sampleSlots[i][k++] = findSlot(as->pattern, d + a, d + b);
  }
  forSegments([&](int s) {
    for (auto& st : as->segStencils[s]) {
      if (!st.direct && !st.endBlock) continue;
      const int M = int(st.globals.size());
      for (int a = 0; a < st.nloc; ++a) {
        if (st.type[a] != 0) continue;
        st.gPlan.emplace_back(a, st.gidx[st.m[a]]);
        for (int b = 0; b < st.nloc; ++b) {
          if (st.type[b] != 0) continue;
          const int sl = st.slots[st.m[a] * M + st.m[b]];
          if (sl != -1) st.hPlan.emplace_back(a + st.nloc * b, sl);
        }
      }
      // in memory order of the Hessian values (each slot appears once per stencil, so the sums
      // do not change)
      std::stable_sort(st.hPlan.begin(), st.hPlan.end(), [](const auto& x, const auto& y) { return x.second < y.second; });
      // the owned slots first (in slot order), then the shared ones: the scatter loop over the
      // owned ones needs no branch (each slot appears once per stencil, so the sums are unchanged)
      st.hOwned = int(std::stable_partition(st.hPlan.begin(), st.hPlan.end(),
                                            [](const auto& x) { return x.second >= 0; }) -
                      st.hPlan.begin());
      // the plans replace the M x M slot table of these stencils (only the expansion path of the
      // other stencils reads it): give the memory back for the arrays allocated after this
      // (first touches of fresh pages are expensive, docs/sim.md §8)
      std::vector<int>().swap(st.slots);
    }
  });
  (withDesign ? m_asmFull.p : m_asmX.p) = as;
}

}  // namespace weft::sim
