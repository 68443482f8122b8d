// Graph -> ribbon network: continuation at crossings, ribbon tracing and orientation, crossing
// frames with consistent normals, and over/under by BFS alternation (reference-notes.md §1.3-1.5).
#include "weft/ribbon_network.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <queue>
#include <set>

#include "weft/errors.hpp"

namespace weft {
namespace {

Eigen::Vector3d anyPerpendicular(const Eigen::Vector3d& v) {
  Eigen::Vector3d a = std::fabs(v.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  return v.cross(a).normalized();
}

}  // namespace

RibbonNetwork RibbonNetwork::build(const WeaveGraph& graph, const std::string& file) {
  RibbonNetwork net;
  net.m_graph = graph;
  net.traceRibbons(file);
  net.buildCrossingFrames();
  net.makeNormalsConsistent();
  net.assignAlternation();
  return net;
}

void RibbonNetwork::traceRibbons(const std::string& file) {
  const auto& g = m_graph;
  const int n = (int)g.nodes.size(), m = (int)g.edges.size();
  std::vector<std::vector<int>> inc(n);
  for (int e = 0; e < m; ++e) { inc[g.edges[e][0]].push_back(e); inc[g.edges[e][1]].push_back(e); }
  auto other = [&](int e, int node) { return g.edges[e][0] == node ? g.edges[e][1] : g.edges[e][0]; };
  auto outward = [&](int e, int node) -> Eigen::Vector3d {
    return (g.nodes[other(e, node)] - g.nodes[node]).normalized();
  };
  std::vector<std::set<int>> nbr(n);
  for (auto& e : g.edges) { nbr[e[0]].insert(e[1]); nbr[e[1]].insert(e[0]); }

  // cont[node] maps an incident edge to the edge continuing it through the node (-1: ends here).
  std::vector<std::vector<std::pair<int, int>>> cont(n);
  // pass[node][k] = the edges of ribbon pass k at the node (1 or 2 edges). Pass 0 continues.
  std::vector<std::vector<std::vector<int>>> pass(n);
  for (int v = 0; v < n; ++v) {
    const auto& E = inc[v];
    const int val = (int)E.size();
    auto pairUp = [&](int a, int b) { cont[v].push_back({a, b}); cont[v].push_back({b, a}); };
    if (val == 4) {
      std::array<Eigen::Vector3d, 4> u;
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (int k = 0; k < 4; ++k) { u[k] = outward(E[k], v); mean += u[k] / 4; }
      Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
      for (auto& x : u) C += (x - mean) * (x - mean).transpose();
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
      Eigen::Vector3d nrm = es.eigenvectors().col(0);
      auto proj = [&](const Eigen::Vector3d& x) { return (x - x.dot(nrm) * nrm).eval(); };
      Eigen::Vector3d p0 = proj(u[0]);
      std::array<std::pair<double, int>, 3> ang;
      for (int k = 1; k < 4; ++k) {
        Eigen::Vector3d pk = proj(u[k]);
        double a = std::atan2(p0.cross(pk).dot(nrm), p0.dot(pk));
        if (a < 0) a += 2 * M_PI;
        ang[k - 1] = {a, k};
      }
      std::sort(ang.begin(), ang.end());
      pairUp(E[0], E[ang[1].second]);
      pairUp(E[ang[0].second], E[ang[2].second]);
      pass[v] = {{E[0], E[ang[1].second]}, {E[ang[0].second], E[ang[2].second]}};
    } else if (val == 3) {
      std::array<std::pair<double, std::pair<int, int>>, 3> cand;
      int c = 0;
      for (int a = 0; a < 3; ++a)
        for (int b = a + 1; b < 3; ++b) cand[c++] = {outward(E[a], v).dot(outward(E[b], v)), {a, b}};
      std::sort(cand.begin(), cand.end(), [](auto& x, auto& y) { return x.first < y.first; });
      bool found = false;
      for (auto& cd : cand) {
        int na = other(E[cd.second.first], v), nb = other(E[cd.second.second], v);
        int common = 0;
        for (int w : nbr[na]) if (nbr[nb].count(w)) ++common;
        if (common > 1) continue;  // the pair would close a triangle, not run through a quad
        int rest = 3 - cd.second.first - cd.second.second;
        pairUp(E[cd.second.first], E[cd.second.second]);
        cont[v].push_back({E[rest], -1});
        pass[v] = {{E[cd.second.first], E[cd.second.second]}, {E[rest]}};
        found = true;
        break;
      }
      if (!found)
        throw InputError(file, 0, "valence-3 node " + std::to_string(v + 1) +
                                      " has no pair of edges that can continue a ribbon");
    } else if (val == 2) {
      cont[v] = {{E[0], -1}, {E[1], -1}};
      pass[v] = {{E[0]}, {E[1]}};
    } else {
      cont[v] = {{E[0], -1}};
    }
  }
  auto continuation = [&](int node, int e) {
    for (auto& pr : cont[node]) if (pr.first == e) return pr.second;
    return -1;
  };

  // Trace: every edge belongs to exactly one chain of continuations.
  std::vector<char> used(m, 0);
  std::vector<int> edgeSegment(m, -1);
  for (int e0 = 0; e0 < m; ++e0) {
    if (used[e0]) continue;
    // Walk backwards from e0 (entering it at node g.edges[e0][0]) to find the ribbon's start.
    int e = e0, startNode = g.edges[e0][0];
    bool closed = false;
    for (int guard = 0; guard <= m; ++guard) {
      int prev = continuation(startNode, e);
      if (prev < 0) break;
      int prevStart = other(prev, startNode);
      e = prev;
      startNode = prevStart;
      if (e == e0) { closed = true; break; }
    }
    if (closed) { e = e0; startNode = g.edges[e0][0]; }
    Ribbon rib;
    rib.closed = closed;
    const int rid = (int)m_ribbons.size();
    int node = startNode;
    for (int guard = 0; guard <= m; ++guard) {
      if (used[e]) break;
      used[e] = 1;
      RibbonSegment s;
      s.graphEdge = e;
      s.startNode = node;
      s.endNode = other(e, node);
      s.ribbon = rid;
      s.indexInRibbon = (int)rib.segments.size();
      edgeSegment[e] = (int)m_segments.size();
      rib.segments.push_back((int)m_segments.size());
      m_segments.push_back(s);
      node = s.endNode;
      int next = continuation(node, e);
      if (next < 0) break;
      e = next;
    }
    m_ribbons.push_back(rib);
  }

  // Crossings: one per node of valence >= 2, passes labelled provisionally 0/1.
  m_nodeCrossing.assign(n, -1);
  for (int v = 0; v < n; ++v) {
    if (inc[v].size() < 2) continue;
    Crossing c;
    c.node = v;
    c.valence = (int)inc[v].size();
    c.position = g.nodes[v];
    for (int k = 0; k < 2; ++k) {
      for (int e : pass[v][k]) {
        int s = edgeSegment[e];
        if (m_segments[s].endNode == v && m_segments[s].startNode != v) c.incoming[k] = s;
        else c.outgoing[k] = s;
      }
      int s = c.incoming[k] >= 0 ? c.incoming[k] : c.outgoing[k];
      c.ribbon[k] = m_segments[s].ribbon;
    }
    m_nodeCrossing[v] = (int)m_crossings.size();
    m_crossings.push_back(c);
  }
  for (auto& s : m_segments) {
    s.startCrossing = m_nodeCrossing[s.startNode];
    s.endCrossing = m_nodeCrossing[s.endNode];
  }
  for (auto& r : m_ribbons) {
    for (size_t k = 0; k < r.segments.size(); ++k) {
      const auto& s = m_segments[r.segments[k]];
      if (k == 0 && !r.closed && s.startCrossing >= 0) r.crossings.push_back(s.startCrossing);
      if (s.endCrossing >= 0 && !(r.closed && k + 1 == r.segments.size())) r.crossings.push_back(s.endCrossing);
    }
    if (r.closed) {
      // closed: crossing k is the start of segment k
      r.crossings.clear();
      for (int s : r.segments) r.crossings.push_back(m_segments[s].startCrossing);
    }
  }
}

void RibbonNetwork::buildCrossingFrames() {
  const auto& g = m_graph;
  for (auto& c : m_crossings) {
    for (int k = 0; k < 2; ++k) {
      Eigen::Vector3d t = Eigen::Vector3d::Zero();
      if (c.incoming[k] >= 0) {
        const auto& s = m_segments[c.incoming[k]];
        t += (g.nodes[s.endNode] - g.nodes[s.startNode]).normalized();
      }
      if (c.outgoing[k] >= 0) {
        const auto& s = m_segments[c.outgoing[k]];
        t += (g.nodes[s.endNode] - g.nodes[s.startNode]).normalized();
      }
      if (t.norm() < 1e-12) {  // a ribbon turning back on itself: use the outgoing direction
        int s = c.outgoing[k] >= 0 ? c.outgoing[k] : c.incoming[k];
        t = g.nodes[m_segments[s].endNode] - g.nodes[m_segments[s].startNode];
      }
      c.tangent[k] = t.normalized();
    }
    Eigen::Vector3d nrm = c.tangent[0].cross(c.tangent[1]);
    if (c.valence == 4) {
      // best-fit plane of the four outward unit edge vectors
      std::array<Eigen::Vector3d, 4> u;
      int q = 0;
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (int k = 0; k < 2; ++k) {
        if (c.incoming[k] >= 0) u[q++] = (g.nodes[m_segments[c.incoming[k]].startNode] - c.position).normalized();
        if (c.outgoing[k] >= 0) u[q++] = (g.nodes[m_segments[c.outgoing[k]].endNode] - c.position).normalized();
      }
      for (auto& x : u) mean += x / 4;
      Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
      for (auto& x : u) C += (x - mean) * (x - mean).transpose();
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
      Eigen::Vector3d pn = es.eigenvectors().col(0);
      nrm = nrm.dot(pn) >= 0 ? pn : -pn;
      if (nrm.norm() < 0.5) nrm = pn;
    }
    if (nrm.norm() < 1e-12) nrm = anyPerpendicular(c.tangent[0]);
    c.normal = nrm.normalized();
  }
}

void RibbonNetwork::makeNormalsConsistent() {
  // BFS over crossings through segments; flip a neighbour's normal when it disagrees.
  const int nc = (int)m_crossings.size();
  std::vector<char> vis(nc, 0);
  for (int root = 0; root < nc; ++root) {
    if (vis[root]) continue;
    std::queue<int> q;
    q.push(root);
    vis[root] = 1;
    while (!q.empty()) {
      int u = q.front(); q.pop();
      const auto& c = m_crossings[u];
      for (int k = 0; k < 2; ++k)
        for (int s : {c.incoming[k], c.outgoing[k]}) {
          if (s < 0) continue;
          int v = m_segments[s].startCrossing == u ? m_segments[s].endCrossing : m_segments[s].startCrossing;
          if (v < 0 || vis[v]) continue;
          if (m_crossings[v].normal.dot(c.normal) < 0) m_crossings[v].normal *= -1;
          vis[v] = 1;
          q.push(v);
        }
    }
  }
  // Label A/B so that (tA x tB) . n >= 0, and record each segment's label at its ends.
  for (int ci = 0; ci < nc; ++ci) {
    auto& c = m_crossings[ci];
    if (c.tangent[0].cross(c.tangent[1]).dot(c.normal) < 0) {
      std::swap(c.incoming[0], c.incoming[1]);
      std::swap(c.outgoing[0], c.outgoing[1]);
      std::swap(c.ribbon[0], c.ribbon[1]);
      std::swap(c.tangent[0], c.tangent[1]);
    }
    for (int k = 0; k < 2; ++k) {
      if (c.incoming[k] >= 0) m_segments[c.incoming[k]].endLabel = k;
      if (c.outgoing[k] >= 0) m_segments[c.outgoing[k]].startLabel = k;
    }
  }
}

bool RibbonNetwork::alternates(int si) const {
  const auto& s = m_segments[si];
  if (s.startCrossing < 0 || s.endCrossing < 0) return true;
  const auto& cu = m_crossings[s.startCrossing];
  const auto& cv = m_crossings[s.endCrossing];
  int sigma = cu.normal.dot(cv.normal) >= 0 ? 1 : -1;
  int hu = cu.offsetSign(s.startLabel), hv = cv.offsetSign(s.endLabel);
  if (hu == 0 || hv == 0) return true;  // passthrough crossings impose nothing
  return hv * sigma == -hu;
}

const std::vector<AlternationConflict>& RibbonNetwork::assignAlternation() {
  const int nc = (int)m_crossings.size();
  std::vector<char> vis(nc, 0);
  for (int root = 0; root < nc; ++root) {
    if (vis[root]) continue;
    m_crossings[root].type = CrossingType::AOverB;
    vis[root] = 1;
    std::queue<int> q;
    q.push(root);
    while (!q.empty()) {
      int u = q.front(); q.pop();
      const Crossing& c = m_crossings[u];
      for (int s : {c.incoming[0], c.incoming[1], c.outgoing[0], c.outgoing[1]}) {
        if (s < 0) continue;
        const auto& seg = m_segments[s];
        bool fromStart = seg.startCrossing == u;
        int v = fromStart ? seg.endCrossing : seg.startCrossing;
        if (v < 0 || vis[v]) continue;
        int labelU = fromStart ? seg.startLabel : seg.endLabel;
        int labelV = fromStart ? seg.endLabel : seg.startLabel;
        int sigma = c.normal.dot(m_crossings[v].normal) >= 0 ? 1 : -1;
        int hu = c.offsetSign(labelU);
        int want = -sigma * hu;  // required offset sign of this segment's ribbon at v
        m_crossings[v].type = (labelV == kLabelA ? want : -want) > 0 ? CrossingType::AOverB : CrossingType::BOverA;
        vis[v] = 1;
        q.push(v);
      }
    }
  }
  return recheckAlternation();
}

const std::vector<AlternationConflict>& RibbonNetwork::recheckAlternation() {
  m_conflicts.clear();
  for (int s = 0; s < (int)m_segments.size(); ++s)
    if (!alternates(s)) m_conflicts.push_back({m_segments[s].startCrossing, m_segments[s].endCrossing, s});
  return m_conflicts;
}

long long RibbonNetwork::simDofs(int n) const {
  long long total = 9LL * (long long)m_crossings.size();
  for (auto& s : m_segments) {
    int ends = (s.startCrossing >= 0) + (s.endCrossing >= 0);
    total += ends == 2 ? 4LL * n - 11 : ends == 1 ? 4LL * n - 4 : 4LL * n + 3;
  }
  return total;
}

long long RibbonNetwork::designDofs(int n) const { return (long long)n * (long long)m_segments.size(); }

RibbonNetworkStats RibbonNetwork::stats(int resolution) const {
  RibbonNetworkStats st;
  st.crossings = (int)m_crossings.size();
  st.ribbons = (int)m_ribbons.size();
  for (auto& r : m_ribbons) (r.closed ? st.closedRibbons : st.openRibbons)++;
  st.segments = (int)m_segments.size();
  std::vector<int> val(m_graph.nodes.size(), 0);
  for (auto& e : m_graph.edges) { ++val[e[0]]; ++val[e[1]]; }
  for (int v : val) if (v >= 1 && v <= 4) ++st.valenceHistogram[v];
  st.simDofs = simDofs(resolution);
  st.designDofs = designDofs(resolution);
  st.conflicts = (int)m_conflicts.size();
  return st;
}

double RibbonNetwork::medianEdgeLength() const {
  std::vector<double> len;
  for (auto& e : m_graph.edges) len.push_back((m_graph.nodes[e[0]] - m_graph.nodes[e[1]]).norm());
  if (len.empty()) return 0;
  std::nth_element(len.begin(), len.begin() + len.size() / 2, len.end());
  return len[len.size() / 2];
}

}  // namespace weft
