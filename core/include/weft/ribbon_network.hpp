// RibbonNetwork: the weaving topology graph traced into ribbons and crossings.
//
// Tracing follows the authors' rule (reference-notes.md §1.3): at a valence-4 node the angularly
// opposite edges continue each other; at valence 3 the most nearly opposite admissible pair
// continues and the third edge ends there; at valence 2 both ribbons end; valence-1 nodes are free
// ribbon ends (no crossing). Every graph edge is one rod segment. Segments are oriented so that
// each ribbon runs start -> end consistently (segment k's end node is segment k+1's start node).
//
// Crossing frame: a unit normal n, made consistent between neighbouring crossings by BFS, and the
// two ribbons labelled A and B at each crossing so that (tA x tB) . n >= 0, where tA, tB are the
// unit tangents of the ribbons' orientation there. Over/under (CrossingType) says which label lies
// on the +n side: AOverB puts ribbon A's centerline at +thickness/2 n, ribbon B's at -thickness/2 n.
// Over/under is assigned by BFS alternation (§1.5); where the alternation closes inconsistently the
// offending crossing pairs are listed in conflicts(), never silently accepted.
#pragma once
#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "weft/mesh_io.hpp"

namespace weft {

enum class CrossingType : int { Passthrough = 0, AOverB = 1, BOverA = -1 };

constexpr int kLabelA = 0;
constexpr int kLabelB = 1;

// One rod segment = one graph edge, oriented along its ribbon.
struct RibbonSegment {
  int graphEdge = -1;
  int startNode = -1, endNode = -1;          // graph nodes
  int startCrossing = -1, endCrossing = -1;  // crossing ids; -1 = free ribbon end (valence-1 node)
  int startLabel = -1, endLabel = -1;        // kLabelA / kLabelB of this segment at each crossing
  int ribbon = -1;
  int indexInRibbon = -1;
};

struct Crossing {
  int node = -1;     // graph node
  int valence = 0;   // 2, 3 or 4
  // Per label X (kLabelA, kLabelB): the segment of that ribbon ending here (incoming) and the
  // one starting here (outgoing); -1 where the ribbon ends at this crossing.
  std::array<int, 2> incoming{{-1, -1}};
  std::array<int, 2> outgoing{{-1, -1}};
  std::array<int, 2> ribbon{{-1, -1}};
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // the graph node
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();   // unit, consistent with neighbours
  std::array<Eigen::Vector3d, 2> tangent{{Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY()}};
  CrossingType type = CrossingType::AOverB;

  // +1 if ribbon label X lies on the +normal side, -1 below, 0 for passthrough.
  int offsetSign(int label) const {
    int t = static_cast<int>(type);
    return label == kLabelA ? t : -t;
  }
};

struct Ribbon {
  std::vector<int> segments;   // in order, consistently oriented
  std::vector<int> crossings;  // crossings met in order along the ribbon (start .. end)
  bool closed = false;
};

struct AlternationConflict {
  int crossing0 = -1, crossing1 = -1;  // consecutive crossings whose over/under do not alternate
  int segment = -1;                    // the segment joining them
};

struct RibbonNetworkStats {
  int crossings = 0, ribbons = 0, closedRibbons = 0, openRibbons = 0, segments = 0;
  std::array<int, 5> valenceHistogram{{0, 0, 0, 0, 0}};  // index = valence (0 unused)
  long long simDofs = 0, designDofs = 0;
  int conflicts = 0;
};

class RibbonNetwork {
 public:
  // Builds the network from a validated graph. Throws InputError (with `file` in the message)
  // where a node cannot be traced (e.g. a valence-3 node with no admissible continuing pair).
  static RibbonNetwork build(const WeaveGraph& graph, const std::string& file = "graph");

  const WeaveGraph& graph() const { return m_graph; }
  const std::vector<RibbonSegment>& segments() const { return m_segments; }
  const std::vector<Crossing>& crossings() const { return m_crossings; }
  std::vector<Crossing>& crossings() { return m_crossings; }
  const std::vector<Ribbon>& ribbons() const { return m_ribbons; }
  const std::vector<AlternationConflict>& conflicts() const { return m_conflicts; }
  // Crossing id of a graph node, or -1 (valence-1 node).
  int crossingOfNode(int node) const { return m_nodeCrossing[node]; }

  // Re-runs the BFS over/under alternation (used after edits); returns the conflicts found.
  const std::vector<AlternationConflict>& assignAlternation();
  // Recomputes the conflict list for the current over/under types (e.g. after flipping).
  const std::vector<AlternationConflict>& recheckAlternation();

  // Degrees of freedom of the simulation at `resolution` edges per segment (>= 5):
  // per segment 3(n-3)+(n-2) with crossings at both ends, 4n-4 with one free end, 4n+3 with
  // none; 9 per crossing. Design: n per segment (n-1 rest turning angles + 1 rest length).
  long long simDofs(int resolution) const;
  long long designDofs(int resolution) const;
  RibbonNetworkStats stats(int resolution) const;

  // Median graph edge length (the default ribbon width is a third of it, DESIGN §4).
  double medianEdgeLength() const;

 private:
  void traceRibbons(const std::string& file);
  void buildCrossingFrames();
  void makeNormalsConsistent();
  bool alternates(int segment) const;

  WeaveGraph m_graph;
  std::vector<RibbonSegment> m_segments;
  std::vector<Crossing> m_crossings;
  std::vector<Ribbon> m_ribbons;
  std::vector<AlternationConflict> m_conflicts;
  std::vector<int> m_nodeCrossing;
};

}  // namespace weft
