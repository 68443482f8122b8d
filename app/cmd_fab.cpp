// `weft fab DESIGN.json --out DIR`: ribbons -> pieces -> sheets (DESIGN.md §5). Writes
// DIR/sheet-NN.svg + .dxf, DIR/pieces.svg + .dxf (un-nested), DIR/cutplan.pdf,
// DIR/templates-<paper>.pdf and DIR/fab_report.json.
// Lengths on this command are millimetres when bare (fab works in mm) or carry a unit.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "commands.hpp"
#include "weft/design.hpp"
#include "weft/errors.hpp"
#include "weft/file_util.hpp"
#include "weft/fab/fab.hpp"

namespace weft::app {
namespace {

struct FabCli {
  std::string design, out, bed = "1000x610", margin = "10mm", spacing = "3mm", size, tab, paper = "a4",
                          marks = "holes", prefer = "utilisation", breadth, kerf, labels = "filled";
  weft::fab::FabOptions opts;
  bool marginGiven = false;
};

double mmOption(const std::string& flag, const std::string& text, bool allowZero = false) {
  LengthArg a = parseLength(flag, text, allowZero);
  if (!a.given) throw InputError(flag + ": empty value");
  if (!(a.value >= 0)) throw InputError(flag + ": must not be negative");
  return a.value;  // a bare number is already mm here
}

int runFabCommand(FabCli& c) {
  requireInputFile(c.design);
  parseSize2("--bed", c.bed, c.opts.bedWidth, c.opts.bedHeight);
  c.opts.margin = mmOption("--margin", c.margin, true);
  c.opts.spacing = mmOption("--spacing", c.spacing, true);
  if (2 * c.opts.margin >= std::min(c.opts.bedWidth, c.opts.bedHeight)) {
    char buf[200];
    std::snprintf(buf, sizeof buf, "a %gx%g mm bed has no room inside a margin of %g mm on each side", c.opts.bedWidth,
                  c.opts.bedHeight, c.opts.margin);
    // name the flag the user gave: the bed when the margin is the default
    throw InputError(std::string(c.marginGiven ? "--margin: " : "--bed: ") + buf +
                     (c.marginGiven ? "" : " (the default --margin; a smaller bed needs a smaller --margin)"));
  }
  if (!c.size.empty()) {
    c.opts.sizeMm = mmOption("--size", c.size);
    if (!(c.opts.sizeMm > 0)) throw InputError("--size: must be positive");
  }
  if (!c.tab.empty()) c.opts.tabLength = mmOption("--tab", c.tab);
  if (c.paper != "a4" && c.paper != "letter") throw InputError("--paper: use a4 or letter, got '" + c.paper + "'");
  c.opts.paper = c.paper;
  if (c.marks == "holes") c.opts.marks = weft::fab::MarkStyle::Holes;
  else if (c.marks == "dots") c.opts.marks = weft::fab::MarkStyle::Dots;
  else throw InputError("--marks: use holes or dots, got '" + c.marks + "'");
  if (c.opts.rotations < 1 || c.opts.rotations > 72) throw InputError("--rotations: between 1 and 72");
  if (!(c.opts.pieceAreaFraction >= 0 && c.opts.pieceAreaFraction <= 1))
    throw InputError("--piece-fraction: between 0 (automatic) and 1");
  if (!c.breadth.empty()) {
    c.opts.pieceBreadth = mmOption("--piece-breadth", c.breadth);
    if (!(c.opts.pieceBreadth > 0)) throw InputError("--piece-breadth: must be positive");
  }
  if (c.prefer == "utilisation") c.opts.preferFewestPieces = false;
  else if (c.prefer == "pieces") c.opts.preferFewestPieces = true;
  else throw InputError("--prefer: use utilisation or pieces, got '" + c.prefer + "'");
  if (!c.kerf.empty()) {
    c.opts.kerf = mmOption("--kerf", c.kerf);
    if (c.opts.kerf > 2) throw InputError("--kerf: at most 2 mm (a laser's kerf is 0.1-0.3 mm)");
  }
  if (!(c.opts.cutSpeed > 0) || !std::isfinite(c.opts.cutSpeed)) throw InputError("--cut-speed: must be positive (mm/s)");
  if (c.labels == "filled") c.opts.labels = weft::fab::LabelStyle::Filled;
  else if (c.labels == "stroke") c.opts.labels = weft::fab::LabelStyle::Stroke;
  else throw InputError("--labels: use filled or stroke, got '" + c.labels + "'");
  if (c.opts.threads < 1 || c.opts.threads > 64) throw InputError("--threads: between 1 and 64");
  if (c.opts.searchMoves < 0) throw InputError("--search: must be >= 0");

  const auto t0 = std::chrono::steady_clock::now();
  Design d = loadDesign(c.design);
  ensureOutputDir(c.out);  // before the nesting (seconds to minutes), not after it
  weft::fab::FabResult r;
  try {
    r = weft::fab::runFab(d, c.opts);
  } catch (const InputError& e) {
    // runFab does not know the file: name it for problems with the design's contents
    const std::string what = e.what();
    if (e.file().empty() && what.rfind("design: ", 0) == 0) throw InputError(c.design, 0, what.substr(8));
    throw;
  }
  auto files = weft::fab::writeFabOutputs(r, d, c.opts, c.out);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  int splitSelf = 0, splitBed = 0;
  for (const auto& s : r.splits) {
    if (s.reason == "bed") ++splitBed;
    else if (s.reason == "self-intersection") ++splitSelf;
  }
  std::printf("fab: %zu ribbons -> %zu pieces (%d bed splits, %d self-intersection splits) on %zu sheets of %gx%g mm\n",
              d.ribbons.size(), r.pieces.size(), splitBed, splitSelf, r.sheets.size(), r.bedWidth, r.bedHeight);
  std::printf("fab: utilisation %.1f%% of all sheets, %.1f%% of the used area; %.1f s%s\n", 100 * r.utilisation,
              100 * r.utilisationUsed, secs, r.budgetExceeded ? " (budget exceeded: rest shelf packed)" : "");
  const auto& j = r.job;
  std::printf("fab: job: cut %.2f m, %d pierces, score %.2f m, %d sheets (%.3f m^2 of material), about %.1f min "
              "cutting at %g mm/s, kerf %g mm\n",
              j.cutLength / 1000, j.pierces, j.scoreLength / 1000, j.sheets, j.materialArea * 1e-6,
              j.cutSeconds / 60, j.cutSpeed, r.kerf);
  if (r.paper)
    std::printf("fab: paper templates: %zu pieces nested on %zu %s pages\n", r.paper->pieces.size(),
                r.paper->sheets.size(), c.opts.paper.c_str());
  for (const auto& w : r.warnings) std::fprintf(stderr, "fab: warning: %s\n", w.c_str());
  std::printf("fab: wrote %zu files to %s (sheet-NN.svg/.dxf, pieces.svg/.dxf, cutplan.pdf, %s, fab_report.json)\n", files.size(), c.out.c_str(),
              (std::string("templates-") + c.opts.paper + ".pdf").c_str());
  if (r.status != "ok") {
    std::fprintf(stderr, "fab: %s: %s\n", r.status.c_str(), r.message.c_str());
    return 1;
  }
  return 0;
}

}  // namespace

void addFabCommand(CLI::App& app, CommandRunner& run) {
  auto c = std::make_shared<FabCli>();
  auto* sub = app.add_subcommand("fab", "Laser-cutter sheets and paper templates from a design (split, mark, nest)");
  sub->add_option("design", c->design, "design.json from `weft design`")->required();
  sub->add_option("--out", c->out, "Output folder (sheet-NN.svg/.dxf, pieces.svg/.dxf, cutplan.pdf, templates-*.pdf, fab_report.json)")
      ->required();
  sub->add_option("--bed", c->bed, "Cutter bed WIDTHxHEIGHT in mm (Trotec Speedy 400: 1000x610)")->capture_default_str();
  auto* marginOpt =
      sub->add_option("--margin", c->margin, "Free band along the sheet edges (mm, or with a unit)")->capture_default_str();
  sub->add_option("--spacing", c->spacing, "Minimum gap between parts, covers the kerf (mm)")->capture_default_str();
  sub->add_option("--size", c->size, "Rescale: physical size of the woven model's largest extent (e.g. 250mm)");
  sub->add_option("--tab", c->tab, "Overlap tab length at splits and loop joins (mm; default max(20, 2 widths))");
  sub->add_option("--paper", c->paper, "Paper for the printable templates: a4 or letter")->capture_default_str();
  sub->add_option("--marks", c->marks, "Crossing marks: holes (cut pin holes) or dots (engraved)")->capture_default_str();
  sub->add_option("--budget", c->opts.budgetSeconds,
                  "Time budget in wall seconds (a safety stop: past it, the rest is shelf packed)")
      ->capture_default_str();
  sub->add_option("--work", c->opts.workSeconds,
                  "Work budget of the layout search in CPU seconds (0 = 3/4 of the --budget); the layout "
                  "does not depend on the machine's load while this, not --budget, ends the search")
      ->capture_default_str();
  sub->add_option("--rotations", c->opts.rotations, "Stepped rotations tried per piece (360/N degrees apart)")
      ->capture_default_str();
  sub->add_flag("--free-rotation", c->opts.freeRotation, "Also try orientations aligned with each piece's hull");
  sub->add_option("--piece-fraction", c->opts.pieceAreaFraction,
                  "Largest piece bounding box as a fraction of the usable bed (0 = automatic: try several)")
      ->capture_default_str();
  sub->add_option("--piece-breadth", c->breadth,
                  "Largest piece breadth (short side of its bounding box, mm): nearly straight pieces that stack "
                  "densely (default: automatic)");
  sub->add_option("--prefer", c->prefer,
                  "Automatic piece size: utilisation (fewest sheets, then densest) or pieces (fewest sheets, then "
                  "fewest pieces)")
      ->capture_default_str();
  sub->add_option("--search", c->opts.searchMoves,
                  "Local search after the layout trials: at most this many order changes of the best layout "
                  "(while the work budget allows; 0 = off)")
      ->capture_default_str();
  sub->add_option("--threads", c->opts.threads, "Threads computing no-fit polygons")->capture_default_str();
  sub->add_option("--kerf", c->kerf,
                  "Laser kerf (mm, e.g. 0.15mm): outer cuts are offset outward and holes inward by half of it, "
                  "so parts come out at their design size; --spacing is kept between the offset cut lines");
  sub->add_option("--cut-speed", c->opts.cutSpeed, "Cutting speed (mm/s) for the job summary's time estimate")
      ->capture_default_str();
  sub->add_option("--templates", c->opts.templates,
                  "Paper templates: nested (pieces placed directly on the printable area of each page, split to "
                  "the page size) or tiled (the laser sheets tiled over pages, taped together)")
      ->capture_default_str();
  sub->add_flag("--dxf-single-layer", c->opts.dxfSingleLayer,
                "DXF: everything on layer 0 in colour 7 (default: layers CUT red, SCORE blue, ENGRAVE black)");
  sub->add_option("--labels", c->labels,
                  "Labels in the SVG/PDF sheets: filled (glyph outlines, raster engraving) or stroke (single-stroke "
                  "lines a laser can score); the DXF always has single strokes")
      ->capture_default_str();
  sub->callback([c, &run, marginOpt] {
    c->marginGiven = marginOpt->count() > 0;
    run = [c] { return runFabCommand(*c); };
  });
}

}  // namespace weft::app
