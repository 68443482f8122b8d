// Rebuilding a saved design's simulation for the physical checks (see weft/analysis/design_model.hpp).
// The model is set up as design_edit.cpp's rebuild (material, density-based widths, p, frames, x)
// except that no attraction is set: the checks study the weave on its own.
#include "weft/analysis/design_model.hpp"

#include <algorithm>
#include <filesystem>
#include <sstream>

#include "weft/errors.hpp"
#include "weft/ribbon_network.hpp"

namespace weft::analysis {

namespace fs = std::filesystem;

std::string resolveDesignGraph(const Design& d, const std::string& designPath, const std::string& flag) {
  std::string path;
  std::error_code ec;
  if (!flag.empty()) {
    if (!fs::is_regular_file(flag, ec)) throw InputError(flag, 0, "graph file not found");
    path = flag;
  } else {
    if (d.inputs.graph.empty()) throw InputError(designPath, 0, "the design names no graph file (give it with --graph G.obj)");
    if (fs::is_regular_file(d.inputs.graph, ec)) path = d.inputs.graph;
    else {
      fs::path rel = fs::path(designPath).parent_path() / d.inputs.graph;
      if (fs::is_regular_file(rel, ec)) path = rel.string();
    }
    if (path.empty())
      throw InputError(designPath, 0, "graph file '" + d.inputs.graph + "' not found (give it with --graph G.obj)");
  }
  if (!d.inputs.graphHash.empty() && hashFile(path) != d.inputs.graphHash)
    throw InputError(path, 0, "graph file changed since the design was made (hash mismatch)");
  return path;
}

std::unique_ptr<sim::WeaveModel> rebuildDesignModel(const Design& d, const std::string& graphPath,
                                                    const std::string& designPath, int threads, bool straightStrips) {
  if (d.p.empty() || d.x.empty() || d.crossings.empty())
    throw InputError(designPath, 0, "the design has no optimised state (run weft design with stage I first)");
  WeaveGraph graph = readGraphObj(graphPath);
  RibbonNetwork net = RibbonNetwork::build(graph, graphPath);
  if (net.crossings().size() != d.crossings.size())
    throw InputError(graphPath, 0, "graph does not match the design (crossing count)");
  for (size_t c = 0; c < d.crossings.size(); ++c) net.crossings()[c].type = static_cast<CrossingType>(d.crossings[c].type);
  const auto& P = d.parameters;
  sim::WeaveMaterial mat;
  mat.youngModulus = d.youngModulus;
  mat.poisson = d.poisson;
  mat.width = P.value("width", 0.0);
  mat.thickness = d.thickness;
  if (!(mat.width > 0) || !(mat.thickness > 0))
    throw InputError(designPath, 0, "the design has no ribbon width/thickness in its parameters");
  auto m = std::make_unique<sim::WeaveModel>(net, d.resolution, mat);
  m->setThreads(threads);
  if (P.value("variable_width", false)) {
    double s0 = 1, s1 = 1;
    if (P.contains("width_scale")) s0 = P["width_scale"][0], s1 = P["width_scale"][1];
    sim::applyDensityBasedWidths(*m, s0, s1);
  }
  if ((int)d.p.size() != m->numDesignDofs() || (int)d.x.size() != m->numSimDofs())
    throw InputError(designPath, 0,
                     "the design's state does not match its graph at resolution " + std::to_string(d.resolution));
  if (straightStrips) return m;
  m->setDesign(Eigen::Map<const Eigen::VectorXd>(d.p.data(), (Eigen::Index)d.p.size()));
  try {
    if (!d.sourceFrames.empty()) m->setSourceFrames(d.sourceFrames);
  } catch (const std::invalid_argument&) {
    throw InputError(designPath, 0, "source_frames do not match this graph and resolution");
  }
  m->setDoFs(Eigen::Map<const Eigen::VectorXd>(d.x.data(), (Eigen::Index)d.x.size()));
  return m;
}

Design designAtModelState(const Design& before, const sim::WeaveModel& m) {
  Design d = before;
  d.ribbons = m.extractRibbons();
  for (int c = 0; c < m.numCrossings() && c < (int)d.crossings.size(); ++c) {
    d.crossings[c].position = m.crossingPosition(c);
    d.crossings[c].normal = m.crossingNormal(c);
  }
  const auto& x = m.getDoFs();
  const auto& p = m.getDesign();
  d.x.assign(x.data(), x.data() + x.size());
  d.p.assign(p.data(), p.data() + p.size());
  d.sourceFrames = m.sourceFrames();
  return d;
}

std::string ribbonSurfaceObj(const Design& design, const std::string& header) {
  std::ostringstream os;
  if (!header.empty()) {
    std::istringstream in(header);
    for (std::string line; std::getline(in, line);) os << "# " << line << '\n';
  }
  size_t base = 1;
  for (const auto& r : design.ribbons) {
    const size_t np = r.points.size(), ne = r.normals.size();
    if (np < 2 || ne == 0) continue;
    os << "o " << (r.label.empty() ? "R" + std::to_string(r.id + 1) : r.label) << '\n';
    std::vector<Eigen::Vector3d> d1(np, Eigen::Vector3d::Zero());
    std::vector<double> hw(np, 0);
    std::vector<int> cnt(np, 0);
    for (size_t e = 0; e < ne; ++e) {
      size_t a = e, b = (e + 1) % np;
      Eigen::Vector3d t = (r.points[b] - r.points[a]).normalized();
      Eigen::Vector3d w = r.normals[e].cross(t).normalized();
      double width = e < r.widths.size() ? r.widths[e] : 0;
      for (size_t v : {a, b}) {
        d1[v] += w;
        hw[v] += 0.5 * width;
        ++cnt[v];
      }
    }
    for (size_t v = 0; v < np; ++v) {
      Eigen::Vector3d w = d1[v].normalized() * (hw[v] / std::max(1, cnt[v]));
      Eigen::Vector3d a = r.points[v] - w, b = r.points[v] + w;
      os << "v " << a.x() << ' ' << a.y() << ' ' << a.z() << '\n' << "v " << b.x() << ' ' << b.y() << ' ' << b.z() << '\n';
    }
    for (size_t e = 0; e < ne; ++e) {
      size_t a = base + 2 * e, b = base + 2 * ((e + 1) % np);
      os << "f " << a << ' ' << a + 1 << ' ' << b + 1 << '\n' << "f " << a << ' ' << b + 1 << ' ' << b << '\n';
    }
    base += 2 * np;
  }
  return os.str();
}

TriangleMesh ribbonSurfaceMesh(const Design& design) {
  std::vector<Eigen::Vector3d> V;
  std::vector<Eigen::Vector3i> F;
  for (const auto& r : design.ribbons) {
    const size_t np = r.points.size(), ne = r.normals.size();
    if (np < 2 || ne == 0) continue;
    const int base = (int)V.size();
    std::vector<Eigen::Vector3d> d1(np, Eigen::Vector3d::Zero());
    std::vector<double> hw(np, 0);
    std::vector<int> cnt(np, 0);
    for (size_t e = 0; e < ne; ++e) {
      size_t a = e, b = (e + 1) % np;
      Eigen::Vector3d w = r.normals[e].cross((r.points[b] - r.points[a]).normalized()).normalized();
      for (size_t v : {a, b}) {
        d1[v] += w;
        hw[v] += 0.5 * (e < r.widths.size() ? r.widths[e] : 0);
        ++cnt[v];
      }
    }
    for (size_t v = 0; v < np; ++v) {
      Eigen::Vector3d w = d1[v].normalized() * (hw[v] / std::max(1, cnt[v]));
      V.push_back(r.points[v] - w);
      V.push_back(r.points[v] + w);
    }
    for (size_t e = 0; e < ne; ++e) {
      const int a = base + 2 * (int)e, b = base + 2 * (int)((e + 1) % np);
      F.emplace_back(a, a + 1, b + 1);
      F.emplace_back(a, b + 1, b);
    }
  }
  TriangleMesh mesh;
  mesh.V.resize((Eigen::Index)V.size(), 3);
  mesh.F.resize((Eigen::Index)F.size(), 3);
  for (size_t i = 0; i < V.size(); ++i) mesh.V.row((Eigen::Index)i) = V[i].transpose();
  for (size_t i = 0; i < F.size(); ++i) mesh.F.row((Eigen::Index)i) = F[i].transpose();
  return mesh;
}

Relaxation relaxWithoutAttraction(sim::WeaveModel& m) {
  Relaxation r;
  if (m.numCrossings() == 0) return r;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (int c = 0; c < m.numCrossings(); ++c) centre += m.crossingPosition(c);
  centre /= m.numCrossings();
  int pin = 0;
  for (int c = 1; c < m.numCrossings(); ++c)
    if ((m.crossingPosition(c) - centre).norm() < (m.crossingPosition(pin) - centre).norm()) pin = c;
  std::vector<std::vector<Eigen::Vector3d>> before;
  for (int s = 0; s < m.numSegments(); ++s) before.push_back(m.segmentPoints(s));
  sim::EquilibriumOptions eo;
  for (int k = 0; k < 6; ++k) eo.fixedVariables.push_back(m.crossingDofOffset(pin) + k);
  r.solve = sim::solveEquilibrium(m, eo);
  r.pinnedCrossing = pin;
  for (int s = 0; s < m.numSegments(); ++s)
    for (size_t v = 0; v < before[s].size(); ++v) r.maxMove = std::max(r.maxMove, (m.segmentPoints(s)[v] - before[s][v]).norm());
  return r;
}

std::vector<Eigen::Vector3d> designCentrelinePoints(const Design& design) {
  std::vector<Eigen::Vector3d> out;
  for (const auto& r : design.ribbons) out.insert(out.end(), r.points.begin(), r.points.end());
  return out;
}

}  // namespace weft::analysis
