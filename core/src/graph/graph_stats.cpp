// Weave graph statistics (weft/graph/graph_stats.hpp): face tracing on the rotation system given
// by the crossing normals, then counts, spacing and angles.
#include "weft/graph/graph_stats.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>

namespace weft {
namespace {

constexpr double kPi = 3.14159265358979323846;

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  const size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + m, v.end());
  double x = v[m];
  if (v.size() % 2 == 0) x = 0.5 * (x + *std::max_element(v.begin(), v.begin() + m));
  return x;
}

}  // namespace

std::map<int, int> WeaveGraphStats::singularHolesBySides() const {
  std::map<int, int> m;
  for (const auto& h : singularHoles) ++m[h.sides];
  return m;
}

WeaveGraphStats computeWeaveGraphStats(const RibbonNetwork& net, const GraphStatsOptions& options) {
  WeaveGraphStats st;
  const WeaveGraph& graph = net.graph();
  const int nN = int(graph.nodes.size());
  const RibbonNetworkStats rs = net.stats(5);
  st.crossings = rs.crossings;
  st.ribbons = rs.ribbons;
  st.closedRibbons = rs.closedRibbons;
  st.openRibbons = rs.openRibbons;
  st.conflicts = int(net.conflicts().size());
  std::vector<double> perRibbon;
  for (const auto& r : net.ribbons()) {
    perRibbon.push_back(double(r.crossings.size()));
    st.crossingsPerRibbonMax = std::max(st.crossingsPerRibbonMax, int(r.crossings.size()));
  }
  st.crossingsPerRibbonMedian = median(perRibbon);

  // Rotation system: neighbours of each node in counter-clockwise order around its normal.
  std::vector<std::vector<int>> nbr(nN);
  for (const auto& e : graph.edges) {
    nbr[e[0]].push_back(e[1]);
    nbr[e[1]].push_back(e[0]);
  }
  std::vector<Eigen::Vector3d> normal(nN, Eigen::Vector3d::Zero());
  std::vector<bool> hasNormal(nN, false);
  for (int v = 0; v < nN; ++v) {
    const int c = net.crossingOfNode(v);
    if (c >= 0) normal[v] = net.crossings()[c].normal, hasNormal[v] = true;
  }
  for (int v = 0; v < nN; ++v)  // free ends: a neighbour's normal (their order is trivial anyway)
    if (!hasNormal[v])
      for (int u : nbr[v])
        if (hasNormal[u]) {
          normal[v] = normal[u];
          break;
        }
  for (int v = 0; v < nN; ++v) {
    const Eigen::Vector3d n = normal[v].norm() > 0 ? normal[v].normalized() : Eigen::Vector3d::UnitZ();
    Eigen::Vector3d a = std::abs(n.x()) < 0.6 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
    const Eigen::Vector3d e1 = (a - a.dot(n) * n).normalized(), e2 = n.cross(e1);
    std::vector<std::pair<double, int>> ang;
    for (int u : nbr[v]) {
      const Eigen::Vector3d d = graph.nodes[u] - graph.nodes[v];
      ang.push_back({std::atan2(d.dot(e2), d.dot(e1)), u});
    }
    std::sort(ang.begin(), ang.end());
    for (size_t k = 0; k < ang.size(); ++k) nbr[v][k] = ang[k].second;
  }
  // position of u in v's list
  const auto slot = [&](int v, int u) {
    return int(std::find(nbr[v].begin(), nbr[v].end(), u) - nbr[v].begin());
  };
  // Half-edges (v, k): from v to nbr[v][k].
  std::vector<std::vector<char>> used(nN);
  for (int v = 0; v < nN; ++v) used[v].assign(nbr[v].size(), 0);
  std::vector<std::vector<int>> faces;
  for (int v0 = 0; v0 < nN; ++v0)
    for (size_t k0 = 0; k0 < nbr[v0].size(); ++k0) {
      if (used[v0][k0]) continue;
      std::vector<int> cycle;
      int v = v0, k = int(k0);
      while (!used[v][k] && cycle.size() <= graph.edges.size() * 2) {
        used[v][k] = 1;
        cycle.push_back(v);
        const int w = nbr[v][k];
        const int back = slot(w, v);
        k = (back + 1) % int(nbr[w].size());
        v = w;
      }
      faces.push_back(cycle);
    }
  st.faces = int(faces.size());

  // Pattern.
  std::vector<const std::vector<int>*> interior;
  for (const auto& f : faces) {
    bool in = f.size() >= 3;
    for (int v : f) in = in && nbr[v].size() == 4;
    if (!in) continue;
    interior.push_back(&f);
    ++st.interiorFacesBySides[int(f.size())];
  }
  st.interiorFaces = int(interior.size());
  if (options.patternGiven) {
    st.pattern = options.pattern;
  } else {
    const int n3 = st.interiorFacesBySides.count(3) ? st.interiorFacesBySides.at(3) : 0;
    const int n4 = st.interiorFacesBySides.count(4) ? st.interiorFacesBySides.at(4) : 0;
    st.pattern = n3 >= n4 ? WeavePattern::Triaxial : WeavePattern::Biaxial;
  }
  const bool tri = st.pattern == WeavePattern::Triaxial;
  const int spacingSides = tri ? 6 : 4;

  std::vector<double> spacing;
  for (const auto* f : interior) {
    const int m = int(f->size());
    const bool isRegular = tri ? (m == 3 || m == 6) : m == 4;
    if (!isRegular) {
      WeaveHole h;
      h.sides = m;
      for (int v : *f) h.position += graph.nodes[v];
      h.position /= m;
      st.singularHoles.push_back(h);
    }
    if (m == spacingSides)
      for (int k = 0; k < m / 2; ++k) {
        const auto mid = [&](int s) { return 0.5 * (graph.nodes[(*f)[s % m]] + graph.nodes[(*f)[(s + 1) % m]]); };
        spacing.push_back((mid(k) - mid(k + m / 2)).norm());
      }
  }
  st.spacingSamples = int(spacing.size());
  st.spacingMedian = median(spacing);
  st.spacingReference = options.spacing > 0 ? options.spacing * (tri ? std::sqrt(3.0) / 2.0 : 0.5) : st.spacingMedian;
  if (!spacing.empty() && st.spacingReference > 0) {
    std::vector<double> dev;
    for (double d : spacing) dev.push_back(std::abs(d / st.spacingReference - 1.0));
    st.spacingDeviationMedian = median(dev);
    st.spacingDeviationMax = *std::max_element(dev.begin(), dev.end());
  }
  if (options.spacing <= 0) st.spacingReference = 0;

  const double ideal = tri ? 60.0 : 90.0;
  double sum = 0;
  for (const auto& c : net.crossings()) {
    if (c.valence != 4) continue;
    const double cosA = std::min(1.0, std::abs(c.tangent[0].normalized().dot(c.tangent[1].normalized())));
    const double angle = std::acos(cosA) * 180.0 / kPi;  // 0..90
    const double dev = std::abs(angle - ideal);
    sum += dev;
    st.angleDeviationMax = std::max(st.angleDeviationMax, dev);
    ++st.angleSamples;
  }
  if (st.angleSamples > 0) st.angleDeviationMean = sum / st.angleSamples;
  return st;
}

nlohmann::json weaveGraphStatsJson(const WeaveGraphStats& s) {
  nlohmann::json j;
  j["pattern"] = weavePatternName(s.pattern);
  j["crossings"] = s.crossings;
  j["ribbons"] = s.ribbons;
  j["closed_ribbons"] = s.closedRibbons;
  j["open_ribbons"] = s.openRibbons;
  j["over_under_conflicts"] = s.conflicts;
  j["crossings_per_ribbon_median"] = s.crossingsPerRibbonMedian;
  j["crossings_per_ribbon_max"] = s.crossingsPerRibbonMax;
  j["faces"] = s.faces;
  j["interior_faces"] = s.interiorFaces;
  nlohmann::json bySides = nlohmann::json::object();
  for (const auto& [k, n] : s.interiorFacesBySides) bySides[std::to_string(k)] = n;
  j["interior_faces_by_sides"] = bySides;
  j["singular_holes"] = s.singularHoleCount();
  nlohmann::json holesBySides = nlohmann::json::object();
  for (const auto& [k, n] : s.singularHolesBySides()) holesBySides[std::to_string(k)] = n;
  j["singular_holes_by_sides"] = holesBySides;
  nlohmann::json holes = nlohmann::json::array();
  for (const auto& h : s.singularHoles)
    holes.push_back({{"sides", h.sides}, {"position", {h.position.x(), h.position.y(), h.position.z()}}});
  j["singular_hole_list"] = holes;
  j["spacing_reference"] = s.spacingReference;
  j["spacing_median"] = s.spacingMedian;
  j["spacing_deviation_median"] = s.spacingDeviationMedian;
  j["spacing_deviation_max"] = s.spacingDeviationMax;
  j["spacing_samples"] = s.spacingSamples;
  j["angle_deviation_mean_deg"] = s.angleDeviationMean;
  j["angle_deviation_max_deg"] = s.angleDeviationMax;
  return j;
}

std::string weaveGraphStatsSummary(const WeaveGraphStats& s) {
  char buf[512];
  std::string holes;
  for (const auto& [k, n] : s.singularHolesBySides()) holes += " " + std::to_string(n) + "x" + std::to_string(k);
  std::snprintf(buf, sizeof buf,
                "%s: crossings %d, ribbons %d (%d closed, %d open), crossings per ribbon median %.1f max %d, "
                "singular holes %d%s%s\n",
                weavePatternName(s.pattern), s.crossings, s.ribbons, s.closedRibbons, s.openRibbons,
                s.crossingsPerRibbonMedian, s.crossingsPerRibbonMax, s.singularHoleCount(),
                holes.empty() ? "" : " (sides:", holes.empty() ? "" : (holes + ")").c_str());
  std::string out = buf;
  std::snprintf(buf, sizeof buf,
                "ribbon spacing median %.4g (%s), deviation median %.1f%% max %.1f%%; family angle off %s by %.1f "
                "deg mean, %.1f max\n",
                s.spacingMedian, s.spacingReference > 0 ? "vs --spacing" : "vs its median",
                100 * s.spacingDeviationMedian, 100 * s.spacingDeviationMax,
                s.pattern == WeavePattern::Triaxial ? "60" : "90", s.angleDeviationMean, s.angleDeviationMax);
  return out + buf;
}

}  // namespace weft
