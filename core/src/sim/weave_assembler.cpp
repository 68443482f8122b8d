// The generic stencil assembler of a WeaveModel: one parallel pass over the segments evaluates
// every rod stencil (stretching per edge, bending and twisting per vertex; rod_stencils.hpp) and
// scatters its gradient and Hessian through the assembly plan (weave_assembly.hpp): directly,
// through the joint maps of the segment's ends (first and second derivatives) or through the
// rest-length map; shared entries are summed in segment order, so the result does not depend on
// the thread count. The target attraction is added last (weave_attraction.cpp). Also the gradient
// and Hessian entry points of weave_model.hpp built on it. Conventions: weave_model.hpp.
#include <Eigen/Dense>
#include <algorithm>
#include <vector>

#include "sim/weave_assembly.hpp"
#include "sim/weave_parallel.hpp"

namespace weft::sim {

using parallel::runParallel;

void WeaveModel::assemble(bool withDesign, Eigen::VectorXd* gOut, Eigen::SparseMatrix<double>* HOut) const {
  auto& asmPtr = withDesign ? m_asmFull.p : m_asmX.p;
  if (!asmPtr) buildAssembly(withDesign);
  const Assembly& as = *asmPtr;
  const int S = numSegments();
  const int nnz = int(as.pattern.nonZeros());
  const bool wantH = HOut != nullptr;

  Eigen::VectorXd g = Eigen::VectorXd::Zero(as.n);
  if (wantH && (HOut->rows() != as.n || HOut->nonZeros() != nnz || !HOut->isCompressed())) *HOut = as.pattern;
  double* h = wantH ? HOut->valuePtr() : nullptr;
  if (wantH) std::fill(h, h + nnz, 0.0);
  double* gp = g.data();

  runParallel(m_threads, [&] {
    tbb::parallel_for(tbb::blocked_range<int>(0, S, 2), [&](const tbb::blocked_range<int>& range) {
      for (int s = range.begin(); s < range.end(); ++s) {
        const Segment& sg = m_segs[s];
        // the joint maps of this segment's ends, computed here (only this segment uses them; a
        // separate pass over all ends wrote and re-read 5 KB per end through memory)
        JointMapDerivs jm[2];
        for (int e = 0; e < 2; ++e)
          if (sg.end[e].crossing >= 0) jm[e] = jointMap(s, e);
        double* ph = as.privH[s].data();
        double* pg = as.privG[s].data();
        std::fill(as.privH[s].begin(), as.privH[s].end(), 0.0);
        std::fill(as.privG[s].begin(), as.privG[s].end(), 0.0);
        auto addH = [&](int slot, double v) {
          if (slot >= 0) h[slot] += v;
          else if (slot < -1) ph[-2 - slot] += v;
        };
        auto addG = [&](int gi, double v) {
          if (gi >= 0) gp[gi] += v;
          else pg[-1 - gi] += v;
        };
        Eigen::Matrix<double, 7, 1> gEnd[2];
        gEnd[0].setZero();
        gEnd[1].setZero();
        // end blocks: driven-driven (7 x 7) and driven-free (7 x nf) sums in the driven coordinates
        Eigen::Matrix<double, 7, 7> Hdd[2];
        Eigen::Matrix<double, 7, Eigen::Dynamic, 0, 7, 32> Hdf[2];
        bool endGradDone[2] = {false, false};
        Eigen::Matrix<double, 7, 1> gEndB[2];
        gEndB[0].setZero();
        gEndB[1].setZero();
        for (int e = 0; e < 2; ++e) {
          Hdd[e].setZero();
          Hdf[e].setZero(7, Eigen::Index(as.endFree[s][e].size()));
        }
        Vec7 g7;
        Mat7 H7;
        Vec14 g14;
        Mat14 H14;
        for (const Stencil& st : as.segStencils[s]) {
          const double* gl;  // local gradient
          const double* Hd;  // local Hessian, column-major nloc x nloc
          if (st.kind == 0) {
            const int j = st.idx;
            Vec7 v;
            v << sg.pos[j], sg.pos[j + 1], sg.restLen[j];
            stretchEnergy(v, sg.stiff[j].stretch, sg.rho[j], g7, H7);
            gl = g7.data();
            Hd = H7.data();
          } else {
            const int i = st.idx;
            Vec14 v;
            v << sg.pos[i - 1], sg.pos[i], sg.pos[i + 1], sg.theta[i - 1], sg.theta[i], sg.restLen[i - 1],
                sg.restLen[i], sg.restKappa[i];
            // x-only assembly: the design rows/columns (type-3 locals) are never read
            if (as.withDesign) vertexEnergy(v, vertexFrames(sg, i), vertexStiffness(sg, i), g14, H14);
            else vertexEnergyStateDerivs(v, vertexFrames(sg, i), vertexStiffness(sg, i), g14, H14);
            gl = g14.data();
            Hd = H14.data();
          }
          const int ld = st.nloc;
          auto H = [Hd, ld](int a, int b) { return Hd[a + ld * b]; };
          if (st.direct || st.endBlock) {
            // the type-0 locals (one global each, coefficient 1): scatter directly
            for (const auto& [a, gi] : st.gPlan) addG(gi, gl[a]);
            if (wantH) {
              const std::pair<int, int>* hp = st.hPlan.data();
              const int no = st.hOwned, nt = int(st.hPlan.size());
              double* const hv = h;
              for (int q = 0; q < no; ++q) hv[hp[q].second] += Hd[hp[q].first];
              for (int q = no; q < nt; ++q) addH(hp[q].second, Hd[hp[q].first]);
            }
            if (st.direct) continue;
          }
          if (st.endBlock) {
            const int e = st.jend;
            for (int a = 0; a < st.nloc; ++a) {
              if (st.type[a] == 1) {
                const int ka = st.k[a];
                gEnd[e][ka] += gl[a];
                gEndB[e][ka] += gl[a];
                if (!wantH) continue;
                for (int b = 0; b < st.nloc; ++b) {
                  if (st.type[b] == 0) Hdf[e](ka, st.ef[b]) += H(a, b);
                  else if (st.type[b] == 1) Hdd[e](ka, st.k[b]) += H(a, b);
                }
              }
            }
            endGradDone[e] = true;
            continue;
          }
          // expansion of each local variable into (global-list index, coefficient) pairs
          int expM[14][9];
          double expC[14][9];
          int expN[14];
          for (int a = 0; a < st.nloc; ++a) {
            expN[a] = 0;
            switch (st.type[a]) {
              case 0:
                expM[a][0] = st.m[a];
                expC[a][0] = 1.0;
                expN[a] = 1;
                break;
              case 1: {
                const auto& J = jm[st.end[a]].J;
                for (int d = 0; d < 9; ++d) {
                  const double c = J(st.k[a], d);
                  if (c == 0.0) continue;
                  expM[a][expN[a]] = st.m[a] + d;
                  expC[a][expN[a]++] = c;
                }
                gEnd[st.end[a]][st.k[a]] += gl[a];
                break;
              }
              case 2:
                for (int q = 0; q < st.k[a]; ++q) {
                  expM[a][expN[a]] = st.rlM[st.m[a] + q];
                  expC[a][expN[a]++] = st.rlC[st.m[a] + q];
                }
                break;
              default: break;
            }
          }
          const int M = int(st.globals.size());
          for (int a = 0; a < st.nloc; ++a)
            for (int q = 0; q < expN[a]; ++q) addG(st.gidx[expM[a][q]], expC[a][q] * gl[a]);
          if (wantH) {
            for (int a = 0; a < st.nloc; ++a)
              for (int b = 0; b < st.nloc; ++b) {
                const double hab = H(a, b);
                if (hab == 0.0) continue;
                for (int qa = 0; qa < expN[a]; ++qa) {
                  const double ca = expC[a][qa] * hab;
                  const int* row = &st.slots[expM[a][qa] * M];
                  for (int qb = 0; qb < expN[b]; ++qb) addH(row[expM[b][qb]], ca * expC[b][qb]);
                }
              }
          }
        }
        // the end-block stencils' driven gradient, mapped once per end: g_q = J^T g_driven (gEnd
        // also holds the other joint-driven stencils' part, which they expanded themselves)
        for (int e = 0; e < 2; ++e) {
          if (sg.end[e].crossing < 0 || !endGradDone[e]) continue;
          const Eigen::Matrix<double, 9, 1> gq = jm[e].J.transpose() * gEndB[e];
          for (int d = 0; d < 9; ++d) addG(as.jointGidx[s][e][d], gq[d]);
        }
        if (wantH)
          for (int e = 0; e < 2; ++e) {
            if (sg.end[e].crossing < 0) continue;
            const auto& Jm = jm[e].J;
            Eigen::Matrix<double, 9, 9> Hj = Jm.transpose() * Hdd[e] * Jm;
            // the map's second derivatives are non-zero only among (omega, alpha, len_X)
            const int nz[5] = {3, 4, 5, 6, 7 + sg.end[e].label};
            for (int k = 0; k < 7; ++k) {
              const double gk = gEnd[e][k];
              const auto& Hk = jm[e].H[k];
              for (int a : nz)
                for (int b : nz) Hj(a, b) += gk * Hk(a, b);
            }
            const auto& js = as.jointSlots[s][e];
            for (int a = 0; a < 9; ++a)
              for (int b = a; b < 9; ++b) addH(js[a * 9 + b], Hj(a, b));
            const int nf = int(as.endFree[s][e].size());
            if (nf == 0) continue;
            const Eigen::Matrix<double, 9, Eigen::Dynamic, 0, 9, 32> Gf = Jm.transpose() * Hdf[e];
            const int* es = as.endSlots[s][e].data();
            for (int d = 0; d < 9; ++d)
              for (int f = 0; f < nf; ++f) addH(es[d * nf + f], Gf(d, f));
          }
      }
    });
  });
  // shared entries, in segment order (deterministic)
  for (int s = 0; s < S; ++s) {
    for (size_t k = 0; k < as.sharedGrad[s].size(); ++k) gp[as.sharedGrad[s][k]] += as.privG[s][k];
    if (wantH)
      for (size_t k = 0; k < as.sharedSlots[s].size(); ++k) h[as.sharedSlots[s][k]] += as.privH[s][k];
  }
  addAttractionDerivatives(as, g, h);
  if (gOut) *gOut = std::move(g);
}

void WeaveModel::gradient(Eigen::VectorXd& gx, Eigen::VectorXd* gp) const {
  if (!gp) {
    assemble(false, &gx, nullptr);
    return;
  }
  Eigen::VectorXd g;
  assemble(true, &g, nullptr);
  gx = g.head(m_nx);
  *gp = g.tail(m_np);
}
Eigen::VectorXd WeaveModel::gradientX() const {
  Eigen::VectorXd g;
  gradient(g);
  return g;
}
Eigen::VectorXd WeaveModel::gradientP() const {
  Eigen::VectorXd gx, gp;
  gradient(gx, &gp);
  return gp;
}
void WeaveModel::hessianXX(Eigen::SparseMatrix<double>& H) const { assemble(false, nullptr, &H); }
void WeaveModel::derivativesXX(Eigen::VectorXd& g, Eigen::SparseMatrix<double>& H) const {
  assemble(false, &g, &H);
}
void WeaveModel::hessianFull(Eigen::SparseMatrix<double>& H) const { assemble(true, nullptr, &H); }
void WeaveModel::hessian(HessianBlocks& blocks) const {
  Eigen::SparseMatrix<double> H;
  assemble(true, nullptr, &H);
  std::vector<Eigen::Triplet<double>> txx, txp, tpp;
  for (int c = 0; c < H.outerSize(); ++c)
    for (Eigen::SparseMatrix<double>::InnerIterator it(H, c); it; ++it) {
      const int r = int(it.row());
      if (c < m_nx) txx.emplace_back(r, c, it.value());
      else if (r < m_nx) txp.emplace_back(r, c - m_nx, it.value());
      else tpp.emplace_back(r - m_nx, c - m_nx, it.value());
    }
  blocks.xx.resize(m_nx, m_nx);
  blocks.xx.setFromTriplets(txx.begin(), txx.end());
  blocks.xp.resize(m_nx, m_np);
  blocks.xp.setFromTriplets(txp.begin(), txp.end());
  blocks.pp.resize(m_np, m_np);
  blocks.pp.setFromTriplets(tpp.begin(), tpp.end());
}

}  // namespace weft::sim
