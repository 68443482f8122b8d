// OBJ readers and writers for target surfaces and weaving graphs, with input validation
// (DESIGN.md §6, §8). Every problem becomes one InputError "FILE:LINE: problem".
#include "weft/mesh_io.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <cerrno>
#include <cstring>
#include <functional>
#include <numeric>
#include <queue>
#include <map>
#include <mutex>
#include <set>
#include <cstdio>
#include <unordered_map>
#include <sstream>

#include "weft/errors.hpp"
#include "weft/file_util.hpp"

namespace weft {
namespace {

constexpr size_t kMaxLineBytes = size_t(1) << 20;        // 1 MiB
constexpr size_t kMaxFileBytes = size_t(1) << 30;        // 1 GiB
constexpr long long kMaxElements = 50'000'000;

// Splits a file into lines, rejecting binary content and over-long lines. A UTF-8 byte-order
// mark at the start is skipped; lines end at "\n", "\r\n" or a lone "\r" (old Mac files).
class LineReader {
 public:
  LineReader(const std::string& path, const std::string& bytes) : m_path(path), m_bytes(bytes) {
    if (m_bytes.compare(0, 3, "\xEF\xBB\xBF") == 0) m_pos = 3;
  }
  // Returns false at the end. `line` excludes the line ending.
  bool next(std::string_view& line) {
    if (m_pos >= m_bytes.size()) return false;
    size_t end = m_bytes.find_first_of("\r\n", m_pos);
    if (end == std::string::npos) end = m_bytes.size();
    ++m_lineNo;
    if (end - m_pos > kMaxLineBytes)
      throw InputError(m_path, m_lineNo, "line longer than 1 MiB");
    line = std::string_view(m_bytes).substr(m_pos, end - m_pos);
    for (unsigned char c : line) {
      if (c == 0 || (c < 32 && c != '\t' && c != '\f' && c != '\v'))
        throw InputError(m_path, m_lineNo, "binary content (not a text OBJ file)");
    }
    m_pos = end + 1;
    if (end < m_bytes.size() && m_bytes[end] == '\r' && m_pos < m_bytes.size() && m_bytes[m_pos] == '\n') ++m_pos;
    return true;
  }
  long lineNo() const { return m_lineNo; }

 private:
  const std::string& m_path;
  const std::string& m_bytes;
  size_t m_pos = 0;
  long m_lineNo = 0;
};

std::vector<std::string_view> tokens(std::string_view line) {
  std::vector<std::string_view> out;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    if (i >= line.size() || line[i] == '#') break;
    size_t j = i;
    while (j < line.size() && !std::isspace(static_cast<unsigned char>(line[j])) && line[j] != '#') ++j;
    out.push_back(line.substr(i, j - i));
    i = j;
  }
  return out;
}

bool parseDouble(std::string_view tok, double& v) {
  if (tok.empty() || tok.size() > 64) return false;
  char buf[80];
  std::memcpy(buf, tok.data(), tok.size());
  buf[tok.size()] = '\0';
  char* end = nullptr;
  errno = 0;
  v = std::strtod(buf, &end);
  return end == buf + tok.size();
}

Eigen::Vector3d parseVertex(const std::vector<std::string_view>& t, const std::string& path,
                            long line) {
  if (t.size() < 4) throw InputError(path, line, "vertex needs 3 coordinates");
  Eigen::Vector3d p;
  for (int k = 0; k < 3; ++k) {
    double v;
    if (!parseDouble(t[k + 1], v))
      throw InputError(path, line, "vertex coordinate '" + std::string(t[k + 1]) + "' is not a number");
    if (!std::isfinite(v))
      throw InputError(path, line, "vertex coordinate is not finite (NaN or inf)");
    p[k] = v;
  }
  return p;
}

// OBJ index (1-based, negative = relative to the vertices read so far). `allowFloat` accepts
// "3.0". Returns a 0-based index, range-checked against `count` (the vertices read so far).
long long parseIndex(std::string_view tok, long long count, bool allowFloat, const std::string& path,
                     long line) {
  size_t slash = tok.find('/');
  if (slash != std::string_view::npos) tok = tok.substr(0, slash);
  double v;
  if (!parseDouble(tok, v) || !std::isfinite(v))
    throw InputError(path, line, "index '" + std::string(tok) + "' is not a number");
  if (v != std::floor(v) || (!allowFloat && tok.find_first_of(".eE") != std::string_view::npos))
    throw InputError(path, line, "index '" + std::string(tok) + "' is not an integer");
  if (std::fabs(v) > 9e15) throw InputError(path, line, "index '" + std::string(tok) + "' out of range");
  long long i = static_cast<long long>(v);
  long long idx = i > 0 ? i - 1 : count + i;
  if (i == 0 || idx < 0 || idx >= count)
    throw InputError(path, line, "index " + std::to_string(i) + " out of range (" +
                                     std::to_string(count) + " vertices defined before this line)");
  return idx;
}

std::string readObjBytes(const std::string& path) {
  std::string bytes = readFileBytes(path, kMaxFileBytes);
  if (bytes.empty()) throw InputError(path, 0, "empty file");
  return bytes;
}

}  // namespace

TriangleMesh readSurfaceObj(const std::string& path) { return parseSurfaceObj(readObjBytes(path), path); }

TriangleMesh parseSurfaceObj(const std::string& bytes, const std::string& path) {
  if (bytes.empty()) throw InputError(path, 0, "empty file");
  LineReader reader(path, bytes);
  std::vector<Eigen::Vector3d> V;
  std::vector<Eigen::Vector3i> F;
  std::string_view line;
  while (reader.next(line)) {
    auto t = tokens(line);
    if (t.empty()) continue;
    const long ln = reader.lineNo();
    if (t[0] == "v") {
      V.push_back(parseVertex(t, path, ln));
    } else if (t[0] == "f") {
      if (t.size() < 4) throw InputError(path, ln, "face needs at least 3 vertices");
      std::vector<int> idx;
      for (size_t k = 1; k < t.size(); ++k)
        idx.push_back(static_cast<int>(parseIndex(t[k], (long long)V.size(), false, path, ln)));
      for (size_t k = 0; k < idx.size(); ++k)
        for (size_t m = k + 1; m < idx.size(); ++m)
          if (idx[k] == idx[m]) throw InputError(path, ln, "face repeats vertex " + std::to_string(idx[k] + 1));
      for (size_t k = 1; k + 1 < idx.size(); ++k) F.emplace_back(idx[0], idx[k], idx[k + 1]);
    } else if (t[0] == "l") {
      throw InputError(path, ln, "line element in a surface file (is this a graph? pass it with --graph)");
    }
    // vt, vn, vp, g, o, s, usemtl, mtllib and unknown statements are ignored.
    if ((long long)(V.size() + F.size()) > kMaxElements) throw InputError(path, ln, "too many elements");
  }
  if (V.empty()) throw InputError(path, 0, "no vertices (is this an OBJ file?)");
  if (F.empty()) throw InputError(path, 0, "no faces: a target surface needs triangles");
  // Vertices no face uses (stray points, leftovers of an edit) would set the bounding box, and
  // with it the scale of everything (default width, sim_fit): they are dropped, with a warning.
  std::vector<int> used(V.size(), -1);
  for (const auto& f : F)
    for (int k = 0; k < 3; ++k) used[(size_t)f[k]] = 0;
  size_t kept = 0;
  for (auto& u : used)
    if (u == 0) u = (int)kept++;
  if (kept < V.size()) {
    static std::mutex warnedMutex;
    static std::set<std::string> warned;  // once per file and process (a command may read it twice)
    std::lock_guard<std::mutex> lock(warnedMutex);
    if (warned.insert(path).second)
      std::fprintf(stderr, "weft: warning: %s: %zu vertices on no face ignored (the bounding box comes from the faces)\n",
                   printable(path).c_str(), V.size() - kept);
    std::vector<Eigen::Vector3d> compact;
    compact.reserve(kept);
    for (size_t i = 0; i < V.size(); ++i)
      if (used[i] >= 0) compact.push_back(V[i]);
    V = std::move(compact);
    for (auto& f : F)
      for (int k = 0; k < 3; ++k) f[k] = used[(size_t)f[k]];
  }
  TriangleMesh mesh;
  mesh.V.resize((Eigen::Index)V.size(), 3);
  mesh.F.resize((Eigen::Index)F.size(), 3);
  for (size_t i = 0; i < V.size(); ++i) mesh.V.row((Eigen::Index)i) = V[i].transpose();
  for (size_t i = 0; i < F.size(); ++i) mesh.F.row((Eigen::Index)i) = F[i].transpose();
  double diag = boundingBoxDiagonal(mesh.V);
  if (!(diag > 0)) throw InputError(path, 0, "all vertices coincide (zero-size surface)");
  int degenerate = 0;
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)), c = mesh.V.row(mesh.F(f, 2));
    if ((b - a).cross(c - a).norm() <= 1e-14 * diag * diag) ++degenerate;
  }
  if (degenerate == mesh.F.rows()) throw InputError(path, 0, "every face is degenerate (zero area)");
  return mesh;
}

WeaveGraph readGraphObj(const std::string& path) { return parseGraphObj(readObjBytes(path), path); }

WeaveGraph parseGraphObj(const std::string& bytes, const std::string& path) {
  if (bytes.empty()) throw InputError(path, 0, "empty file");
  LineReader reader(path, bytes);
  WeaveGraph g;
  std::vector<long> nodeLines;
  std::string_view line;
  while (reader.next(line)) {
    auto t = tokens(line);
    if (t.empty()) continue;
    const long ln = reader.lineNo();
    if (t[0] == "v") {
      g.nodes.push_back(parseVertex(t, path, ln));
      nodeLines.push_back(ln);
    } else if (t[0] == "l") {
      if (t.size() < 3) throw InputError(path, ln, "line element needs at least 2 vertices");
      long long prev = parseIndex(t[1], (long long)g.nodes.size(), true, path, ln);
      for (size_t k = 2; k < t.size(); ++k) {
        long long cur = parseIndex(t[k], (long long)g.nodes.size(), true, path, ln);
        g.edges.push_back({(int)prev, (int)cur});
        g.edgeLines.push_back(ln);
        prev = cur;
      }
    } else if (t[0] == "f") {
      throw InputError(path, ln, "face element in a graph file (is this a surface? pass it with --target)");
    }
    if ((long long)(g.nodes.size() + g.edges.size()) > kMaxElements)
      throw InputError(path, ln, "too many elements");
  }
  if (g.nodes.empty()) throw InputError(path, 0, "no vertices (is this an OBJ graph with v and l lines?)");
  if (g.edges.empty()) throw InputError(path, 0, "no edges: a weaving graph needs 'l' lines");
  validateAndMergeGraph(g, path);
  return g;
}

void validateAndMergeGraph(WeaveGraph& g, const std::string& file, double relTol) {
  const int n = (int)g.nodes.size();
  auto edgeLine = [&](size_t e) -> long { return e < g.edgeLines.size() ? g.edgeLines[e] : 0; };
  for (size_t e = 0; e < g.edges.size(); ++e)
    for (int k = 0; k < 2; ++k)
      if (g.edges[e][k] < 0 || g.edges[e][k] >= n)
        throw InputError(file, edgeLine(e), "edge refers to a missing node");
  for (int i = 0; i < n; ++i)
    if (!g.nodes[i].allFinite()) throw InputError(file, 0, "node " + std::to_string(i + 1) + " is not finite");

  // The merge distance is relative to the graph's size: the same graph in other units merges the
  // same nodes (an absolute 1e-6 merged every node of a graph a millionth of a unit across).
  double tol = 0;
  if (n > 0 && relTol > 0) {
    Eigen::Vector3d lo = g.nodes[0], hi = g.nodes[0];
    for (const auto& p : g.nodes) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
    tol = relTol * (hi - lo).norm();
  }
  // Merge nodes closer than tol: hash grid of cell size tol, each node checked against the nodes
  // of its 27 neighbouring cells (linear time; a sweep along x was quadratic for graphs in a plane
  // x = const). Cells are keyed by the floored doubles, so huge coordinates cannot overflow.
  std::vector<int> rep(n);
  std::iota(rep.begin(), rep.end(), 0);
  std::function<int(int)> find = [&](int a) {
    while (rep[a] != a) a = rep[a] = rep[rep[a]];
    return a;
  };
  struct CellHash {
    size_t operator()(const std::array<double, 3>& c) const {
      size_t h = 1469598103934665603ULL;
      for (double v : c) h = (h ^ std::hash<double>()(v)) * 1099511628211ULL;
      return h;
    }
  };
  std::unordered_map<std::array<double, 3>, std::vector<int>, CellHash> cells;
  cells.reserve(size_t(n) * 2);
  auto cellOf = [&](const Eigen::Vector3d& p) {
    if (!(tol > 0)) return std::array<double, 3>{p.x(), p.y(), p.z()};  // exact duplicates only
    return std::array<double, 3>{std::floor(p.x() / tol), std::floor(p.y() / tol), std::floor(p.z() / tol)};
  };
  for (int i = 0; i < n; ++i) {
    const std::array<double, 3> c = cellOf(g.nodes[i]);
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          auto it = cells.find({c[0] + dx, c[1] + dy, c[2] + dz});
          if (it == cells.end()) continue;
          for (int j : it->second)
            if ((g.nodes[i] - g.nodes[j]).norm() <= tol) {
              int a = find(i), b = find(j);
              if (a != b) rep[std::max(a, b)] = std::min(a, b);
            }
        }
    cells[c].push_back(i);
  }
  std::vector<int> newIndex(n, -1);
  std::vector<Eigen::Vector3d> nodes;
  for (int i = 0; i < n; ++i)
    if (find(i) == i) { newIndex[i] = (int)nodes.size(); nodes.push_back(g.nodes[i]); }
  for (int i = 0; i < n; ++i) newIndex[i] = newIndex[find(i)];

  std::map<std::pair<int, int>, size_t> seen;  // merged endpoints -> first edge joining them
  std::vector<std::array<int, 2>> edges;
  std::vector<long> lines;
  char tolText[32];
  std::snprintf(tolText, sizeof tolText, "%.3g", tol);
  auto node = [](int i) { return std::to_string(i + 1); };
  for (size_t e = 0; e < g.edges.size(); ++e) {
    int a0 = g.edges[e][0], b0 = g.edges[e][1];
    if (a0 == b0) throw InputError(file, edgeLine(e), "self-loop: edge joins node " + node(a0) + " to itself");
    int a = newIndex[a0], b = newIndex[b0];
    if (a == b)
      throw InputError(file, edgeLine(e), "zero-length edge between nodes " + node(a0) + " and " + node(b0) +
                                              " (they are closer than " + tolText + " and were merged)");
    auto key = std::minmax(a, b);
    auto [it, fresh] = seen.emplace(std::pair<int, int>{key.first, key.second}, e);
    if (!fresh) {
      const size_t f = it->second;
      const auto p0 = std::minmax(a0, b0), p1 = std::minmax(g.edges[f][0], g.edges[f][1]);
      std::string what = "duplicate edge between nodes " + node(a0) + " and " + node(b0);
      if (p0 != p1) {
        // the same edge only after merging: name the merged pair
        int moved = a0, other = a0;
        for (int x : {a0, b0})
          for (int y : {g.edges[f][0], g.edges[f][1]})
            if (x != y && newIndex[x] == newIndex[y] && moved == other) moved = x, other = y;
        what += ": the edge between nodes " + node(g.edges[f][0]) + " and " + node(g.edges[f][1]) +
                (edgeLine(f) > 0 ? " on line " + std::to_string(edgeLine(f)) : std::string()) +
                " joins the same nodes once node " + node(moved) + " is merged with node " + node(other) +
                " (closer than " + tolText + ")";
      }
      throw InputError(file, edgeLine(e), what);
    }
    edges.push_back({a, b});
    lines.push_back(edgeLine(e));
  }
  const int m = (int)nodes.size();
  std::vector<int> valence(m, 0);
  std::vector<std::vector<int>> adj(m);
  for (auto& e : edges) {
    ++valence[e[0]]; ++valence[e[1]];
    adj[e[0]].push_back(e[1]); adj[e[1]].push_back(e[0]);
  }
  for (int i = 0; i < m; ++i) {
    if (valence[i] == 0)
      throw InputError(file, 0, "node " + std::to_string(i + 1) + " is not on any edge (valence 0)");
    if (valence[i] > 4) {
      long ln = 0;
      for (size_t e = 0; e < edges.size(); ++e) if (edges[e][0] == i || edges[e][1] == i) { ln = lines[e]; break; }
      throw InputError(file, ln, "node " + std::to_string(i + 1) + " has valence " + std::to_string(valence[i]) +
                                     " (a crossing joins at most 2 ribbons: valence 1-4)");
    }
  }
  if (std::none_of(valence.begin(), valence.end(), [](int v) { return v >= 2; }))
    throw InputError(file, 0, "no crossings: every node has valence 1");
  // Connected?
  std::vector<char> vis(m, 0);
  std::queue<int> q;
  q.push(0); vis[0] = 1;
  int count = 1;
  while (!q.empty()) {
    int u = q.front(); q.pop();
    for (int v : adj[u]) if (!vis[v]) { vis[v] = 1; ++count; q.push(v); }
  }
  if (count != m)
    throw InputError(file, 0, "graph is disconnected (" + std::to_string(count) + " of " + std::to_string(m) +
                                  " nodes reachable from the first)");
  g.nodes = std::move(nodes);
  g.edges = std::move(edges);
  g.edgeLines = std::move(lines);
}

namespace {
std::string fmt(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}
}  // namespace

void writeGraphObj(const WeaveGraph& g, const std::string& path) {
  std::ostringstream os;
  os << "# weft weaving graph: " << g.nodes.size() << " nodes, " << g.edges.size() << " edges\n";
  for (auto& p : g.nodes) os << "v " << fmt(p.x()) << ' ' << fmt(p.y()) << ' ' << fmt(p.z()) << '\n';
  for (auto& e : g.edges) os << "l " << e[0] + 1 << ' ' << e[1] + 1 << '\n';
  writeFileAtomically(path, os.str());
}

void writeSurfaceObj(const TriangleMesh& m, const std::string& path) {
  std::ostringstream os;
  for (Eigen::Index i = 0; i < m.V.rows(); ++i)
    os << "v " << fmt(m.V(i, 0)) << ' ' << fmt(m.V(i, 1)) << ' ' << fmt(m.V(i, 2)) << '\n';
  for (Eigen::Index f = 0; f < m.F.rows(); ++f)
    os << "f " << m.F(f, 0) + 1 << ' ' << m.F(f, 1) + 1 << ' ' << m.F(f, 2) + 1 << '\n';
  writeFileAtomically(path, os.str());
}

std::string nonManifoldProblem(const TriangleMesh& m) {
  // edges with more than two faces
  std::map<std::pair<int, int>, int> edgeFaces;
  for (Eigen::Index f = 0; f < m.F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      auto e = std::minmax(m.F(f, k), m.F(f, (k + 1) % 3));
      if (++edgeFaces[{e.first, e.second}] == 3)
        return "non-manifold edge between vertices " + std::to_string(e.first + 1) + " and " + std::to_string(e.second + 1) +
               " (3 or more faces share it)";
    }
  // vertices whose faces form more than one fan (joined through an edge at the vertex)
  std::vector<std::vector<int>> facesOf((size_t)m.V.rows());
  for (Eigen::Index f = 0; f < m.F.rows(); ++f)
    for (int k = 0; k < 3; ++k) facesOf[(size_t)m.F(f, k)].push_back((int)f);
  for (size_t v = 0; v < facesOf.size(); ++v) {
    const auto& fs = facesOf[v];
    if (fs.size() < 2) continue;
    std::vector<int> comp(fs.size());
    std::iota(comp.begin(), comp.end(), 0);
    std::function<int(int)> find = [&](int a) { return comp[a] == a ? a : comp[a] = find(comp[a]); };
    std::map<int, int> firstByOther;  // the other end of an edge at v -> the first face using it
    for (size_t i = 0; i < fs.size(); ++i)
      for (int k = 0; k < 3; ++k) {
        const int w = m.F(fs[i], k);
        if (w == (int)v) continue;
        auto [it, fresh] = firstByOther.emplace(w, (int)i);
        if (!fresh) comp[find((int)i)] = find(it->second);
      }
    std::set<int> roots;
    for (size_t i = 0; i < fs.size(); ++i) roots.insert(find((int)i));
    if (roots.size() > 1)
      return "non-manifold vertex " + std::to_string(v + 1) + " (" + std::to_string(roots.size()) +
             " separate fans of faces meet there)";
  }
  return "";
}

double boundingBoxDiagonal(const Eigen::MatrixX3d& P) {
  if (P.rows() == 0) return 0;
  return (P.colwise().maxCoeff() - P.colwise().minCoeff()).norm();
}

}  // namespace weft
