// The design pipeline (see weft/design_pipeline.hpp).
#include "weft/design_pipeline.hpp"

#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <thread>

#include "weft/errors.hpp"
#include "weft/file_util.hpp"
#include "weft/metrics.hpp"
#include "weft/topology_design.hpp"

namespace weft {
namespace {

double now() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

nlohmann::json stageJson(const StageReport& s) {
  return {{"ran", s.ran},           {"seconds", s.seconds},     {"iterations", s.iterations},
          {"objective", s.objective}, {"sim_fit", s.simFit}, {"converged", s.converged},
          {"status", s.status}};
}

}  // namespace

std::vector<Eigen::Vector3d> ribbonSurfaceCorners(const Design& d) {
  std::vector<Eigen::Vector3d> out;
  for (const auto& r : d.ribbons) {
    const size_t ne = r.normals.size();
    if (r.points.empty() || ne == 0) continue;
    for (size_t e = 0; e < ne; ++e) {
      const Eigen::Vector3d& a = r.points[e];
      const Eigen::Vector3d& b = r.points[(e + 1) % r.points.size()];
      Eigen::Vector3d t = (b - a).normalized();
      Eigen::Vector3d d2 = r.normals[e];
      Eigen::Vector3d d1 = d2.cross(t).normalized();
      double hw = 0.5 * r.widths[e], ht = 0.5 * d.thickness;
      for (const Eigen::Vector3d* p : {&a, &b})
        for (int sw : {-1, 1})
          for (int st : {-1, 1}) out.push_back(*p + sw * hw * d1 + st * ht * d2);
    }
  }
  return out;
}

DesignRun runDesign(const DesignOptions& o, Progress* progress) {
  const double t0 = now();
  if (o.resolution < 5) throw InputError("--resolution: must be at least 5 edges per segment");
  for (auto& s : o.stages)
    if (s != "1" && s != "2" && s != "3" && s != "flip" && s != "none")
      throw InputError("--stages: unknown stage '" + s + "' (use 1, 2, 3, flip, all or none)");
  DesignRun run;
  run.threads = o.threads > 0 ? o.threads : (int)std::max(1u, std::thread::hardware_concurrency());
  if (progress) progress->report("load", -1, "reading inputs");
  run.target = std::make_shared<TriangleMesh>(readSurfaceObj(o.targetPath));
  WeaveGraph graph = readGraphObj(o.graphPath);
  run.network = std::make_shared<RibbonNetwork>(RibbonNetwork::build(graph, o.graphPath));

  TopologyDesignOptions to;
  to.resolution = o.resolution;
  Eigen::Vector3d extent = (run.target->V.colwise().maxCoeff() - run.target->V.colwise().minCoeff()).transpose();
  to.extent = extent;
  to.bboxDiagonal = extent.norm();
  double width = o.width > 0 ? o.width : run.network->medianEdgeLength() / 3.0;
  double mmPerUnit = 0;
  if (o.sizeMm > 0) mmPerUnit = o.sizeMm / extent.maxCoeff();
  else if (o.widthMm > 0) mmPerUnit = o.widthMm / width;
  else mmPerUnit = 250.0 / extent.maxCoeff();
  if (o.widthMm > 0 && o.width <= 0) width = o.widthMm / mmPerUnit;
  double thickness = o.thickness > 0 ? o.thickness : (o.thicknessMm > 0 ? o.thicknessMm / mmPerUnit : 0.07 * width);
  to.width = width;
  to.thickness = thickness;
  to.mmPerUnit = mmPerUnit;
  to.inputs = {o.targetPath, hashFile(o.targetPath), o.graphPath, hashFile(o.graphPath)};
  run.design = makeTopologyDesign(*run.network, to);

  bool wantsOptimisation = false;
  for (auto& s : o.stages) if (s != "none") wantsOptimisation = true;
  if (wantsOptimisation)
    throw InputError("--stages: the optimisation stages are not available in this build yet; use --stages none");

  if (progress) progress->report("metrics", -1, "distance to target");
  FitMetrics fit = computeFit(*run.target, ribbonSurfaceCorners(run.design), to.bboxDiagonal);
  run.design.metrics["sim_fit"] = fit.maxRelative;
  run.design.metrics["mean_fit"] = fit.meanRelative;
  run.totalSeconds = now() - t0;
  return run;
}

nlohmann::json designReportJson(const DesignRun& run) {
  const auto st = run.network->stats(run.design.resolution);
  double maxSep = 0;
  int separating = 0;
  for (auto& c : run.design.crossings) {
    maxSep = std::max(maxSep, c.separationForce);
    if (c.separationForce > 0) ++separating;
  }
  auto metric = [&](const char* k) {
    auto it = run.design.metrics.find(k);
    return it == run.design.metrics.end() ? 0.0 : it->second;
  };
  nlohmann::json j;
  j["schema"] = "weft.report/1";
  j["crossings"] = st.crossings;
  j["ribbons"] = st.ribbons;
  j["segments"] = st.segments;
  j["sim_dofs"] = st.simDofs;
  j["design_dofs"] = st.designDofs;
  j["resolution"] = run.design.resolution;
  j["threads"] = run.threads;
  j["sim_fit"] = metric("sim_fit");
  j["mean_fit"] = metric("mean_fit");
  j["max_separation_force"] = maxSep;
  j["separating_crossings"] = separating;
  j["stage1"] = stageJson(run.stage1);
  j["stage2"] = stageJson(run.stage2);
  j["stage3"] = stageJson(run.stage3);
  j["flip"] = stageJson(run.flip);
  j["total_seconds"] = run.totalSeconds;
  j["last_stage"] = run.design.stage;
  j["width"] = run.design.parameters.value("width", 0.0);
  j["thickness"] = run.design.thickness;
  j["mm_per_unit"] = run.design.mmPerUnit;
  j["over_under_conflicts"] = run.network->conflicts().size();
  return j;
}

void writeDesignOutputs(const DesignRun& run, const std::string& dir) {
  ensureOutputDir(dir);
  saveDesign(run.design, dir + "/design.json");
  writeFileAtomically(dir + "/report.json", designReportJson(run).dump(1) + "\n");
  std::ostringstream csv;
  csv << "stage,phase,seconds,objective,elastic,target,regularization,smoothing,contact,sim_fit,gradient_norm\n";
  for (auto& r : run.convergence) {
    char buf[512];
    std::snprintf(buf, sizeof buf, "%s,%s,%.6f,%.10g,%.10g,%.10g,%.10g,%.10g,%.10g,%.10g,%.6g\n", r.stage.c_str(),
                  r.phase.c_str(), r.seconds, r.objective, r.elastic, r.target, r.regularization, r.smoothing,
                  r.contact, r.simFit, r.gradientNorm);
    csv << buf;
  }
  writeFileAtomically(dir + "/convergence.csv", csv.str());
  // weave.obj: the ribbon mid-surfaces (x +- w/2 d1), per-vertex distance to the target.
  std::vector<Eigen::Vector3d> verts;
  std::ostringstream faces;
  size_t base = 1;
  for (const auto& r : run.design.ribbons) {
    const size_t np = r.points.size(), ne = r.normals.size();
    if (np == 0 || ne == 0) continue;
    std::vector<Eigen::Vector3d> d1(np, Eigen::Vector3d::Zero());
    std::vector<double> hw(np, 0);
    std::vector<int> cnt(np, 0);
    for (size_t e = 0; e < ne; ++e) {
      size_t a = e, b = (e + 1) % np;
      Eigen::Vector3d t = (r.points[b] - r.points[a]).normalized();
      Eigen::Vector3d w = r.normals[e].cross(t).normalized();
      for (size_t v : {a, b}) { d1[v] += w; hw[v] += 0.5 * r.widths[e]; ++cnt[v]; }
    }
    for (size_t v = 0; v < np; ++v) {
      Eigen::Vector3d w = d1[v].normalized() * (hw[v] / std::max(1, cnt[v]));
      verts.push_back(r.points[v] - w);
      verts.push_back(r.points[v] + w);
    }
    for (size_t e = 0; e < ne; ++e) {
      size_t a = base + 2 * e, b = base + 2 * ((e + 1) % np);
      faces << "f " << a << ' ' << a + 1 << ' ' << b + 1 << '\n' << "f " << a << ' ' << b + 1 << ' ' << b << '\n';
    }
    base += 2 * np;
  }
  std::vector<double> dist = distancesToSurface(*run.target, verts);
  double diag = run.design.bboxDiagonal > 0 ? run.design.bboxDiagonal : 1;
  std::ostringstream os;
  os << "# weft weave: ribbon mid-surfaces; v x y z r g b (colour = distance / bbox diagonal, 0 .. 0.01)\n"
     << "# 'vd' lines give each vertex's distance to the target in model units\n";
  for (size_t i = 0; i < verts.size(); ++i) {
    double u = std::min(1.0, dist[i] / diag / 0.01);
    char buf[160];
    std::snprintf(buf, sizeof buf, "v %.9g %.9g %.9g %.3f %.3f %.3f\n", verts[i].x(), verts[i].y(), verts[i].z(), u,
                  0.2 + 0.5 * (1 - u), 1 - u);
    os << buf;
  }
  for (size_t i = 0; i < verts.size(); ++i) {
    char buf[48];
    std::snprintf(buf, sizeof buf, "vd %.9g\n", dist[i]);
    os << buf;
  }
  os << faces.str();
  writeFileAtomically(dir + "/weave.obj", os.str());
}

}  // namespace weft
