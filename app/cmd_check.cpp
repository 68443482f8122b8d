// `weft check`: physical checks of a finished design beyond the paper's pipeline (docs/sim.md §9):
// stability of the weave on its own (the smallest eigenvalues of the elastic Hessian, rigid motions
// removed, a verdict and the softest mode shape) and, with --gravity, the sag under self-weight
// with supports. The design's equilibrium was computed with a weak attraction to the target; the
// check first relaxes it without any (one crossing pinned against rigid drift).
#include <algorithm>
#include <cmath>
#include <memory>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "weft/analysis/design_model.hpp"
#include "weft/analysis/gravity.hpp"
#include "weft/analysis/stability.hpp"
#include "weft/design.hpp"
#include "weft/errors.hpp"
#include "weft/file_util.hpp"
#include "weft/sim/equilibrium.hpp"

namespace weft::app {

namespace {

struct CheckArgs {
  std::string design, graph, json, modeObj, sagObj, sagDesign;
  int modes = 4, threads = 1;
  double modeAmplitude = 0.05;
  bool gravity = false, straight = false;
  std::string density = "1380kg/m3", support = "bottom", young, up = "y";
};

// "1380kg/m3", "1.38g/cm3" (also with ^3); a bare number is kg/m^3.
double parseDensity(const std::string& text) {
  size_t pos = 0;
  double v = 0;
  try {
    v = std::stod(text, &pos);
  } catch (const std::exception&) {
    throw InputError("--density: expected a number with kg/m3 or g/cm3, got '" + text + "'");
  }
  std::string unit = text.substr(pos);
  if (unit == "" || unit == "kg/m3" || unit == "kg/m^3") {
  } else if (unit == "g/cm3" || unit == "g/cm^3") v *= 1000;
  else throw InputError("--density: unknown unit '" + unit + "' (kg/m3 or g/cm3)");
  if (!(v > 0) || !std::isfinite(v)) throw InputError("--density: must be positive");
  return v;
}

// "2.5GPa", "2000MPa", "2e9Pa"; a bare number is MPa (the unit the design's E is read in). Pa.
double parseYoung(const std::string& text) {
  size_t pos = 0;
  double v = 0;
  try {
    v = std::stod(text, &pos);
  } catch (const std::exception&) {
    throw InputError("--young: expected a number with Pa, kPa, MPa or GPa, got '" + text + "'");
  }
  std::string unit = text.substr(pos);
  if (unit == "Pa") {
  } else if (unit == "kPa") v *= 1e3;
  else if (unit == "MPa" || unit == "") v *= 1e6;
  else if (unit == "GPa") v *= 1e9;
  else throw InputError("--young: unknown unit '" + unit + "' (Pa, kPa, MPa, GPa)");
  if (!(v > 0) || !std::isfinite(v)) throw InputError("--young: must be positive");
  return v;
}

Eigen::Vector3d parseUp(const std::string& text) {
  std::string t = text;
  double sign = 1;
  if (!t.empty() && (t[0] == '-' || t[0] == '+')) {
    sign = t[0] == '-' ? -1 : 1;
    t = t.substr(1);
  }
  if (t == "x") return sign * Eigen::Vector3d::UnitX();
  if (t == "y") return sign * Eigen::Vector3d::UnitY();
  if (t == "z") return sign * Eigen::Vector3d::UnitZ();
  throw InputError("--up: expected x, y, z, -x, -y or -z, got '" + text + "'");
}

nlohmann::json stabilityJson(const analysis::StabilityResult& r, const analysis::StabilityOptions& o) {
  return {{"verdict", r.verdict},
          {"converged", r.converged},
          {"status", r.status},
          {"eigenvalues", r.eigenvalues},
          {"relative", r.relative},
          {"scale", r.scale},
          {"thresholds", {{"unstable_below", -o.unstableBelow}, {"marginal_below", o.marginalBelow}}},
          {"rigid_modes_removed", r.rigidModesRemoved},
          {"rigid_residual", r.rigidResidual},
          {"gradient_norm", r.gradientNorm},
          {"shift", r.shift},
          {"factorizations", r.factorizations},
          {"iterations", r.iterations},
          {"operator_applications", r.operatorApplications},
          {"seconds", r.seconds}};
}

void printStability(const char* what, const analysis::StabilityResult& r) {
  std::printf("%s: %s", what, r.verdict.empty() ? r.status.c_str() : r.verdict.c_str());
  if (!r.eigenvalues.empty()) {
    std::printf("; smallest eigenvalues%s", r.rigidModesRemoved ? " (rigid motions removed)" : "");
    for (double l : r.eigenvalues) std::printf(" %.4g", l);
    std::printf("; lambda_min / scale %.3g (scale %.4g)", r.relative.front(), r.scale);
  }
  std::printf("; %.2f s\n", r.seconds);
}

int runCheck(const CheckArgs& a) {
  requireInputFile(a.design);
  if (a.modes < 1 || a.modes > 50) throw InputError("--modes: expected 1..50");
  if (!(a.modeAmplitude > 0 && a.modeAmplitude <= 1)) throw InputError("--mode-amplitude: expected a fraction in (0, 1]");
  if (a.threads < 1 || a.threads > 256) throw InputError("--threads: expected 1..256");
  const double density = a.gravity ? parseDensity(a.density) : 0;
  const Eigen::Vector3d up = parseUp(a.up);
  Design design = loadDesign(a.design);
  const std::string graphPath = analysis::resolveDesignGraph(design, a.design, a.graph);
  auto model = analysis::rebuildDesignModel(design, graphPath, a.design, a.threads, a.straight);
  sim::WeaveModel& m = *model;
  const double diag = design.bboxDiagonal > 0 ? design.bboxDiagonal : 1;
  const double mm = design.mmPerUnit;

  // relax without the target attraction (one crossing pinned against rigid drift)
  const analysis::Relaxation rx = analysis::relaxWithoutAttraction(m);
  const sim::EquilibriumResult& relax = rx.solve;
  const double maxMove = rx.maxMove;
  const int pin = rx.pinnedCrossing;
  if (a.straight) std::printf("check: straight strips on the graph of the design (zero rest curvature)\n");
  std::printf("check: %s: %d DoFs; relaxed without the target attraction: %s in %d iterations, |g| %.2g, max move %.3g mm\n",
              a.design.c_str(), m.numSimDofs(), relax.status.c_str(), relax.iterations, relax.gradientNorm, maxMove * mm);

  nlohmann::json j;
  j["schema"] = "weft.check/1";
  j["design"] = a.design;
  j["graph"] = graphPath;
  j["sim_dofs"] = m.numSimDofs();
  j["straight_strips"] = a.straight;
  j["mm_per_unit"] = mm;
  j["bbox_diagonal"] = diag;
  j["relaxation"] = {{"converged", relax.converged}, {"status", relax.status}, {"iterations", relax.iterations},
                     {"gradient_norm", relax.gradientNorm}, {"pinned_crossing", pin},
                     {"max_move_mm", maxMove * mm}, {"max_move_relative", maxMove / diag}};

  analysis::StabilityOptions so;
  so.modes = a.modes;
  const analysis::StabilityResult st = analysis::analyzeStability(m, so);
  printStability("stability", st);
  j["stability"] = stabilityJson(st, so);
  // a state the relaxation did not bring to equilibrium is still moving: its eigenvalues describe
  // that state, not a rest shape (the rigid basis is not exactly null there either)
  j["stability"]["at_equilibrium"] = relax.converged;
  if (!relax.converged)
    std::printf("note: the relaxation did not converge (%s): the eigenvalues are those of a state still moving\n",
                relax.status.c_str());

  // everything to write is staged and committed at the end (nothing half-written)
  FileSetWriter files;
  if (!a.modeObj.empty()) {
    if (st.modes.empty()) throw InputError("--mode-obj: no mode computed (" + st.status + ")");
    sim::WeaveModel shown = analysis::displacedAlong(m, st.modes.front(), a.modeAmplitude * diag);
    Design md = analysis::designAtModelState(design, shown);
    char head[256];
    std::snprintf(head, sizeof head, "weft check: softest mode, lambda = %.6g (%s), largest move %.3g mm = %.3g x bbox diagonal",
                  st.eigenvalues.front(), st.verdict.c_str(), a.modeAmplitude * diag * mm, a.modeAmplitude);
    files.add(a.modeObj, analysis::ribbonSurfaceObj(md, head));
    j["stability"]["mode_obj"] = a.modeObj;
  }

  if (a.gravity) {
    const double youngPa = a.young.empty() ? design.youngModulus * 1e6 : parseYoung(a.young);
    const double c = analysis::gravityLoadPerVolume(density, mm, youngPa, m.material().youngModulus);
    const std::vector<int> supports = analysis::supportCrossings(m, a.support, up);
    if (supports.empty()) throw InputError("--support: selects no crossing");
    sim::WeaveModel loaded = m;
    const Eigen::VectorXd f = analysis::gravityForce(loaded, c, up);
    analysis::LoadedSolveOptions lo;
    lo.fixedVariables = analysis::crossingPositionDofs(loaded, supports);
    const analysis::LoadedSolveResult lr = analysis::solveLoadedEquilibrium(loaded, f, lo);
    const std::vector<double> sag = analysis::vertexDisplacements(m, loaded);
    double maxSag = 0, maxDrop = 0;
    int k = 0;
    for (int s = 0; s < m.numSegments(); ++s)
      for (size_t v = 0; v < m.segmentPoints(s).size(); ++v, ++k) {
        maxSag = std::max(maxSag, sag[k]);
        maxDrop = std::max(maxDrop, (m.segmentPoints(s)[v] - loaded.segmentPoints(s)[v]).dot(up.normalized()));
      }
    double volume = 0;
    const Eigen::VectorXd vol = analysis::lumpedVolume(m);
    for (int i = 0; i < vol.size(); i += 1) volume += vol[i];
    volume /= 3;  // each lumped volume sits on three components
    const double massG = density * volume * std::pow(mm / 1000, 3) * 1000;
    std::printf("gravity: %.0f kg/m3, E %.3g GPa, support %s (%zu crossings), weight %.3g g: %s in %d iterations; "
                "max sag %.3g mm (%.3g x bbox diagonal), max drop %.3g mm\n",
                density, youngPa / 1e9, a.support.c_str(), supports.size(), massG, lr.status.c_str(), lr.iterations,
                maxSag * mm, maxSag / diag, maxDrop * mm);
    j["gravity"] = {{"density_kg_m3", density}, {"young_pa", youngPa}, {"up", {up.x(), up.y(), up.z()}},
                    {"support", a.support}, {"support_crossings", supports}, {"mass_g", massG},
                    {"converged", lr.converged}, {"status", lr.status}, {"iterations", lr.iterations},
                    {"gradient_norm", lr.gradientNorm}, {"load_norm", lr.loadNorm},
                    {"max_sag_mm", maxSag * mm}, {"max_sag_relative", maxSag / diag}, {"max_drop_mm", maxDrop * mm},
                    {"seconds", lr.seconds}};
    // the sagged weave's stability with the supports held
    analysis::StabilityOptions lso;
    lso.modes = a.modes;
    lso.fixedVariables = lo.fixedVariables;
    const analysis::StabilityResult ls = analysis::analyzeStability(loaded, lso);
    printStability("stability under self-weight (supports held)", ls);
    j["gravity"]["stability"] = stabilityJson(ls, lso);
    Design sd = analysis::designAtModelState(design, loaded);
    sd.metrics["max_sag_mm"] = maxSag * mm;
    sd.metrics["max_sag_relative"] = maxSag / diag;
    sd.stage = "gravity";
    sd.parameters["gravity"] = {{"density_kg_m3", density}, {"young_pa", youngPa}, {"support", a.support}};
    if (!a.sagDesign.empty()) {
      files.add(a.sagDesign, designJsonText(sd));
      j["gravity"]["sag_design"] = a.sagDesign;
    }
    if (!a.sagObj.empty()) {
      char head[160];
      std::snprintf(head, sizeof head, "weft check --gravity: sagged weave, max sag %.3g mm", maxSag * mm);
      files.add(a.sagObj, analysis::ribbonSurfaceObj(sd, head));
      j["gravity"]["sag_obj"] = a.sagObj;
    }
  }
  if (!a.json.empty()) files.add(a.json, j.dump(1) + "\n");
  files.commit();
  return 0;
}

}  // namespace

void addCheckCommand(CLI::App& app, CommandRunner& run) {
  auto* sub = app.add_subcommand("check", "Physical checks of a design: stability (smallest eigenvalues, softest mode) and sag under self-weight");
  auto a = std::make_shared<CheckArgs>();
  sub->add_option("design", a->design, "design.json of weft design")->required();
  sub->add_option("--graph", a->graph, "The design's graph (default: inputs.graph, as written or next to the design)");
  sub->add_option("--json", a->json, "Write the check report (JSON) here");
  sub->add_option("--modes", a->modes, "Smallest eigenvalues to compute")->capture_default_str();
  sub->add_option("--mode-obj", a->modeObj, "Write the weave deformed along the softest mode (ribbon mid-surfaces, OBJ)");
  sub->add_option("--mode-amplitude", a->modeAmplitude, "Largest move of the drawn mode, as a fraction of the bbox diagonal")
      ->capture_default_str();
  sub->add_flag("--straight", a->straight,
                "Check the weave of straight strips on the same graph instead (zero rest curvature, rest lengths from the "
                "graph; relaxed from straight segments)");
  sub->add_flag("--gravity", a->gravity, "Also solve the equilibrium under self-weight with --support held");
  sub->add_option("--density", a->density, "Ribbon material density (kg/m3 or g/cm3; PETE 1380kg/m3)")->capture_default_str();
  sub->add_option("--young", a->young, "Young's modulus (Pa, MPa, GPa; default: the design's E read in MPa)");
  sub->add_option("--support", a->support, "Held crossings: bottom, top (the lowest / highest band) or ids:1,2,3")
      ->capture_default_str();
  sub->add_option("--up", a->up, "Up direction of the model: x, y, z, -x, -y, -z")->capture_default_str();
  sub->add_option("--sag-obj", a->sagObj, "Write the sagged weave (ribbon mid-surfaces, OBJ)");
  sub->add_option("--sag-design", a->sagDesign, "Write the sagged state as a design.json (render it with weft render)");
  sub->add_option("--threads", a->threads, "Threads of the model assembly")->capture_default_str();
  sub->callback([a, &run]() { run = [a]() { return runCheck(*a); }; });
}

}  // namespace weft::app
