// Smallest eigenvalues of a weave equilibrium's Hessian in the lumped-mass metric, rigid motions
// deflated, by shift-invert Lanczos (Spectra) on one sparse factorisation; see
// weft/analysis/stability.hpp and docs/sim.md §9.
#include "weft/analysis/stability.hpp"

#include <Eigen/QR>
#include <Eigen/SparseCore>
#include <Spectra/SymEigsSolver.h>
#include <algorithm>
#include <chrono>
#include <cmath>

#include "weft/analysis/design_model.hpp"
#include "weft/errors.hpp"
#include "weft/sim/equilibrium.hpp"

namespace weft::analysis {
namespace {

// y = P (K - sigma I)^-1 P x = P S (H - sigma M)^-1 S P x on the free DoFs, S = M^1/2, P = I - Q Q^T.
class ShiftInvertOp {
 public:
  using Scalar = double;
  ShiftInvertOp(const sim::SymmetricSolver& solver, const Eigen::VectorXd& d, const Eigen::MatrixXd& q)
      : m_solver(solver), m_d(d), m_q(q) {}
  Eigen::Index rows() const { return m_d.size(); }
  Eigen::Index cols() const { return m_d.size(); }
  void perform_op(const double* in, double* out) const {
    Eigen::Map<const Eigen::VectorXd> x(in, m_d.size());
    Eigen::VectorXd v = project(x);
    v = m_solver.solve(m_d.cwiseProduct(v));
    Eigen::Map<Eigen::VectorXd>(out, m_d.size()) = project(m_d.cwiseProduct(v));
    ++applications;
  }
  Eigen::VectorXd project(const Eigen::VectorXd& x) const {
    if (m_q.cols() == 0) return x;
    return x - m_q * (m_q.transpose() * x);
  }
  mutable int applications = 0;

 private:
  const sim::SymmetricSolver& m_solver;
  const Eigen::VectorXd& m_d;
  const Eigen::MatrixXd& m_q;
};

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  auto mid = v.begin() + v.size() / 2;
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

}  // namespace

std::array<Eigen::VectorXd, 6> rigidMotionBasis(const sim::WeaveModel& model) {
  std::array<Eigen::VectorXd, 6> out;
  const int n = model.resolution();
  for (int axis = 0; axis < 6; ++axis) {
    const Eigen::Vector3d a = Eigen::Vector3d::Unit(axis % 3);
    const bool rot = axis >= 3;
    Eigen::VectorXd d = Eigen::VectorXd::Zero(model.numSimDofs());
    for (int s = 0; s < model.numSegments(); ++s) {
      const auto& P = model.segmentPoints(s);
      for (int v = 0; v <= n; ++v)
        if (model.vertexDof(s, v) >= 0) d.segment<3>(model.vertexDof(s, v)) = rot ? Eigen::Vector3d(a.cross(P[v])) : a;
      for (int j = 0; j < n; ++j)
        if (model.thetaDof(s, j) >= 0 && rot) d[model.thetaDof(s, j)] = a.dot((P[j + 1] - P[j]).normalized());
    }
    for (int c = 0; c < model.numCrossings(); ++c) {
      const int o = model.crossingDofOffset(c);
      d.segment<3>(o) = rot ? Eigen::Vector3d(a.cross(model.crossingPosition(c))) : a;
      if (rot) d.segment<3>(o + 3) = a;
    }
    out[axis] = d;
  }
  return out;
}

std::string stabilityVerdict(double rel, const StabilityOptions& o) {
  if (rel < -o.unstableBelow) return "unstable";
  if (rel < o.marginalBelow) return "marginal";
  return "stable";
}

StabilityResult analyzeStability(const sim::WeaveModel& input, const StabilityOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  StabilityResult res;
  sim::WeaveModel model = input;
  model.updateSourceFrames();
  const int N = model.numSimDofs();
  std::vector<char> fixed(N, 0);
  for (int i : o.fixedVariables)
    if (i >= 0 && i < N) fixed[i] = 1;
  std::vector<int> freeIndex(N, -1), freeDofs;
  for (int i = 0; i < N; ++i)
    if (!fixed[i]) {
      freeIndex[i] = (int)freeDofs.size();
      freeDofs.push_back(i);
    }
  const int nf = (int)freeDofs.size();
  const bool deflate = o.rigid == StabilityOptions::Rigid::Deflate ||
                       (o.rigid == StabilityOptions::Rigid::Auto && o.fixedVariables.empty());
  const int nRigid = deflate ? 6 : 0;
  const int nev = std::max(1, std::min(o.modes, nf - nRigid - 2));
  if (nf - nRigid < 3) {
    res.status = "too few free DoFs";
    return res;
  }

  Eigen::VectorXd g;
  Eigen::SparseMatrix<double> H;
  model.derivativesXX(g, H);
  double gn = 0;
  for (int i : freeDofs) gn += g[i] * g[i];
  res.gradientNorm = std::sqrt(gn);
  const Eigen::VectorXd M = model.lumpedMassDiagonal();

  // free-free block (upper triangle, diagonal always present)
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(H.nonZeros() + nf);
  for (int j = 0; j < nf; ++j) trip.emplace_back(j, j, 0.0);
  double maxDiag = 0;
  for (int col = 0; col < H.outerSize(); ++col)
    for (Eigen::SparseMatrix<double>::InnerIterator it(H, col); it; ++it) {
      const int r = (int)it.row(), c = (int)it.col();
      if (r > c || fixed[r] || fixed[c]) continue;
      trip.emplace_back(freeIndex[r], freeIndex[c], it.value());
      if (r == c) maxDiag = std::max(maxDiag, std::abs(it.value()));
    }
  Eigen::SparseMatrix<double> A(nf, nf);
  A.setFromTriplets(trip.begin(), trip.end());
  A.makeCompressed();
  Eigen::VectorXd Mf(nf), D(nf);
  std::vector<double> ratio(nf);
  for (int j = 0; j < nf; ++j) {
    Mf[j] = M[freeDofs[j]];
    D[j] = 1 / std::sqrt(Mf[j]);
    ratio[j] = A.coeff(j, j) / Mf[j];
  }
  res.scale = median(ratio);
  if (!(res.scale > 0)) res.scale = 1;

  // rigid basis in the scaled variables y = M^1/2 x, orthonormalised
  Eigen::MatrixXd Q(nf, 0);
  if (deflate) {
    const auto R = rigidMotionBasis(model);
    Eigen::MatrixXd B(nf, 6);
    const Eigen::SparseMatrix<double> Hs = H.selfadjointView<Eigen::Upper>();
    for (int k = 0; k < 6; ++k) {
      const Eigen::VectorXd Hr = Hs * R[k];
      res.rigidResidual = std::max(res.rigidResidual, Hr.norm() / (std::max(maxDiag, 1e-300) * R[k].norm()));
      for (int j = 0; j < nf; ++j) B(j, k) = std::sqrt(Mf[j]) * R[k][freeDofs[j]];
    }
    Eigen::HouseholderQR<Eigen::MatrixXd> qr(B);
    Q = qr.householderQ() * Eigen::MatrixXd::Identity(nf, 6);
    res.rigidModesRemoved = 6;
  }

  // shift below the spectrum: sigma = -1e-10 scale, x10 until H - sigma M is positive definite
  std::vector<int> diagSlot(nf);
  for (int c = 0; c < nf; ++c) {
    const int* inner = A.innerIndexPtr();
    const int b = A.outerIndexPtr()[c], e = A.outerIndexPtr()[c + 1];
    diagSlot[c] = int(std::lower_bound(inner + b, inner + e, c) - inner);
  }
  Eigen::VectorXd base(nf);
  for (int c = 0; c < nf; ++c) base[c] = A.valuePtr()[diagSlot[c]];
  sim::SymmetricSolver solver(sim::LinearSolverKind::Auto);
  double sigma = -1e-10 * res.scale;
  bool ok = false;
  for (int attempt = 0; attempt < 40; ++attempt) {
    for (int c = 0; c < nf; ++c) A.valuePtr()[diagSlot[c]] = base[c] - sigma * Mf[c];
    ++res.factorizations;
    if (solver.factorize(A)) {
      ok = true;
      break;
    }
    sigma *= 10;
  }
  res.shift = sigma;
  if (!ok) {
    res.status = "factorisation failed";
    res.verdict = "unstable";
    return res;
  }

  const Eigen::VectorXd S = Mf.cwiseSqrt();
  ShiftInvertOp op(solver, S, Q);
  const int ncv = std::min(nf - nRigid, std::max(2 * nev + 1, 20));
  Spectra::SymEigsSolver<ShiftInvertOp> eigs(op, nev, ncv);
  Eigen::VectorXd v0 = Eigen::VectorXd::Ones(nf);
  for (int j = 0; j < nf; ++j) v0[j] += 0.5 * std::sin(12.9898 * j);  // deterministic, generic
  v0 = op.project(v0);
  eigs.init(v0.data());
  eigs.compute(Spectra::SortRule::LargestAlge, o.maxIterations, o.tolerance, Spectra::SortRule::LargestAlge);
  res.iterations = (int)eigs.num_iterations();
  res.operatorApplications = op.applications;
  res.converged = eigs.info() == Spectra::CompInfo::Successful;
  res.status = res.converged ? "converged" : "not converged";
  if (res.converged) {
    const Eigen::VectorXd mu = eigs.eigenvalues();
    const Eigen::MatrixXd U = eigs.eigenvectors();
    for (int k = 0; k < mu.size(); ++k) {
      const double lambda = sigma + 1 / mu[k];
      res.eigenvalues.push_back(lambda);
      res.relative.push_back(lambda / res.scale);
      Eigen::VectorXd v = Eigen::VectorXd::Zero(N);
      for (int j = 0; j < nf; ++j) v[freeDofs[j]] = D[j] * U(j, k);
      res.modes.push_back(v);
    }
    res.verdict = stabilityVerdict(res.relative.front(), o);
  }
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

double maxPositionChange(const sim::WeaveModel& model, const Eigen::VectorXd& dx) {
  double m = 0;
  for (int s = 0; s < model.numSegments(); ++s)
    for (int v = 0; v <= model.resolution(); ++v)
      if (model.vertexDof(s, v) >= 0) m = std::max(m, dx.segment<3>(model.vertexDof(s, v)).norm());
  for (int c = 0; c < model.numCrossings(); ++c) m = std::max(m, dx.segment<3>(model.crossingDofOffset(c)).norm());
  return m;
}

sim::WeaveModel displacedAlong(const sim::WeaveModel& model, const Eigen::VectorXd& mode, double amplitude) {
  sim::WeaveModel m = model;
  m.updateSourceFrames();
  const double size = maxPositionChange(m, mode);
  if (size > 0) m.setDoFs(m.getDoFs() + (amplitude / size) * mode);
  return m;
}

StabilityResult designStability(const Design& design, const std::string& designPath, const std::string& graphPath,
                                const StabilityOptions& options) {
  auto model = rebuildDesignModel(design, graphPath, designPath);
  relaxWithoutAttraction(*model);
  return analyzeStability(*model, options);
}

DesignModeShape designModeShape(const Design& design, const std::string& designPath, const std::string& graphFlag,
                                int mode, double amplitude) {
  if (mode < 1 || mode > 50) throw InputError("--mode: expected 1..50");
  const std::string graph = resolveDesignGraph(design, designPath, graphFlag);
  auto model = rebuildDesignModel(design, graph, designPath);
  relaxWithoutAttraction(*model);
  StabilityOptions so;
  so.modes = std::max(mode, 4);
  DesignModeShape out;
  out.stability = analyzeStability(*model, so);
  if ((int)out.stability.modes.size() < mode)
    throw InputError(designPath, 0, "mode " + std::to_string(mode) + " not computed (" + out.stability.status + ")");
  const double diag = design.bboxDiagonal > 0 ? design.bboxDiagonal : 1;
  out.reference = designAtModelState(design, *model);
  out.deformed = designAtModelState(design, displacedAlong(*model, out.stability.modes[mode - 1], amplitude * diag));
  return out;
}

}  // namespace weft::analysis
