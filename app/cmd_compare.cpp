// `weft compare`: a scan of the built weave against the design (docs/sim.md §9.3): rigid
// registration (global start + point-to-plane ICP), then the paper's scan fit (max distance / bbox
// diagonal), mean and 95th percentile, overall and per ribbon; optionally the registered scan as a
// PLY coloured by deviation.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "commands.hpp"
#include "weft/analysis/scan_compare.hpp"
#include "weft/design.hpp"
#include "weft/errors.hpp"
#include "weft/file_util.hpp"

namespace weft::app {

namespace {

struct CompareArgs {
  std::string design, scan, json, registered, scanUnits = "mm";
};

// Deviation ramp (dark blue -> teal -> yellow), t in [0, 1].
void ramp(double t, int& r, int& g, int& b) {
  t = std::clamp(t, 0.0, 1.0);
  const double c[3][3] = {{68, 1, 84}, {33, 145, 140}, {253, 231, 37}};
  const int k = t < 0.5 ? 0 : 1;
  const double u = t < 0.5 ? 2 * t : 2 * t - 1;
  r = (int)std::lround(c[k][0] + u * (c[k + 1][0] - c[k][0]));
  g = (int)std::lround(c[k][1] + u * (c[k + 1][1] - c[k][1]));
  b = (int)std::lround(c[k][2] + u * (c[k + 1][2] - c[k][2]));
}

int runCompare(const CompareArgs& a) {
  requireInputFile(a.design);
  requireInputFile(a.scan);
  Design design = loadDesign(a.design);
  if (design.ribbons.empty()) throw InputError(a.design, 0, "the design has no ribbons");
  double toModel = 1;  // scan units -> model units
  if (a.scanUnits == "mm") toModel = 1 / design.mmPerUnit;
  else if (a.scanUnits == "cm") toModel = 10 / design.mmPerUnit;
  else if (a.scanUnits == "m") toModel = 1000 / design.mmPerUnit;
  else if (a.scanUnits == "in") toModel = 25.4 / design.mmPerUnit;
  else if (a.scanUnits != "model") throw InputError("--scan-units: expected mm, cm, m, in or model, got '" + a.scanUnits + "'");
  std::vector<Eigen::Vector3d> scan = analysis::readScanPoints(a.scan);
  for (auto& p : scan) p *= toModel;
  const analysis::ScanCompareResult r = analysis::compareScan(design, scan);
  const double mm = design.mmPerUnit, diag = r.diagonal;
  std::printf("compare: %s vs %s: %zu scan points, registered in %d ICP iterations (start %d), rms %.3g mm\n",
              a.scan.c_str(), a.design.c_str(), scan.size(), r.iterations, r.bestStart, r.rms * mm);
  std::printf("scan fit %.4f (max %.3g mm), mean %.4f (%.3g mm), 95th percentile %.4f (%.3g mm) of the bbox diagonal\n",
              r.max / diag, r.max * mm, r.mean / diag, r.mean * mm, r.p95 / diag, r.p95 * mm);
  std::printf("%-8s %8s %10s %10s %10s\n", "ribbon", "points", "max mm", "mean mm", "p95 mm");
  nlohmann::json ribbons = nlohmann::json::array();
  for (const auto& rd : r.ribbons) {
    std::printf("%-8s %8d %10.3f %10.3f %10.3f\n", rd.label.c_str(), rd.points, rd.max * mm, rd.mean * mm, rd.p95 * mm);
    ribbons.push_back({{"ribbon", rd.ribbon}, {"label", rd.label}, {"points", rd.points}, {"max_mm", rd.max * mm},
                       {"mean_mm", rd.mean * mm}, {"p95_mm", rd.p95 * mm}, {"scan_fit", rd.max / diag}});
  }
  nlohmann::json j;
  j["schema"] = "weft.compare/1";
  j["design"] = a.design;
  j["scan"] = a.scan;
  j["scan_points"] = scan.size();
  j["scan_units"] = a.scanUnits;
  j["bbox_diagonal"] = diag;
  j["mm_per_unit"] = mm;
  j["scan_fit"] = r.max / diag;
  j["mean_fit"] = r.mean / diag;
  j["p95_fit"] = r.p95 / diag;
  j["max_mm"] = r.max * mm;
  j["mean_mm"] = r.mean * mm;
  j["p95_mm"] = r.p95 * mm;
  j["registration"] = {{"rotation", {r.rotation(0, 0), r.rotation(0, 1), r.rotation(0, 2), r.rotation(1, 0), r.rotation(1, 1),
                                     r.rotation(1, 2), r.rotation(2, 0), r.rotation(2, 1), r.rotation(2, 2)}},
                       {"translation_model_units", {r.translation.x(), r.translation.y(), r.translation.z()}},
                       {"iterations", r.iterations}, {"start", r.bestStart}, {"rms_mm", r.rms * mm}};
  j["ribbons"] = ribbons;
  FileSetWriter files;
  if (!a.registered.empty()) {
    std::ostringstream os;
    os << "ply\nformat ascii 1.0\ncomment weft compare: scan registered to " << a.design
       << " (model units), coloured by distance (0 .. 95th percentile x 2)\nelement vertex " << scan.size()
       << "\nproperty double x\nproperty double y\nproperty double z\nproperty uchar red\nproperty uchar green\n"
          "property uchar blue\nproperty float quality\nend_header\n";
    const double top = std::max(2 * r.p95, 1e-300);
    for (size_t i = 0; i < scan.size(); ++i) {
      const Eigen::Vector3d p = r.rotation * scan[i] + r.translation;
      int cr, cg, cb;
      ramp(r.distances[i] / top, cr, cg, cb);
      os << p.x() << ' ' << p.y() << ' ' << p.z() << ' ' << cr << ' ' << cg << ' ' << cb << ' ' << r.distances[i] * mm << '\n';
    }
    files.add(a.registered, os.str());
    j["registered"] = a.registered;
  }
  if (!a.json.empty()) files.add(a.json, j.dump(1) + "\n");
  files.commit();
  return 0;
}

}  // namespace

void addCompareCommand(CLI::App& app, CommandRunner& run) {
  auto* sub = app.add_subcommand("compare", "Register a scan of the built weave to the design and measure its deviation (scan fit)");
  auto a = std::make_shared<CompareArgs>();
  sub->add_option("design", a->design, "design.json of weft design")->required();
  sub->add_option("--scan", a->scan, "The scan: PLY (ascii or binary) or OBJ; its vertices are used")->required();
  sub->add_option("--scan-units", a->scanUnits, "Units of the scan: mm, cm, m, in or model")->capture_default_str();
  sub->add_option("--json", a->json, "Write the comparison report (JSON) here");
  sub->add_option("--registered", a->registered, "Write the registered scan as a PLY coloured by deviation (quality = mm)");
  sub->callback([a, &run]() { run = [a]() { return runCompare(*a); }; });
}

}  // namespace weft::app
