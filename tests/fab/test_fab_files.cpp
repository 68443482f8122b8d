// Cut files a laser shop accepts (issue 18): DXF read back by an independent reader (ezdxf, via
// tests/fab/dxf_check.py) and compared with the SVG, structured SVG (layers, one group per
// piece), un-nested pieces, kerf compensation, the single-stroke font and the job summary.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdlib>
#include <regex>

#include "fab_checks.hpp"
#include "fab_designs.hpp"
#include "test_support.hpp"
#include "weft/design_pipeline.hpp"
#include "weft/errors.hpp"
#include "weft/fab/exact.hpp"
#include "weft/fab/fab.hpp"
#include "weft/fab/stroke_font.hpp"

namespace test = weft::test;
using weft::Design;
using weft::fab::FabOptions;
using weft::fab::FabResult;
using weft::fab::Piece;
using weft::fab::Polygon;
using weft::fab::Polyline;
using weft::fab::Vec2;

namespace {

// Debian's interpreter (python3-ezdxf installs there; a pyenv or venv python3 earlier on PATH
// would not see it).
std::string python() {
  return std::filesystem::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3";
}

bool haveEzdxf() {
  static const bool have = std::system((python() + " -c 'import ezdxf' >/dev/null 2>&1").c_str()) == 0;
  return have;
}

// Runs dxf_check.py on one DXF/SVG pair; returns its exit status, its output in `out`.
int dxfCheck(const std::filesystem::path& dxf, const std::filesystem::path& svg, bool single, std::string& out) {
  const auto log = dxf.parent_path() / (dxf.filename().string() + ".check.txt");
  const std::string cmd = python() + " " + WEFT_SOURCE_DIR "/tests/fab/dxf_check.py '" + dxf.string() + "' '" +
                          svg.string() + "'" + (single ? " --single-layer" : "") + " > '" + log.string() + "' 2>&1";
  const int rc = std::system(cmd.c_str());
  out = test::slurp(log);
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

// Every sheet's and the un-nested pieces' DXF pass the check against their SVG.
void checkAllDxf(const FabResult& r, const std::filesystem::path& dir, bool single = false) {
  std::vector<std::string> stems{"pieces"};
  for (size_t s = 0; s < r.sheets.size(); ++s) {
    char name[32];
    std::snprintf(name, sizeof name, "sheet-%02zu", s + 1);
    stems.push_back(name);
  }
  for (const std::string& stem : stems) {
    std::string out;
    const int rc = dxfCheck(dir / (stem + ".dxf"), dir / (stem + ".svg"), single, out);
    INFO(out);
    CHECK(rc == 0);
  }
}

double perimeter(const Polygon& p) {
  double l = 0;
  for (size_t i = 0; i < p.size(); ++i) l += (p[(i + 1) % p.size()] - p[i]).norm();
  return l;
}

// Whether some filled black path has curve segments (glyph outlines; the symbols are straight).
bool filledCurves(const std::string& svg) {
  const std::string key = "fill:#000000;stroke:none\" d=\"";
  for (size_t at = svg.find(key); at != std::string::npos; at = svg.find(key, at + 1)) {
    const size_t end = svg.find('"', at + key.size());
    if (svg.find('C', at + key.size()) < end) return true;
  }
  return false;
}

}  // namespace

TEST_CASE("DXF files read back clean with ezdxf and match the SVG outlines", "[fab][dxf]") {
  if (!haveEzdxf()) {
    WARN("skipped: python3-ezdxf is not installed (packaging/install-deps.sh installs it)");
    return;
  }
  Design d = test::gridDesign(4, 300, 60, 8);
  for (auto [kerf, single] : {std::pair<double, bool>{0.0, false}, {0.2, false}, {0.2, true}}) {
    {
      INFO("kerf " << kerf << " single layer " << single);
      FabOptions o;
      o.bedWidth = 400;
      o.bedHeight = 250;
      o.kerf = kerf;
      o.dxfSingleLayer = single;
      o.budgetSeconds = 20;
      FabResult r = weft::fab::runFab(d, o);
      test::checkLayout(d, o, r);
      auto dir = test::tempDir("fab-dxf");
      weft::fab::writeFabOutputs(r, d, o, dir.string());
      checkAllDxf(r, dir, single);
      // no DXF TEXT: the labels are single strokes on ENGRAVE
      const std::string dxf = test::slurp(dir / "sheet-01.dxf");
      CHECK(dxf.find("\nTEXT\n") == std::string::npos);
      CHECK(dxf.find("\nMTEXT\n") == std::string::npos);
      CHECK(dxf.find("\nSPLINE\n") == std::string::npos);
      CHECK(dxf.find("AC1015") != std::string::npos);
      if (!single) CHECK(dxf.find("\nENGRAVE\n") != std::string::npos);
    }
  }
}

TEST_CASE("the checker fails on a DXF that differs from its SVG", "[fab][dxf]") {
  if (!haveEzdxf()) {
    WARN("skipped: python3-ezdxf is not installed");
    return;
  }
  Design d = test::gridDesign(3, 240, 60, 8);
  FabOptions o;
  o.bedWidth = 400;
  o.bedHeight = 250;
  FabResult r = weft::fab::runFab(d, o);
  auto dir = test::tempDir("fab-dxf-bad");
  weft::fab::writeFabOutputs(r, d, o, dir.string());
  // move one outline by 0.01 mm in the SVG: the check must notice
  std::string svg = test::slurp(dir / "sheet-01.svg");
  std::smatch m;
  REQUIRE(std::regex_search(svg, m, std::regex("class=\"outline\" style=\"[^\"]*\" d=\"M([-0-9.]+) ")));
  const std::string moved = std::to_string(std::stod(m[1]) + 0.01);
  svg.replace(m.position(1), m.length(1), moved);
  std::ofstream(dir / "bad.svg") << svg;
  std::string out;
  CHECK(dxfCheck(dir / "sheet-01.dxf", dir / "bad.svg", false, out) == 1);
  INFO(out);
  CHECK(out.find("no DXF match") != std::string::npos);
}

TEST_CASE("SVG sheets: named layers, one group per piece, pieces.svg holds every piece once", "[fab][svg]") {
  Design d = test::gridDesign(4, 300, 60, 8);
  FabOptions o;
  o.bedWidth = 400;
  o.bedHeight = 250;
  FabResult r = weft::fab::runFab(d, o);
  auto dir = test::tempDir("fab-svg");
  weft::fab::writeFabOutputs(r, d, o, dir.string());
  size_t groups = 0;
  for (size_t s = 0; s < r.sheets.size(); ++s) {
    char name[32];
    std::snprintf(name, sizeof name, "sheet-%02zu.svg", s + 1);
    const std::string svg = test::slurp(dir / name);
    for (const char* layer : {"cut", "score", "engrave"})
      CHECK(svg.find(std::string("<g id=\"") + layer + "\" inkscape:groupmode=\"layer\" inkscape:label=\"" + layer +
                     "\">") != std::string::npos);
    CHECK(svg.find("stroke:#ff0000;stroke-width:0.0254") != std::string::npos);
    for (int pi : r.sheets[s].pieces) {
      const Piece& p = r.pieces[pi];
      const std::string id = p.label + (p.parts > 1 ? "-" + std::to_string(p.part) : "");
      CHECK(svg.find("<g id=\"" + id + "\" class=\"piece\"") != std::string::npos);
    }
    std::regex g("class=\"piece\"");
    groups += std::distance(std::sregex_iterator(svg.begin(), svg.end(), g), std::sregex_iterator());
  }
  CHECK(groups == r.pieces.size());
  const std::string un = test::slurp(dir / "pieces.svg");
  std::regex g("class=\"piece\"");
  CHECK((size_t)std::distance(std::sregex_iterator(un.begin(), un.end(), g), std::sregex_iterator()) ==
        r.pieces.size());
  // stroke labels: no filled glyph outlines in the engrave layer, black hairline strokes instead
  o.labels = weft::fab::LabelStyle::Stroke;
  auto dir2 = test::tempDir("fab-svg-stroke");
  weft::fab::writeFabOutputs(r, d, o, dir2.string());
  const std::string st = test::slurp(dir2 / "sheet-01.svg");
  // (glyph outlines have curves; the filled over/under symbols are straight)
  CHECK_FALSE(filledCurves(st));
  CHECK(filledCurves(test::slurp(dir / "sheet-01.svg")));
  CHECK(st.find("stroke:#000000;stroke-width:0.0254") != std::string::npos);
}

TEST_CASE("kerf: cut lines grow by kerf/2, holes shrink, spacing kept between the grown lines", "[fab][kerf]") {
  Design d = test::gridDesign(4, 300, 60, 8);
  FabOptions o;
  o.bedWidth = 400;
  o.bedHeight = 250;
  FabResult r0 = weft::fab::runFab(d, o);
  o.kerf = 0.3;
  FabResult r = weft::fab::runFab(d, o);
  test::checkLayout(d, o, r);  // exact: every pair of grown cut lines at least `spacing` apart
  CHECK(r.kerf == 0.3);
  for (const Piece& p : r.pieces) {
    INFO(p.label << " part " << p.part);
    const double grown = weft::fab::signedArea(p.outline) - weft::fab::signedArea(p.designOutline);
    const double expect = perimeter(p.designOutline) * 0.5 * o.kerf;
    // perimeter x d plus the corner sectors (pi d^2 in all, < 0.1 mm^2 here) and the 32-gon's 0.3 %
    CHECK(grown == Approx(expect).epsilon(0.01));
    CHECK(grown > expect);
    // every grown vertex at least kerf/2 away from the design outline, at most 0.5 % farther
    for (size_t i = 0; i < p.outline.size(); i += 7) {
      double dmin = INFINITY;
      for (size_t j = 0; j < p.designOutline.size(); ++j)
        dmin = std::min(dmin, weft::fab::pointSegmentDistance(p.outline[i], p.designOutline[j],
                                                              p.designOutline[(j + 1) % p.designOutline.size()]));
      CHECK(dmin >= 0.5 * o.kerf - 1e-6);
      CHECK(dmin <= 0.5 * o.kerf * 1.006);
    }
    CHECK(weft::fab::isSimplePolygon(p.outline));
    for (const auto& m : p.marks)
      if (m.shape == weft::fab::Mark::Shape::Circle && m.kind == weft::fab::MarkKind::Cut)
        CHECK(m.radius == Approx(0.5 * o.holeDiameter - 0.5 * o.kerf));
  }
  // a grown closed outline is longer (by about 2 pi kerf/2), a shrunk hole shorter
  for (size_t i = 0; i < r.pieces.size() && i < r0.pieces.size(); ++i)
    if (r.pieces[i].s0 == r0.pieces[i].s0 && r.pieces[i].s1 == r0.pieces[i].s1)
      CHECK(perimeter(r.pieces[i].outline) > perimeter(r0.pieces[i].outline));
  // the kerf may not exceed the spacing (the beams of neighbours would overlap)
  o.kerf = 4;
  CHECK_THROWS_AS(weft::fab::runFab(d, o), weft::InputError);
}

TEST_CASE("job summary: cut length, pierces, material and time", "[fab]") {
  Design d = test::gridDesign(3, 240, 60, 8);
  FabOptions o;
  o.bedWidth = 400;
  o.bedHeight = 250;
  o.cutSpeed = 25;
  FabResult r = weft::fab::runFab(d, o);
  double cut = 0;
  int pierces = 0;
  for (const Piece& p : r.pieces) {
    cut += perimeter(p.placedOutline);
    ++pierces;
    for (const auto& m : p.marks)
      if (m.shape == weft::fab::Mark::Shape::Circle && m.kind == weft::fab::MarkKind::Cut) {
        cut += 2 * M_PI * m.radius;
        ++pierces;
      }
  }
  CHECK(r.job.cutLength == Approx(cut));
  CHECK(r.job.pierces == pierces);
  CHECK(pierces > (int)r.pieces.size());  // pin holes
  CHECK(r.job.sheets == (int)r.sheets.size());
  CHECK(r.job.materialArea == Approx(r.sheets.size() * 400.0 * 250.0));
  CHECK(r.job.cutSeconds == Approx(cut / 25));
  CHECK(r.job.scoreLength > 0);
  CHECK(r.job.engraveLength > 0);
  const std::string rep = weft::fab::fabReportJson(r, d, o);
  CHECK(rep.find("\"estimated_cut_seconds\"") != std::string::npos);
  CHECK(rep.find("\"pierces\"") != std::string::npos);
  CHECK(rep.find("\"kerf_mm\"") != std::string::npos);
}

TEST_CASE("stroke font: Hershey glyphs, digit cells as wide as the filled labels' cells", "[fab][labels]") {
  using weft::fab::strokeText;
  auto t = strokeText("R12 J3", 4.0);
  CHECK(t.strokes.size() >= 6);
  // a digit advances one 0.62 x size cell (detail::textWidth)
  CHECK(weft::fab::strokeAdvance('8', 4.0) == Approx(0.62 * 4.0).epsilon(0.01));
  // the ink stays within the cap height above the baseline (no descenders in these)
  auto d = strokeText("0123456789RJ", 5.0);
  weft::fab::Box b;
  for (const Polyline& s : d.strokes)
    for (const Vec2& p : s) b.add(p);
  CHECK(b.ymin >= -1e-9);
  CHECK(b.ymax == Approx(0.65 * 5.0).epsilon(0.02));
  CHECK(b.xmax <= d.advance + 1e-9);
  // centred text: the ink box is centred on the point, also turned over (upright for reading)
  for (double a : {0.0, 0.5, 2.5, -2.0}) {
    auto c = weft::fab::centredTextStrokes("R7", {10, 20}, a, 3.0);
    weft::fab::Box cb;
    Vec2 mean;
    int n = 0;
    for (const Polyline& s : c)
      for (const Vec2& p : s) cb.add(p), mean += p, ++n;
    CHECK(0.5 * (cb.xmin + cb.xmax) == Approx(10).margin(1.0));
    CHECK(0.5 * (cb.ymin + cb.ymax) == Approx(20).margin(1.0));
  }
}

// Issue 18's targets on the reference designs: both beds, with and without a 0.2 mm kerf, the
// DXF reads back clean and matches the SVG; the grown outlines keep the spacing (exact).
TEST_CASE("reference designs: DXF matches SVG on both beds, with and without kerf", "[fab][reference][dxf]") {
  WEFT_REQUIRE_REFERENCE(ref);
  if (!haveEzdxf()) {
    WARN("skipped: python3-ezdxf is not installed");
    return;
  }
  for (const char* model : {"sphere_1", "regular_torus_1", "kleinbottle_projected_1"}) {
    weft::DesignOptions dopt;
    dopt.targetPath = (ref / model / "surface.obj").string();
    dopt.graphPath = (ref / model / "graph.obj").string();
    dopt.stages = {"none"};
    dopt.threads = 1;
    weft::DesignRun run = weft::runDesign(dopt, nullptr);
    for (auto bed : {std::pair<double, double>{1000, 610}, {300, 200}})
      for (double kerf : {0.0, 0.2}) {
        INFO(model << " on " << bed.first << "x" << bed.second << " kerf " << kerf);
        FabOptions o;
        o.bedWidth = bed.first;
        o.bedHeight = bed.second;
        o.kerf = kerf;
        o.budgetSeconds = 30;
        o.workSeconds = 4;  // the layout's density is not what this test is about
        FabResult r = weft::fab::runFab(run.design, o);
        test::checkLayout(run.design, o, r, /*thorough=*/false);
        auto dir = test::tempDir(std::string("fab-ref-dxf-") + model);
        weft::fab::writeFabOutputs(r, run.design, o, dir.string());
        checkAllDxf(r, dir);
        std::filesystem::remove_all(dir);
      }
  }
}

TEST_CASE("labels as drawn meet no other label, mark or cut line; the check catches a collision", "[fab][labels]") {
  Design d = test::gridDesign(6, 420, 40, 8);  // crossings every 40 mm on 8 mm strips
  FabOptions o;
  o.bedWidth = 500;
  o.bedHeight = 300;
  FabResult r = weft::fab::runFab(d, o);
  std::vector<const Piece*> all;
  for (const Piece& p : r.pieces) all.push_back(&p);
  weft::fab::LabelCollisions lc = weft::fab::countLabelCollisions(all);
  CHECK(lc.labels > 0);
  CHECK(lc.total() == 0);
  CHECK(r.labelsUnplaced == 0);
  // every crossing has its letter and its id on both ribbons
  size_t refs = 0, texts = 0;
  for (const auto& rib : d.ribbons) refs += rib.crossings.size();
  for (const Piece& p : r.pieces)
    for (const auto& m : p.marks) texts += m.shape == weft::fab::Mark::Shape::Text && m.crossing >= 0;
  CHECK(texts == 2 * refs);
  // a crossing id moved onto its hole, and one moved across the cut line, are caught
  Piece moved = r.pieces[0];
  weft::fab::Vec2 hole;
  for (const auto& m : moved.marks)
    if (m.shape == weft::fab::Mark::Shape::Circle) hole = m.center;
  for (auto& m : moved.marks)
    if (m.shape == weft::fab::Mark::Shape::Text && m.crossing >= 0) {
      m.glyphCenters.assign(m.text.size(), hole);
      break;
    }
  CHECK(weft::fab::countLabelCollisions({&moved}).withMark > 0);
  Piece out = r.pieces[0];
  for (auto& m : out.marks)
    if (m.shape == weft::fab::Mark::Shape::Text) {
      for (auto& c : m.glyphCenters) c.y += 4.5;  // the strip is 8 mm wide
      m.center.y += 4.5;
      break;
    }
  CHECK(weft::fab::countLabelCollisions({&out}).withCut > 0);
}

TEST_CASE("paper templates nested on the page: whole pieces per page, fewer pages than tiles", "[fab][templates]") {
  Design d = test::gridDesign(4, 300, 60, 8);
  FabOptions o;
  o.bedWidth = 1000;
  o.bedHeight = 610;
  o.budgetSeconds = 30;
  FabResult r = weft::fab::runFab(d, o);
  REQUIRE(r.paper);
  const FabResult& p = *r.paper;
  double pw = 0, ph = 0;
  weft::fab::templatePageArea("a4", pw, ph);
  CHECK(pw == Approx(194));
  CHECK(ph == Approx(271));
  // the paper layout is a verified layout on the printable area (pieces split to fit it)
  FabOptions po = o;
  po.bedWidth = pw;
  po.bedHeight = ph;
  po.margin = 0;
  po.spacing = 2;
  test::checkLayout(d, po, p, /*thorough=*/false);
  for (const Piece& q : p.pieces) {
    const weft::fab::Box b = weft::fab::boundingBox(q.placedOutline);
    CHECK(b.width() <= pw);
    CHECK(b.height() <= ph);
  }
  const double pieceArea = p.totalOutlineArea;
  INFO(p.sheets.size() << " pages for " << pieceArea / (pw * ph) << " pages of piece area");
  CHECK(p.sheets.size() <= std::ceil(1.5 * pieceArea / (pw * ph)));
  auto dir = test::tempDir("fab-templates");
  weft::fab::writeFabOutputs(r, d, o, dir.string());
  const std::string pdf = test::slurp(dir / "templates-a4.pdf");
  std::regex page("/Type /Page[^s]");
  const size_t pages = std::distance(std::sregex_iterator(pdf.begin(), pdf.end(), page), std::sregex_iterator());
  CHECK(pages == p.sheets.size() + 1);  // the instruction page with the test square, then the pages
  // tiled templates (today's): the laser sheet tiled over pages, more pages than the nested ones
  o.templates = "tiled";
  FabResult t = weft::fab::runFab(d, o);
  CHECK_FALSE(t.paper);
  auto dir2 = test::tempDir("fab-templates-tiled");
  weft::fab::writeFabOutputs(t, d, o, dir2.string());
  const std::string tiled = test::slurp(dir2 / "templates-a4.pdf");
  const size_t tiledPages =
      std::distance(std::sregex_iterator(tiled.begin(), tiled.end(), page), std::sregex_iterator());
  CHECK(tiledPages > pages);
  o.templates = "stacked";
  CHECK_THROWS_AS(weft::fab::runFab(d, o), weft::InputError);
}
