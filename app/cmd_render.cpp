// `weft render` (one image, or a turntable series, of a woven design) and `weft guide` (the
// step-by-step weaving guide: step-NNN.png, cover.png, guide.pdf). Both run headless through
// OSMesa; see render/include/weft/render/*.hpp for what is drawn and docs/render.md.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "weft/analysis/design_model.hpp"
#include "weft/analysis/stability.hpp"
#include "weft/design.hpp"
#include "weft/errors.hpp"
#include "weft/file_util.hpp"
#include "weft/mesh_io.hpp"
#include "weft/render/gl_backend.hpp"
#include "weft/render/guide.hpp"
#include "weft/render/render_design.hpp"

namespace weft::app {

namespace {

namespace fs = std::filesystem;

struct RenderArgs {
  std::string design, out, image = "1920x1080", color = "ribbon", view = "iso", target;
  int turntable = 0, samples = 4;
  int vibrationMode = 0;  // --mode K: draw the weave moved along its K-th softest mode (weft check)
  double zoom = 1;
  bool showTarget = false, labels = false, noLegend = false;
};

struct GuideArgs {
  std::string design, out, fab, image = "1600x1200", title;
};

void parseImageSize(const std::string& text, int& w, int& h) {
  double dw = 0, dh = 0;
  parseSize2("--image", text, dw, dh);
  if (dw != std::floor(dw) || dh != std::floor(dh) || dw < 16 || dh < 16 || dw > 8192 || dh > 8192)
    throw InputError("--image: expected whole pixel sizes between 16 and 8192, got '" + text + "'");
  w = static_cast<int>(dw);
  h = static_cast<int>(dh);
}

// The design's target: --target if given, else inputs.target as written or relative to the design.
std::string resolveTarget(const std::string& flag, const Design& d, const std::string& designPath) {
  if (!flag.empty()) {
    requireInputFile(flag);
    return flag;
  }
  if (d.inputs.target.empty()) return "";
  std::error_code ec;
  if (fs::is_regular_file(d.inputs.target, ec)) return d.inputs.target;
  fs::path rel = fs::path(designPath).parent_path() / d.inputs.target;
  if (fs::is_regular_file(rel, ec)) return rel.string();
  return "";
}

int runRender(const RenderArgs& a) {
  requireInputFile(a.design);
  int w = 0, h = 0;
  parseImageSize(a.image, w, h);
  render::ColorMode mode = render::parseColorMode(a.color);
  render::ViewDirection view = render::namedView(a.view);
  if (a.turntable < 0 || a.turntable > 3600) throw InputError("--turntable: expected 0..3600 frames");
  if (a.samples < 1 || a.samples > 16) throw InputError("--samples: expected 1..16");
  Design design = loadDesign(a.design);
  if (design.ribbons.empty()) throw InputError(a.design, 0, "the design has no ribbons");
  std::string targetPath = resolveTarget(a.target, design, a.design);
  refuseToReplaceInput(a.out, {a.design, targetPath}, "--out");
  TriangleMesh target;
  bool haveTarget = false;
  std::string modeTitle;
  if (a.vibrationMode > 0) {
    // the mode shape, coloured by the distance from the weave at rest (drawn translucent)
    analysis::DesignModeShape ms = analysis::designModeShape(design, a.design, "", a.vibrationMode);
    target = analysis::ribbonSurfaceMesh(ms.reference);
    haveTarget = true;
    design = ms.deformed;
    mode = render::ColorMode::Distance;
    char buf[160];
    std::snprintf(buf, sizeof buf, "mode %d: lambda = %.4g (%s)", a.vibrationMode,
                  ms.stability.eigenvalues[a.vibrationMode - 1], ms.stability.verdict.c_str());
    modeTitle = buf;
  } else if ((mode == render::ColorMode::Distance || a.showTarget)) {
    if (targetPath.empty())
      throw InputError(a.design, 0,
                       "target surface '" + design.inputs.target + "' not found (give it with --target S.obj)");
    target = readSurfaceObj(targetPath);
    haveTarget = true;
    // distances to another target than the design's are meaningless: the same content or refuse
    const std::string now = hashFile(targetPath);
    if (!design.inputs.targetHash.empty() && now != design.inputs.targetHash)
      throw InputError(a.design, 0,
                       "the design was made for the target " + design.inputs.target + " (hash " +
                           design.inputs.targetHash + "), but " + targetPath + " has hash " + now +
                           " (changed since, or another surface); give the design's target with --target");
  }
  fs::path outPath(a.out);
  if (!outPath.parent_path().empty()) {
    std::error_code ec;
    fs::create_directories(outPath.parent_path(), ec);
  }

  auto backend = render::createHeadlessBackend();
  render::Renderer renderer(*backend);
  render::DesignRenderOptions opt;
  opt.width = w;
  opt.height = h;
  opt.samples = a.samples;
  opt.color = mode;
  opt.view = view;
  opt.target = haveTarget ? &target : nullptr;
  opt.showTarget = a.showTarget || a.vibrationMode > 0;
  if (!modeTitle.empty()) opt.title = modeTitle;
  opt.ribbonLabels = a.labels;
  opt.legend = !a.noLegend;
  if (!(a.zoom >= 0.1 && a.zoom <= 100)) throw InputError("--zoom: expected a factor between 0.1 and 100");
  opt.zoom = a.zoom;

  if (a.turntable == 0) {
    render::DesignRenderStats stats;
    auto t0 = std::chrono::steady_clock::now();
    render::Image img = render::renderDesign(renderer, design, opt, &stats);
    render::writePng(img, a.out);
    double total = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    std::printf("render: wrote %s (%dx%d, %s, %s) in %.0f ms (GL frame %.0f ms)", a.out.c_str(), w, h,
                a.color.c_str(), backend->name().c_str(), total, stats.milliseconds);
    if (mode == render::ColorMode::Distance)
      std::printf("; distance to target max %.2f mm, mean %.2f mm", stats.maxDistanceMm, stats.meanDistanceMm);
    if (mode == render::ColorMode::Force) std::printf("; %d separating crossings", stats.separatingCrossings);
    std::printf("\n");
    return 0;
  }
  // Turntable: N frames around +Y from the chosen view, same zoom for every frame.
  double az0 = std::atan2(view.towardEye.x(), view.towardEye.z()) * 180 / M_PI;
  double el = std::asin(std::clamp(view.towardEye.y(), -1.0, 1.0)) * 180 / M_PI;
  el = std::clamp(el, -89.0, 89.0);
  render::DesignGeometry geom = render::buildDesignGeometry(design);
  std::vector<render::Camera> cams;
  double dist = 0;
  for (int k = 0; k < a.turntable; ++k) {
    cams.push_back(render::designCamera(geom, render::orbitView(az0 + 360.0 * k / a.turntable, el),
                                        double(w) / h, mode, opt.legend));
    dist = std::max(dist, (cams.back().eye - cams.back().target).norm());
  }
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (const auto& p : geom.allPoints()) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  Eigen::Vector3d centre = 0.5 * (lo + hi);
  std::string stem = (outPath.parent_path() / outPath.stem()).string();
  std::string ext = outPath.extension().string().empty() ? ".png" : outPath.extension().string();
  double ms = 0;
  for (int k = 0; k < a.turntable; ++k) {
    render::Camera c = cams[k];
    Eigen::Vector3d dir = (c.eye - c.target).normalized();
    c.target = centre;
    c.eye = centre + dir * dist;
    c.nearPlane = std::max(dist - (hi - lo).norm() * 1.5, dist * 0.02);
    c.farPlane = dist + (hi - lo).norm() * 3;
    opt.camera = c;
    render::DesignRenderStats stats;
    render::Image img = render::renderDesign(renderer, design, opt, &stats);
    ms += stats.milliseconds;
    char suffix[32];
    std::snprintf(suffix, sizeof suffix, "-%03d", k);
    render::writePng(img, stem + suffix + ext);
  }
  std::printf("render: wrote %d turntable frames %s-000%s .. (%dx%d, %.0f ms per GL frame)\n", a.turntable,
              stem.c_str(), ext.c_str(), w, h, ms / a.turntable);
  return 0;
}

// The fab folder's pieces must be those of this design: fab_report.json records the hash of the
// design it was cut from (older reports without one are accepted).
void checkFabFolder(const GuideArgs& a, const Design& design) {
  std::vector<fs::path> candidates;
  if (!a.fab.empty()) {
    candidates.push_back(fs::path(a.fab) / "fab_report.json");
  } else {
    fs::path dir = fs::path(a.design).parent_path();
    if (dir.empty()) dir = ".";
    candidates = {dir / "fab_report.json", dir / "fab" / "fab_report.json"};
  }
  for (const auto& c : candidates) {
    std::error_code ec;
    if (!fs::is_regular_file(c, ec)) continue;
    const nlohmann::json j = nlohmann::json::parse(readFileBytes(c.string(), size_t(1) << 28), nullptr, false);
    if (!j.is_object() || !j.contains("design_hash") || !j["design_hash"].is_string()) return;
    const std::string was = j["design_hash"].get<std::string>(), now = designContentHash(design);
    if (was != now)
      throw InputError(c.string(), 0,
                       "made from another design (hash " + was + ") than " + a.design + " (hash " + now +
                           "); run weft fab " + a.design + " again or give its fab folder with --fab");
    return;
  }
}

int runGuide(const GuideArgs& a) {
  requireInputFile(a.design);
  int w = 0, h = 0;
  parseImageSize(a.image, w, h);
  if (!a.fab.empty()) {
    std::error_code ec;
    if (!fs::is_directory(a.fab, ec)) throw InputError(a.fab, 0, "--fab: not a folder");
  }
  Design design = loadDesign(a.design);
  checkFabFolder(a, design);
  auto backend = render::createHeadlessBackend();
  render::Renderer renderer(*backend);
  render::GuideOptions opt;
  opt.outDir = a.out;
  opt.designPath = a.design;
  opt.fabDir = a.fab;
  opt.width = w;
  opt.height = h;
  opt.title = a.title;
  render::GuideResult res = render::writeGuide(renderer, design, opt);
  std::printf("guide: %zu steps, %d camera turns, %s; wrote %s/step-001.png .. step-%03zu.png, cover.png and "
              "%s (%d pages) in %.1f s\n",
              res.plan.steps.size(), res.cameraChanges,
              res.fabReportFound ? "pieces from fab_report.json" : "no fab_report.json (parts: see weft fab)",
              a.out.c_str(), res.plan.steps.size(), res.pdf.c_str(), res.pdfPages, res.seconds);
  return 0;
}

}  // namespace

void addRenderCommands(CLI::App& app, CommandRunner& run) {
  auto ra = std::make_shared<RenderArgs>();
  CLI::App* r = app.add_subcommand("render", "Render a picture of a woven design (headless, OSMesa)");
  r->add_option("design", ra->design, "design.json written by weft design")->required();
  r->add_option("--out", ra->out, "Output PNG (with --turntable: OUT-000.png, OUT-001.png, ...)")->required();
  r->add_option("--image", ra->image, "Image size WIDTHxHEIGHT in pixels")->capture_default_str();
  r->add_option("--color", ra->color,
                "Colour mode: ribbon (palette), distance (to the target, legend in mm), force (crossing forces)")
      ->capture_default_str();
  r->add_option("--view", ra->view, "front, back, side, left, top, bottom, iso, or AZ,EL in degrees")
      ->capture_default_str();
  r->add_option("--turntable", ra->turntable, "Render N frames turning around the vertical (+Y) axis");
  r->add_option("--target", ra->target, "Target surface OBJ (default: the design's inputs.target)");
  r->add_option("--mode", ra->vibrationMode,
                 "Draw the weave moved along its K-th softest mode (1 = softest; see weft check), coloured by the move");
  r->add_option("--zoom", ra->zoom, "Move the camera closer by this factor (> 1 crops into the model)");
  r->add_flag("--show-target", ra->showTarget, "Draw the target surface translucent");
  r->add_flag("--labels", ra->labels, "Label the ribbons (R1, R2, ...)");
  r->add_flag("--no-legend", ra->noLegend, "Leave out the colour bar and captions");
  r->add_option("--samples", ra->samples, "MSAA samples (the OSMesa context offers at most 4)")
      ->capture_default_str();
  r->callback([ra, &run]() { run = [ra]() { return runRender(*ra); }; });

  auto ga = std::make_shared<GuideArgs>();
  CLI::App* g = app.add_subcommand("guide", "Write the step-by-step weaving guide (step-NNN.png, guide.pdf)");
  g->add_option("design", ga->design, "design.json written by weft design")->required();
  g->add_option("--out", ga->out, "Output folder")->required();
  g->add_option("--fab", ga->fab,
                "A weft fab output folder (its fab_report.json lists the cut pieces; default: beside the design)");
  g->add_option("--image", ga->image, "Step image size WIDTHxHEIGHT in pixels")->capture_default_str();
  g->add_option("--title", ga->title, "Title on the cover (default: the design's folder name)");
  g->callback([ga, &run]() { run = [ga]() { return runGuide(*ga); }; });
}

}  // namespace weft::app
