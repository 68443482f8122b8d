// Discrete elastic rod energies (Bergou et al. 2008/2010) evaluated per stencil, plus the
// rectangular cross-section stiffnesses of a ribbon.
//
// Two stencils make up a rod:
//  * edge stencil j (stretching): local variables [x_j (3), x_{j+1} (3), restLen_j] (7);
//      E_s = 1/2 rho k_s (l/lbar - 1)^2 lbar,  l = |x_{j+1} - x_j|.
//  * vertex stencil i (bending + twisting at interior vertex i, between edges i-1 and i):
//      local variables [x_{i-1}, x_i, x_{i+1} (9), theta_{i-1}, theta_i, lbar_{i-1}, lbar_i,
//      kappaBar_i] (14);
//      E_b = sum_{j in {i-1,i}} lbar_j / L^2 [B1 (kappa^j_0 - kappaBar)^2 + B2 (kappa^j_1)^2],
//      E_t = beta m^2 / L,  L = lbar_{i-1} + lbar_i,  m = theta_i - theta_{i-1} + refTwist_i,
//      kappa^j = (kb . d2^j, -kb . d1^j),  kb = 2 t_{i-1} x t_i / (1 + t_{i-1} . t_i).
// kappa is the *integrated* curvature 2 tan(phi/2) (phi = turning angle); B1 = E t w^3/12 is the
// stiff in-plane stiffness multiplying kappa_0 (d1 = width direction, d2 = ribbon normal).
// Reference frames are time-parallel: r1 of an edge is its source director parallel-transported
// from the source tangent to the current tangent; refTwist is the signed angle about t_i from the
// transported r1_{i-1} to r1_i, unwrapped towards the source reference twist. Derivatives are
// exact for any state (the finite-transport terms are included), so they need no source update.
// Units: model units; E in the units of models.json (2000).
#pragma once
#include <Eigen/Core>

namespace weft::sim {

// Stiffnesses of a rectangular ribbon cross-section (width along d1, thickness along d2).
struct RibbonStiffness {
  double stretch = 0;        // k_s = E A
  double bendInPlane = 0;    // B1 = E t w^3 / 12 (multiplies kappa_0)
  double bendOutOfPlane = 0; // B2 = E w t^3 / 12 (multiplies kappa_1)
  double twist = 0;          // beta = G K, rectangle torsion series
  double area = 0;
  double inertiaSum = 0;     // I1 + I2 (for the lumped mass of theta)
};
// Saint-Venant torsion constant of a w x t rectangle (series to convergence; symmetric in w, t).
double rectangleTorsionConstant(double width, double thickness);
RibbonStiffness ribbonStiffness(double youngModulus, double poisson, double width, double thickness);

// Frame data a vertex stencil needs: source tangents / directors of its two edges and the source
// reference twist (all unit vectors; rs_j perpendicular to ts_j).
struct VertexFrames {
  Eigen::Vector3d ts0, rs0, ts1, rs1;
  double sourceTwist = 0;
};
// Averaged stiffnesses at a vertex.
struct VertexStiffness {
  double B1 = 0, B2 = 0, beta = 0;
};

using Vec7 = Eigen::Matrix<double, 7, 1>;
using Mat7 = Eigen::Matrix<double, 7, 7>;
using Vec14 = Eigen::Matrix<double, 14, 1>;
using Mat14 = Eigen::Matrix<double, 14, 14>;

// Edge stencil. vars = [x_j, x_{j+1}, lbar]. Returns +inf if lbar <= 0.
double stretchEnergy(const Vec7& vars, double ks, double rho);
double stretchEnergy(const Vec7& vars, double ks, double rho, Vec7& grad, Mat7& hess);

// Vertex stencil. vars = [x_{i-1}, x_i, x_{i+1}, th_{i-1}, th_i, lbar_{i-1}, lbar_i, kappaBar].
// Split into bending and twisting for testing; vertexEnergy = bend + twist.
enum class VertexTerms { Both, Bend, Twist };
double vertexEnergy(const Vec14& vars, const VertexFrames& fr, const VertexStiffness& k,
                    VertexTerms terms = VertexTerms::Both);
double vertexEnergy(const Vec14& vars, const VertexFrames& fr, const VertexStiffness& k,
                    Vec14& grad, Mat14& hess, VertexTerms terms = VertexTerms::Both);
// The same, with the derivatives in the state variables (x, th) only: the entries of grad and hess
// that involve lbar_{i-1}, lbar_i or kappaBar are zero (the Newton assembly, which does not need
// them); the others equal vertexEnergy's bit for bit.
double vertexEnergyStateDerivs(const Vec14& vars, const VertexFrames& fr, const VertexStiffness& k,
                               Vec14& grad, Mat14& hess, VertexTerms terms = VertexTerms::Both);
// The same derivatives by second-order forward AD (Dual2) of the transported frames and reference
// twist: the test oracle of the closed form above (slower; not used by the assembly).
double vertexEnergyAutoDiff(const Vec14& vars, const VertexFrames& fr, const VertexStiffness& k,
                            Vec14& grad, Mat14& hess, VertexTerms terms = VertexTerms::Both);

// Current reference frame director r1 of an edge (parallel transport of the source director).
Eigen::Vector3d transportedDirector(const Eigen::Vector3d& sourceTangent,
                                    const Eigen::Vector3d& sourceDirector,
                                    const Eigen::Vector3d& tangent);
// Parallel transport of u from unit a to unit b.
Eigen::Vector3d parallelTransport(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                  const Eigen::Vector3d& u);
// Reference twist at a vertex for the current tangents (unwrapped towards fr.sourceTwist).
double referenceTwist(const Eigen::Vector3d& t0, const Eigen::Vector3d& t1, const VertexFrames& fr);

}  // namespace weft::sim
