// The demo's downstream steps: cut plan (fab), a picture (render) and the weaving guide.
#include "demo_steps.hpp"

#include <cstdio>
#include <sstream>

#include "weft/design.hpp"
#include "weft/errors.hpp"
#include "weft/fab/fab.hpp"
#include "weft/mesh_io.hpp"
#include "weft/render/gl_backend.hpp"
#include "weft/render/guide.hpp"
#include "weft/render/image.hpp"
#include "weft/render/render_design.hpp"
#include "weft/render/renderer.hpp"

namespace weft::app {

std::set<std::string> availableDesignStages(const std::string& text) {
  // the known stages of what was asked ("all" = 1, 2, flip, 3; stage III is skipped by the
  // pipeline when nothing separates)
  std::set<std::string> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item == "all") { out.insert("1"); out.insert("2"); out.insert("flip"); out.insert("3"); }
    else if (item == "I") out.insert("1");
    else if (item == "II") out.insert("2");
    else if (item == "III") out.insert("3");
    else if (item == "1" || item == "2" || item == "3" || item == "flip" || item == "none") out.insert(item);
    else throw InputError("--stages: unknown stage '" + item + "' (use 1,2,3,flip, all or none)");
  }
  if (out.empty()) out.insert("none");
  return out;
}

std::string describeStages(const std::set<std::string>& stages) {
  std::string s;
  for (auto& x : stages) s += (s.empty() ? "" : ",") + x;
  return s;
}

void runDemoDownstream(const std::string& designPath, const std::string& dir) {
  Design design = loadDesign(designPath);

  fab::FabOptions fo;
  fo.budgetSeconds = 20;
  fab::FabResult fr = fab::runFab(design, fo);
  if (fr.status != "ok") {
    std::printf("  fab      %s: %s\n", fr.status.c_str(), fr.message.c_str());
  } else {
    auto files = fab::writeFabOutputs(fr, design, fo, dir + "/fab");
    std::printf("  fab      %zu files (sheets, cutplan.pdf, templates, fab_report.json) -> fab/\n", files.size());
  }

  auto backend = render::createHeadlessBackend();
  render::Renderer renderer(*backend);
  render::DesignRenderOptions ro;
  ro.width = 1600;
  ro.height = 1200;
  TriangleMesh target = readSurfaceObj(design.inputs.target);
  ro.target = &target;
  render::writePng(render::renderDesign(renderer, design, ro, nullptr), dir + "/weave.png");
  ro.color = render::ColorMode::Distance;
  render::writePng(render::renderDesign(renderer, design, ro, nullptr), dir + "/weave-distance.png");
  std::printf("  render   weave.png, weave-distance.png\n");

  render::GuideOptions go;
  go.outDir = dir + "/guide";
  go.designPath = designPath;
  go.fabDir = dir + "/fab";
  go.width = 1200;
  go.height = 900;
  go.title = "weft demo";
  render::GuideResult gr = render::writeGuide(renderer, design, go);
  std::printf("  guide    %zu steps, %d PDF pages -> guide/guide.pdf\n", gr.plan.steps.size(), gr.pdfPages);
}

}  // namespace weft::app
