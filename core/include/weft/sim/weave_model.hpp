// WeaveModel: the elastic simulation of a woven ribbon network (Ren, Panetta et al. 2021, after the
// X-shell linkage of Panetta et al. 2019): one discrete elastic rod per network segment, joined at
// every crossing by a 9-DoF joint, plus a weak attraction to the target surface.
//
// Variables
//   x (simulation, numSimDofs() = RibbonNetwork::simDofs(n)): all segments first, each as its free
//     vertex positions then its free edge angles theta (vertices/edges on a terminal edge at a
//     crossing belong to the crossing), then 9 per crossing [pos(3), omega(3), alpha, lenA, lenB].
//     pos is the common midpoint of the two ribbons' terminal edges before the +-thickness/2
//     offset along the crossing normal; omega is a rotation vector re-centred to 0 by
//     updateSourceFrames(); alpha the opening angle; lenX the deformed terminal-edge lengths.
//   p (design, numDesignDofs() = n per segment): [rest curvatures kappaBar_0 (n-1 per segment, rod
//     vertices 1..n-1, integrated 2 tan(phi/2)) for all segments, one rest length per segment L_s
//     (joint centre to joint centre)]. Per-edge rest lengths follow by the fixed linear map of
//     reference-notes §2.3 (controller segments chosen once at construction).
// Energy E(x, p) = elastic(x, p) + weight / l0^2 * 1/2 [ sum_J W_J |pos_J - xhat_J|^2 +
//     sum_i Ws |x_i - P_i|^2 ]  (xhat_J = graph node, x_i = free centreline vertices, P_i their
//     closest target points). l0 = bounding-box diagonal of all rod vertices of the initial
//     straight state (the authors' choice; about 2% below the target's diagonal on the sphere).
// Derivatives are exact for the current source frames; call updateSourceFrames() (as the Newton
// solver does every iteration) to keep the time-parallel frames close to the current state.
// Units: model units; E, nu as given. Not thread-safe: use one model (or a copy) per thread; a
// copy starts with an empty assembly cache.
#pragma once
#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <array>
#include <memory>
#include <vector>

#include "weft/design.hpp"
#include "weft/mesh_io.hpp"
#include "weft/ribbon_network.hpp"
#include "weft/sim/rod_stencils.hpp"

namespace weft {
class SurfaceQuery;
}

namespace weft::sim {

struct WeaveMaterial {
  double youngModulus = 2000;  // E (models.json units)
  double poisson = 0.3;        // nu
  double width = 0;            // ribbon width (model units), default for every edge
  double thickness = 0;        // ribbon thickness (model units), also the crossing offset
};

struct AttractionSettings {
  double weight = 100;              // beta_T (the pipeline's equilibrium value; paper uses 1e-5 later)
  double jointWeight = 0.01;        // share of the crossing-to-node term (surface gets 1 - this)
  bool holdClosestPointsFixed = true;  // true: P_i frozen at setTarget (authors' pipeline)
  double featureMultiplier = 1;     // weight multiplier of feature crossings (valence-2 + list)
  std::vector<int> featureCrossings;
};

// Sparse symmetric Hessian blocks (upper triangles for the square ones; Hxp full).
struct HessianBlocks {
  Eigen::SparseMatrix<double> xx, xp, pp;
};

class WeaveModel {
 public:
  // Builds rods and joints in the straight-ribbon initial state (reference-notes §1.2):
  // rest lengths from the node distances, zero rest curvature. resolution >= 5.
  WeaveModel(const RibbonNetwork& network, int resolution, const WeaveMaterial& material);
  ~WeaveModel();
  WeaveModel(const WeaveModel&);
  WeaveModel& operator=(const WeaveModel&);

  const RibbonNetwork& network() const { return m_network; }
  int resolution() const { return m_n; }
  const WeaveMaterial& material() const { return m_material; }
  int numSimDofs() const { return m_nx; }
  int numDesignDofs() const { return m_np; }
  int numSegments() const { return int(m_segs.size()); }
  int numCrossings() const { return int(m_joints.size()); }
  int crossingDofOffset(int crossing) const { return m_jointOffset + 9 * crossing; }
  // Indices of the lenA/lenB DoFs (for bounds).
  std::vector<int> terminalLengthDofs() const;
  double initialMinRestLength() const { return m_initMinRestLen; }
  // x index of rod vertex v (first of 3) / of the theta of edge j of segment s; -1 where the
  // crossing joint drives it (terminal edges).
  int vertexDof(int s, int v) const { return m_segs[s].vdof[v]; }
  int thetaDof(int s, int j) const { return m_segs[s].tdof[j]; }
  // Design indices: rest curvature at rod vertex i (1..n-1) of segment s, and L_s.
  int restKappaIndex(int s, int i) const { return (m_n - 1) * s + (i - 1); }
  int restLengthIndex(int s) const { return (m_n - 1) * numSegments() + s; }

  // Per-edge widths of one segment (resolution values); recomputes stiffnesses.
  void setEdgeWidths(int segment, const std::vector<double>& widths);
  std::vector<double> edgeWidths(int segment) const;

  // --- target attraction
  void setTarget(std::shared_ptr<const SurfaceQuery> surface, const AttractionSettings& settings);
  // Crossings only (no surface): the joint term with the given weights.
  void setAttraction(const AttractionSettings& settings);
  const AttractionSettings& attraction() const { return m_att; }
  void setAttractionWeight(double w) { m_att.weight = w; }
  double attractionLength() const { return m_l0; }
  void setCrossingTargets(const std::vector<Eigen::Vector3d>& targets);
  // Re-projects the free centreline vertices onto the target (also done by setTarget).
  void updateClosestPoints();

  // --- state
  const Eigen::VectorXd& getDoFs() const { return m_x; }
  void setDoFs(const Eigen::VectorXd& x);
  const Eigen::VectorXd& getDesign() const { return m_p; }
  void setDesign(const Eigen::VectorXd& p);
  // The reference (source) frames the angles in x are measured against: per segment the edge
  // tangents, directors, vertex reference twists and terminal-angle branches, per crossing the
  // source bisector and normal, flattened. With getDoFs() it restores a state exactly (a design
  // reload); setSourceFrames throws std::invalid_argument on a size mismatch.
  std::vector<double> sourceFrames() const;
  void setSourceFrames(const std::vector<double>& frames);
  // Moves the time-parallel source frames to the current state and re-centres the joint rotations
  // (omega -> 0; getDoFs() changes but the configuration and the energy do not).
  void updateSourceFrames();

  // --- energies (at the current x, p)
  double energy() const;            // elastic + attraction
  double elasticEnergy() const;
  double segmentElasticEnergy(int s) const;  // one rod's stretching + bending + twisting
  double attractionEnergy() const;
  double stretchingEnergy() const;  // parts of the elastic energy
  double bendingEnergy() const;
  double twistingEnergy() const;
  double energy(const Eigen::VectorXd& x, const Eigen::VectorXd& p);  // sets x, p
  // Gradient w.r.t. x (size numSimDofs) and, if gp != null, w.r.t. p.
  void gradient(Eigen::VectorXd& gx, Eigen::VectorXd* gp = nullptr) const;
  Eigen::VectorXd gradientX() const;
  Eigen::VectorXd gradientP() const;
  // Upper triangle of d2E/dx2 with a pattern fixed per topology (the same object can be reused:
  // values are overwritten in place once the pattern exists).
  void hessianXX(Eigen::SparseMatrix<double>& H) const;
  // Gradient and Hessian w.r.t. x in one assembly pass (what the Newton solver calls).
  void derivativesXX(Eigen::VectorXd& gx, Eigen::SparseMatrix<double>& H) const;
  // All blocks (xx upper, xp full, pp upper).
  void hessian(HessianBlocks& blocks) const;
  // The same as one matrix over z = [x; p] (upper triangle, numSimDofs() + numDesignDofs() square),
  // with a pattern fixed per topology: reusing H overwrites its values in place.
  void hessianFull(Eigen::SparseMatrix<double>& H) const;
  // Lumped mass diagonal in x (rod masses rho A lbar/2 per vertex, rho lbar (I1+I2) per theta,
  // pushed through the joint maps; rho = 1): the metric of the Hessian modification.
  Eigen::VectorXd lumpedMassDiagonal() const;
  void setThreads(int threads) { m_threads = threads; }
  int threads() const { return m_threads; }

  // --- geometry
  // Rod vertices (resolution + 1) and thetas (resolution) of a segment in the current state.
  const std::vector<Eigen::Vector3d>& segmentPoints(int s) const { return m_segs[s].pos; }
  std::vector<Eigen::Vector3d> segmentNormals(int s) const;  // per edge d2
  std::vector<double> segmentRestLengths(int s) const { return m_segs[s].restLen; }
  std::vector<double> segmentRestKappas(int s) const;  // n-1 values, vertices 1..n-1
  // Per ribbon: rest shape (restLengths, turningAngles = 2 atan(kappaBar/2), widths) and the
  // deformed centreline/normals, crossings with edge indices and rest arclengths; labels "R1"...
  std::vector<DesignRibbon> extractRibbons() const;
  // --- crossing forces (reference-notes §8.1; the authors' rivetForces with skipBRods)
  // Per crossing J and label X, E_X = sum of the elastic energies (no attraction) of the segments
  // whose end at J is labelled X, differentiated only through that end's joint map (a segment can
  // be A at one crossing and B at another; an end at a different crossing does not count).
  //   force  = -dE_X/d(pos_J), torque = -dE_X/d(omega_J) at omega = 0 (about the crossing point),
  //   normal = s_X (n . force), tangential = sqrt(|force|^2 - normal^2),
  // with s_A = +1 for AOverB and -1 otherwise (BOverA, Passthrough), s_B = -s_A, so normal > 0
  // means ribbon X pulls away from the other ribbon ("separation"). Evaluated at the current
  // configuration with the source frames moved to it (as right after updateSourceFrames(); if they
  // are not current, a copy is re-centred: the model's state is not changed). Units: force in
  // E x length^2 (E as given), torque in E x length^3. Since the full elastic gradient at the
  // joint is the A part plus the B part, at an equilibrium without attraction force_A = -force_B.
  struct CrossingForce {
    Eigen::Vector3d force = Eigen::Vector3d::Zero(), torque = Eigen::Vector3d::Zero();
    double normal = 0, tangential = 0;
  };
  std::vector<CrossingForce> crossingForces(int label = kLabelA) const;
  // --- derivatives of the crossing forces (the stage-III contact objective, reference-notes §8.2;
  // defined in crossing_force_derivs.cpp)
  // G_J = dE_X/dq_J, the 9 values per crossing on its joint DoFs [pos, omega, alpha, lenA, lenB],
  // in the model's current rotation parametrisation (no re-centring; at omega = 0, -G_J[0..2] and
  // -G_J[3..5] are crossingForces(X)'s force and torque). Elastic energy only.
  std::vector<Eigen::Matrix<double, 9, 1>> crossingGradients(int label = kLabelA) const;
  // out = d/dz sum_J w_J . G_J(x, p) for z = [x (numSimDofs); p (numDesignDofs)]: the X-masked
  // mixed Hessian (x and p rows) applied to the per-crossing vectors w_J on the joint DoFs, with
  // the joint-map second derivatives (for each end labelled X at J: d/dz of w_J . J_e^T dE_s/dy_e).
  // Exact at any state for the current source frames; w.size() == numCrossings().
  Eigen::VectorXd crossingGradientsDerivative(int label, const std::vector<Eigen::Matrix<double, 9, 1>>& w) const;
  // dn/domega (3 x 3) of the crossing normal n = R(omega) n_s at the current omega.
  Eigen::Matrix3d crossingNormalDerivative(int crossing) const;
  // Flips (or sets) a crossing's over/under: the terminal edges of both ribbons move to their new
  // +-thickness/2 offsets along the crossing normal (the configuration changes; re-solve after).
  void setCrossingType(int crossing, CrossingType type);
  // Crossing positions (pos DoFs) and normals n = R(omega) n_s.
  Eigen::Vector3d crossingPosition(int c) const;
  Eigen::Vector3d crossingNormal(int c) const;

  // Internal, public for tests: joint map outputs of segment s end e (0 start, 1 end):
  // [x_a (3), x_b (3), theta] as a function of the 9 joint DoFs, with Jacobian (7x9) and
  // Hessians (7 of 9x9).
  struct JointMapDerivs {
    Eigen::Matrix<double, 7, 1> y;
    Eigen::Matrix<double, 7, 9> J;
    std::array<Eigen::Matrix<double, 9, 9>, 7> H;
  };
  bool segmentEndIsJoint(int s, int end) const { return m_segs[s].end[end].crossing >= 0; }
  JointMapDerivs jointMap(int s, int end) const;

 private:
  struct SegEnd {
    int crossing = -1, label = -1;
    int edge = -1;           // terminal edge (0 or n-1)
    double offset = 0;       // c = offsetSign * thickness / 2
    double normalSign = 1;   // d2 = normalSign * n
    double sourceTheta = 0;  // branch reference of the terminal theta
  };
  struct Segment {
    std::vector<Eigen::Vector3d> pos;  // n+1
    std::vector<double> theta;         // n
    std::vector<Eigen::Vector3d> srcT, srcR;  // per edge source tangent / director
    std::vector<double> srcTwist;      // per vertex
    std::vector<double> restLen;       // per edge
    std::vector<double> restKappa;     // per vertex (0, n: unused)
    std::vector<double> width;         // per edge
    std::vector<RibbonStiffness> stiff;  // per edge
    std::vector<double> rho;           // per edge (0.5 on a shared terminal edge)
    std::vector<int> vdof;             // per vertex: first x index or -1
    std::vector<int> tdof;             // per edge: x index or -1
    std::array<SegEnd, 2> end;
    // rest-length map: per edge, (segment, coefficient) pairs on L
    std::vector<std::vector<std::pair<int, double>>> restLenMap;
    double initialL = 0;
  };
  struct Joint {
    Eigen::Vector3d bs, ns;  // source bisector and normal (unit, perpendicular)
    Eigen::Vector3d target;  // xhat
    double weight = 0;       // W_J per component
  };
  struct Stencil;
  struct Assembly;

  void buildInitialState();
  void buildRestLengthMap();
  void applyDesign();
  void applyJoints();
  void updateStiffness(int s);
  VertexFrames vertexFrames(const Segment& sg, int i) const;
  VertexStiffness vertexStiffness(const Segment& sg, int i) const;
  double segmentEnergy(int s, int which) const;  // which: 0 all, 1 stretch, 2 bend, 3 twist
  // dE_s/d[x_a, x_b, theta] at each joint end of segment s (elastic energy of the segment only).
  void segmentEndGradients(int s, Eigen::Matrix<double, 7, 1> g[2]) const;
  bool sourceFramesCurrent() const;
  void buildAssembly(bool withDesign) const;
  void assemble(bool withDesign, Eigen::VectorXd* g, Eigen::SparseMatrix<double>* H) const;
  // The attraction term's gradient into g and Hessian into the values h of the assembly pattern
  // (h == nullptr: gradient only); nothing when its weight is 0.
  void addAttractionDerivatives(const Assembly& as, Eigen::VectorXd& g, double* h) const;
  void computeSampleWeights();

  RibbonNetwork m_network;
  WeaveMaterial m_material;
  int m_n = 20;
  int m_nx = 0, m_np = 0, m_jointOffset = 0;
  std::vector<Segment> m_segs;
  std::vector<Joint> m_joints;
  Eigen::VectorXd m_x, m_p;
  double m_initMinRestLen = 0;
  double m_l0 = 1;
  AttractionSettings m_att;
  std::shared_ptr<const SurfaceQuery> m_surface;
  std::vector<std::pair<int, int>> m_samples;  // (segment, vertex) free centreline vertices
  std::vector<Eigen::Vector3d> m_closest;      // P_i
  std::vector<std::pair<int, Eigen::Vector3d>> m_closestInfo;  // feature dim and direction of P_i
  double m_sampleWeight = 0;                   // Ws per component
  int m_threads = 0;
  // Sparsity pattern, stencil slots and thread buffers; not shared by copies.
  struct AssemblyCache {
    std::shared_ptr<Assembly> p;
    AssemblyCache() = default;
    AssemblyCache(const AssemblyCache&) {}
    AssemblyCache& operator=(const AssemblyCache&) {
      p.reset();
      return *this;
    }
  };
  mutable AssemblyCache m_asmX, m_asmFull;
};

// Variable ribbon widths from the crossing density (reference-notes §3.2, after the authors'
// cross_section_scaling): crossing "radius" = mean initial rest length of its segments, smoothed 10
// times (r <- 0.75 r + 0.25 mean of the neighbours), mapped linearly to [0, 1], then each edge gets
// width = material width * lerp(scale0, scale1, t) with t interpolated along the segment between
// its two crossings. Stiffnesses are recomputed (the exact rectangle formulas, not the authors'
// spline fit of sampled materials).
void applyDensityBasedWidths(WeaveModel& model, double scale0, double scale1);

}  // namespace weft::sim
