// Fab pipeline tests (issue 5, item 7): simple pieces, pieces inside the sheet minus the margin,
// pieces at least `spacing` apart (exact), centerline length preserved by splitting up to the
// tabs, SVG/PDF page sizes equal to the bed in mm, circle round trip, no under-width outlines,
// split reasons, marks and joins, cancellation.
#include <catch2/catch.hpp>

#include <cmath>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>

#include "fab_checks.hpp"
#include "fab_designs.hpp"
#include "test_support.hpp"
#include "weft/fab/exact.hpp"
#include "weft/errors.hpp"
#include "weft/fab/fab.hpp"

using weft::Design;
using weft::DesignRibbon;
using weft::InputError;
using weft::RibbonCrossingRef;
namespace test = weft::test;
using weft::fab::Vec2;
using weft::fab::Polygon;
using weft::fab::Polyline;
using weft::fab::Box;
using weft::fab::FabOptions;
using weft::fab::FabResult;
using weft::fab::Piece;
using weft::fab::Mark;
using weft::fab::MarkKind;
using weft::fab::MarkStyle;
using weft::fab::SheetInfo;
using weft::fab::SplitInfo;
using weft::fab::PlanarRibbon;
using weft::fab::PolygonWithHoles;
using weft::fab::isSimplePolygon;
using weft::fab::separatedAtLeast;
using weft::fab::noFitPolygon;
using weft::fab::signedArea;
using weft::fab::boundingBox;
using weft::fab::pointSegmentDistance;
using weft::fab::pointInPolygon;
using weft::fab::offsetStrip;
using weft::fab::cumulativeLengths;
using weft::fab::pointAtArclength;
using weft::fab::planarRibbon;
using weft::fab::runFab;
using weft::fab::writeFabOutputs;
using weft::fab::cross;
using weft::test::checkLayout;
using weft::test::slurp;


TEST_CASE("circle ribbon round trip gives a circle of the right radius", "[fab]") {
  const double R = 80;
  const int n = 120;
  Design d = test::circleDesign(R, n, 10);
  PlanarRibbon pr = planarRibbon(d.ribbons[0], 1.0, 1);
  REQUIRE(pr.points.size() == (size_t)n + 1);
  CHECK((pr.points.back() - pr.points.front()).norm() < 1e-9);  // closes after one pass
  Vec2 c;
  for (int k = 0; k < n; ++k) c += pr.points[k];
  c = c / n;
  const double l = 2 * M_PI * R / n, rv = l / (2 * std::sin(M_PI / n));
  for (int k = 0; k < n; ++k) CHECK((pr.points[k] - c).norm() == Approx(rv).epsilon(1e-10));
  CHECK(rv == Approx(R).epsilon(1e-3));
  CHECK(pr.length == Approx(2 * M_PI * R).epsilon(1e-12));
  // Scaled: mm per unit doubles the radius.
  PlanarRibbon p2 = planarRibbon(d.ribbons[0], 2.0, 1);
  CHECK((p2.points[n / 2] - p2.points[0]).norm() == Approx(2 * 2 * rv).epsilon(1e-9));
}

TEST_CASE("outline is never narrower than the half-width, also at strong turns", "[fab]") {
  // A polyline with a gentle turn, a 150 degree turn, a 90 degree turn and a varying width.
  Polyline c{{0, 0}, {40, 0}, {80, 5}, {50, 25}, {50, 70}, {90, 70}};
  std::vector<double> hw{4, 4, 5, 3, 4};
  for (int variant = 0; variant < 2; ++variant) {
    if (variant == 1)
      for (auto& p : c) p.y = -p.y;  // mirror: the other side becomes the outer one
    Polygon out = offsetStrip(c, hw);
    REQUIRE(out.size() >= 10);
    CHECK(isSimplePolygon(out));
    CHECK(signedArea(out) > 0);
    auto cum = cumulativeLengths(c);
    // Away from the flat end caps (points there are closer to the cap than a half-width).
    for (double s = 5.01; s < cum.back() - 5.01; s += 0.25) {
      Vec2 p = pointAtArclength(c, cum, s);
      size_t k = std::upper_bound(cum.begin(), cum.end(), s) - cum.begin() - 1;
      double need = hw[std::min(k, hw.size() - 1)];
      // Near a vertex the smaller neighbouring width applies.
      if (s - cum[k] < need || cum[k + 1] - s < need) need = std::min(need, k > 0 ? hw[k - 1] : need);
      if (cum[k + 1] - s < need && k + 1 < hw.size()) need = std::min(need, hw[k + 1]);
      CHECK(pointInPolygon(p, out));
      double dist = INFINITY;
      for (size_t i = 0; i < out.size(); ++i) dist = std::min(dist, pointSegmentDistance(p, out[i], out[(i + 1) % out.size()]));
      CHECK(dist >= need - 1e-9);
    }
  }
}

TEST_CASE("no-fit polygon of two squares is the square of the summed sizes", "[fab]") {
  Polygon a{{0, 0}, {10, 0}, {10, 10}, {0, 10}}, b{{0, 0}, {4, 0}, {4, 4}, {0, 4}};
  PolygonWithHoles n = noFitPolygon(a, b);
  CHECK(n.holes.empty());
  CHECK(signedArea(n.outer) == Approx(14 * 14));
  Box bb = boundingBox(n.outer);
  CHECK(bb.xmin == Approx(-4));
  CHECK(bb.xmax == Approx(10));
  // A U shape has a pocket: the NFP of a small square inside it has a hole.
  Polygon u{{0, 0}, {30, 0}, {30, 30}, {20, 30}, {20, 10}, {10, 10}, {10, 30}, {0, 30}};
  Polygon s{{0, 0}, {5, 0}, {5, 5}, {0, 5}};
  PolygonWithHoles nu = noFitPolygon(u, s);
  CHECK(signedArea(nu.outer) > 0);
}

// The nester caches one NFP per unordered pair and relative rotation and maps it on use; that
// rests on NFP(R A, R B) = R NFP(A, B) (exact for quarter turns) and NFP(B, A) = -NFP(A, B).
TEST_CASE("no-fit polygons turn with the pair and negate when swapped", "[fab][nest]") {
  // Two concave strips (an L and a U): the NFP has holes or pockets worth keeping.
  Polygon a{{0, 0}, {40, 0}, {40, 8}, {8, 8}, {8, 30}, {0, 30}};
  Polygon b{{0, 0}, {30, 0}, {30, 20}, {24, 20}, {24, 6}, {6, 6}, {6, 20}, {0, 20}};
  auto quarter = [](const Polygon& p, int k) {
    Polygon o;
    for (Vec2 v : p) {
      for (int i = 0; i < k; ++i) v = Vec2(-v.y, v.x);
      o.push_back(v);
    }
    return o;
  };
  auto sameLoop = [](const Polygon& x, const Polygon& y) {
    // Same vertex cycle up to the starting vertex (exact: quarter turns and negation are exact).
    if (x.size() != y.size()) return false;
    for (size_t s0 = 0; s0 < y.size(); ++s0) {
      bool all = true;
      for (size_t i = 0; i < x.size() && all; ++i) all = x[i].x == y[(i + s0) % y.size()].x && x[i].y == y[(i + s0) % y.size()].y;
      if (all) return true;
    }
    return false;
  };
  PolygonWithHoles n = noFitPolygon(a, b);
  REQUIRE(n.outer.size() >= 8);
  for (int k = 1; k < 4; ++k) {
    PolygonWithHoles nk = noFitPolygon(quarter(a, k), quarter(b, k));
    CHECK(sameLoop(nk.outer, quarter(n.outer, k)));
    CHECK(nk.holes.size() == n.holes.size());
  }
  PolygonWithHoles swapped = noFitPolygon(b, a);
  CHECK(sameLoop(swapped.outer, quarter(n.outer, 2)));  // -p is the half turn
  CHECK(signedArea(swapped.outer) == Approx(signedArea(n.outer)));
}

TEST_CASE("exact separation test is sharp at the spacing", "[fab]") {
  Polygon a{{0, 0}, {10, 0}, {10, 10}, {0, 10}};
  Polygon b{{13, 0}, {20, 0}, {20, 10}, {13, 10}};  // gap exactly 3
  CHECK(separatedAtLeast(a, b, 3.0));
  CHECK_FALSE(separatedAtLeast(a, b, std::nextafter(3.0, 4.0)));
  Polygon inner{{2, 2}, {4, 2}, {4, 4}, {2, 4}};
  CHECK_FALSE(separatedAtLeast(a, inner, 0.1));  // containment is not separation
  CHECK_FALSE(isSimplePolygon({{0, 0}, {10, 10}, {10, 0}, {0, 10}}));  // bow tie
  CHECK(isSimplePolygon(a));
}

TEST_CASE("closed ribbons reconnect with an overlap tab", "[fab]") {
  SECTION("a straight closed ribbon (a great circle) is one piece with the join on both ends") {
    Design d;
    d.ribbons.push_back(test::arcRibbon(1, 100, 6.0, 0.0, 10, true));
    FabOptions o;
    FabResult r = runFab(d, o);
    checkLayout(d, o, r);
    REQUIRE(r.pieces.size() == 1);
    CHECK(r.pieces[0].tab > 0);
    CHECK(r.pieces[0].length == Approx(600 + r.pieces[0].tab));
    REQUIRE(r.splits.size() == 1);
    CHECK(r.splits[0].reason == "closed-loop");
    int joinTexts = 0;
    for (const Mark& m : r.pieces[0].marks)
      if (m.shape == Mark::Shape::Text && m.text == r.splits[0].join) ++joinTexts;
    CHECK(joinTexts == 2);
  }
  SECTION("a planar circle cannot carry its own tab: two pieces") {
    Design d = test::circleDesign(60, 120, 10);
    FabOptions o;
    o.preferFewestPieces = true;  // the default prefers density and may split shorter
    FabResult r = runFab(d, o);
    checkLayout(d, o, r);
    CHECK(r.pieces.size() == 2);
    int loops = 0, self = 0;
    for (const SplitInfo& s : r.splits) (s.reason == "closed-loop" ? loops : self) += 1;
    CHECK(loops == 1);
    CHECK(self == 1);
  }
}

TEST_CASE("S-curve stays one piece and carries label and arrow", "[fab]") {
  Design d = test::sCurveDesign();
  FabOptions o;
  FabResult r = runFab(d, o);
  checkLayout(d, o, r);
  CAPTURE(r.variantsTried, r.utilisationUsed, r.pieceBreadth, r.pieceAreaFraction);
  REQUIRE(r.pieces.size() == 1);
  CHECK(r.splits.empty());
  bool label = false;
  int scored = 0;
  for (const Mark& m : r.pieces[0].marks) {
    if (m.shape == Mark::Shape::Text && m.text == "R1") label = true;
    if (m.shape == Mark::Shape::Path && m.kind == MarkKind::Score) ++scored;
  }
  CHECK(label);
  CHECK(scored >= 2);  // arrow shaft and head
}

TEST_CASE("self-overlapping spiral is split where it meets itself", "[fab]") {
  Design d = test::spiralDesign();
  FabOptions o;
  o.preferFewestPieces = true;  // the default prefers density and may split shorter
  FabResult r = runFab(d, o);
  checkLayout(d, o, r);
  CHECK(r.pieces.size() == 2);
  REQUIRE(!r.splits.empty());
  CHECK(r.splits[0].reason == "self-intersection");
  // Join marks on both sides of the split.
  for (const SplitInfo& s : r.splits) {
    int pieces = 0;
    for (const Piece& p : r.pieces)
      for (const Mark& m : p.marks)
        if (m.shape == Mark::Shape::Text && m.text == s.join) {
          ++pieces;
          break;
        }
    CHECK(pieces == 2);
  }
}

TEST_CASE("ribbon longer than the bed is split into the fewest pieces", "[fab]") {
  Design d = test::longStraightDesign(2500, 10);
  FabOptions o;
  o.bedWidth = 600;
  o.bedHeight = 400;
  FabResult r = runFab(d, o);
  checkLayout(d, o, r);
  // Usable diagonal ~ 680 mm; tabs of 20 mm: 2500 mm needs 4 pieces, never more than 5.
  CHECK(r.pieces.size() >= 4);
  CHECK(r.pieces.size() <= 5);
  for (const SplitInfo& s : r.splits) CHECK(s.reason == "bed");
}

TEST_CASE("woven grid: crossings marked with their ids, dense nesting on small beds", "[fab]") {
  Design d = test::gridDesign(6, 420, 60, 10);
  for (auto bed : {std::pair<double, double>{1000, 610}, {300, 200}}) {
    FabOptions o;
    o.bedWidth = bed.first;
    o.bedHeight = bed.second;
    o.marks = bed.first > 500 ? MarkStyle::Holes : MarkStyle::Dots;
    FabResult r = runFab(d, o);
    checkLayout(d, o, r);
    std::set<int> marked;
    for (const Piece& p : r.pieces)
      for (int c : p.crossings) CHECK(marked.insert(c).second);  // each crossing on exactly one piece
    for (const DesignRibbon& rib : d.ribbons)
      for (const RibbonCrossingRef& c : rib.crossings) CHECK(marked.count(c.crossing) == 1);
    if (bed.first > 500) {
      CHECK(r.sheets.size() == 1);
      int holes = 0;
      for (const Piece& p : r.pieces)
        for (const Mark& m : p.marks)
          if (m.shape == Mark::Shape::Circle && m.kind == MarkKind::Cut) ++holes;
      CHECK(holes == (int)marked.size());
    }
  }
}

TEST_CASE("SVG and PDF pages are the bed size in mm; report lists pieces and sheets", "[fab]") {
  Design d = test::gridDesign(4, 300, 60, 8);
  FabOptions o;
  o.bedWidth = 400;
  o.bedHeight = 250;
  FabResult r = runFab(d, o);
  checkLayout(d, o, r);
  auto dir = test::tempDir("fab-out");
  auto files = writeFabOutputs(r, d, o, dir.string());
  REQUIRE(files.size() == 2 * r.sheets.size() + 5);  // SVG + DXF per sheet, pieces.svg/.dxf, PDFs, report
  for (size_t s = 0; s < r.sheets.size(); ++s) {
    char name[32];
    std::snprintf(name, sizeof name, "sheet-%02zu.svg", s + 1);
    std::string svg = slurp(dir / name);
    std::smatch m;
    REQUIRE(std::regex_search(svg, m, std::regex("<svg[^>]*width=\"([0-9.]+)mm\" height=\"([0-9.]+)mm\" viewBox=\"0 0 ([0-9.]+) ([0-9.]+)\"")));
    CHECK(std::stod(m[1]) == Approx(400));
    CHECK(std::stod(m[2]) == Approx(250));
    CHECK(std::stod(m[3]) == Approx(400));
    CHECK(std::stod(m[4]) == Approx(250));
    CHECK(svg.find("fill:none;stroke:#ff0000;stroke-width:0.0254") != std::string::npos);  // cut
    CHECK(svg.find("fill:none;stroke:#0000ff;stroke-width:0.0254") != std::string::npos);  // score
  }
  std::string pdf = slurp(dir / "cutplan.pdf");
  std::regex box("/MediaBox \\[ *0 0 ([0-9.]+) ([0-9.]+) *\\]");
  int pages = 0;
  for (auto it = std::sregex_iterator(pdf.begin(), pdf.end(), box); it != std::sregex_iterator(); ++it) {
    ++pages;
    CHECK(std::stod((*it)[1]) * 25.4 / 72 == Approx(400).epsilon(1e-5));
    CHECK(std::stod((*it)[2]) * 25.4 / 72 == Approx(250).epsilon(1e-5));
  }
  CHECK(pages >= (int)r.sheets.size());
  std::string tpl = slurp(dir / "templates-a4.pdf");
  std::smatch tm;
  REQUIRE(std::regex_search(tpl, tm, box));
  CHECK(std::stod(tm[1]) * 25.4 / 72 == Approx(210).epsilon(1e-5));
  CHECK(std::stod(tm[2]) * 25.4 / 72 == Approx(297).epsilon(1e-5));
  std::string rep = slurp(dir / "fab_report.json");
  CHECK(rep.find("\"utilisation\"") != std::string::npos);
  CHECK(rep.find("\"pieces\"") != std::string::npos);
  CHECK(rep.find("\"splits\"") != std::string::npos);
}

TEST_CASE("past the time budget the rest is shelf packed, still valid", "[fab]") {
  Design d = test::gridDesign(6, 420, 60, 10);
  FabOptions o;
  o.bedWidth = 500;
  o.bedHeight = 300;
  o.budgetSeconds = 1e-9;
  FabResult r = runFab(d, o);
  CHECK(r.budgetExceeded);
  checkLayout(d, o, r);
}

TEST_CASE("progress hook can cancel", "[fab]") {
  Design d = test::gridDesign(3, 200, 50, 8);
  FabOptions o;
  int calls = 0;
  o.progress = [&](double, const std::string&) { return ++calls < 2; };
  FabResult r = runFab(d, o);
  CHECK(r.status == "cancelled");
}

TEST_CASE("bad options and designs are input errors", "[fab]") {
  Design d = test::sCurveDesign();
  FabOptions o;
  o.margin = 400;
  CHECK_THROWS_AS(runFab(d, o), InputError);
  Design wide = test::longStraightDesign(300, 500);
  FabOptions small;
  small.bedWidth = 300;
  small.bedHeight = 200;
  CHECK_THROWS_AS(runFab(wide, small), InputError);
  Design bad = test::sCurveDesign();
  bad.ribbons[0].restLengths[3] = -1;
  CHECK_THROWS_AS(runFab(bad, FabOptions{}), InputError);
  FabOptions work;
  work.workSeconds = -1;  // the work budget (CPU s) must be >= 0 (0 = 3/4 of the wall budget)
  CHECK_THROWS_AS(runFab(d, work), InputError);
  work.workSeconds = NAN;
  CHECK_THROWS_AS(runFab(d, work), InputError);
}

namespace {
// Over/under symbols of a result: (crossing id, ribbon id, filled) per symbol mark.
struct Symbol {
  int crossing, ribbon;
  bool filled;
};
std::vector<Symbol> overUnderSymbols(const Design& d, const FabResult& r) {
  std::vector<Symbol> out;
  for (const Piece& p : r.pieces)
    for (const Mark& m : p.marks)
      if (m.shape == Mark::Shape::Text && m.crossing >= 0 && (m.text == "O" || m.text == "U")) {
        CHECK(m.kind == MarkKind::Engrave);
        out.push_back({m.crossing, d.ribbons[p.ribbon].id, m.text == "O"});
      }
  return out;
}
}  // namespace

TEST_CASE("over/under letters: one per crossing mark, O where the ribbon goes over, U under", "[fab]") {
  Design d = test::gridDesign(6, 420, 60, 10);
  // crossing normals all +z at the origin: the guide's orientation test gives "outside" = +normal
  FabOptions o;
  FabResult r = runFab(d, o);
  checkLayout(d, o, r);
  CHECK(r.normalsPointOutside);
  std::vector<Symbol> syms = overUnderSymbols(d, r);
  size_t refs = 0;
  for (const DesignRibbon& rib : d.ribbons) refs += rib.crossings.size();
  REQUIRE(syms.size() == refs);
  int over = 0;
  for (const Symbol& s : syms) {
    const DesignRibbon* rib = nullptr;
    for (const DesignRibbon& x : d.ribbons)
      if (x.id == s.ribbon) rib = &x;
    REQUIRE(rib);
    bool expect = false;
    for (const RibbonCrossingRef& c : rib->crossings)
      if (c.crossing == s.crossing) expect = c.over;
    CHECK(s.filled == expect);
    over += s.filled;
  }
  CHECK(over > 0);
  CHECK(over < (int)syms.size());  // both kinds occur (the grid alternates)
  // the piece lists agree with the marks
  for (const Piece& p : r.pieces) CHECK(p.crossingOver.size() == p.crossings.size());
  // flipping one crossing in the design flips its symbol
  Design f = d;
  f.ribbons[0].crossings[0].over = !f.ribbons[0].crossings[0].over;
  FabResult rf = runFab(f, o);
  for (const Symbol& s : overUnderSymbols(f, rf))
    if (s.crossing == f.ribbons[0].crossings[0].crossing) CHECK(s.filled == f.ribbons[0].crossings[0].over);
}

// Identical curved strips (arcs, sine waves) nest into each other's concavity: parallel copies
// stacked at the spacing, so the used box is far smaller than the sum of their bounding boxes.
// The thresholds sit below the measured values (arcs 0.459, waves 0.474 on 2026-12-14; a
// translated stack of these arcs cannot be concentric, so its steep ends need a vertical pitch
// of (width + spacing) / cos 45 degrees) and far above what bounding-box packing can reach
// (each strip fills only 13-14 % of its own box).
TEST_CASE("identical curved strips interlock: used-area utilisation", "[fab][nest]") {
  auto strips = [](int count, int edges, double edgeLength, double width, auto turn) {
    Design d;
    for (int i = 0; i < count; ++i) {
      DesignRibbon r = test::arcRibbon(i + 1, edges, edgeLength, 0.0, width, false);
      for (int k = 1; k < edges; ++k) r.turningAngles[k] = turn(k);
      d.ribbons.push_back(r);
    }
    return d;
  };
  struct Case {
    const char* name;
    Design d;
    double minUsed;
  };
  // 12 arcs: 400 mm, 90 degrees of turning (radius ~255 mm), 10 mm wide.
  // 10 sine waves: 600 mm, one full period, peak turning 1.2 degrees per 5 mm edge, 8 mm wide.
  std::vector<Case> cases{
      {"arcs", strips(12, 80, 5.0, 10, [](int) { return (M_PI / 2) / 80; }), 0.42},
      {"waves", strips(10, 120, 5.0, 8, [](int k) { return 0.021 * std::sin(2 * M_PI * k / 120); }), 0.44}};
  for (Case& c : cases) {
    INFO(c.name);
    FabOptions o;
    o.pieceAreaFraction = 1;  // one piece per strip: this tests the nester, not the splitting
    FabResult r = runFab(c.d, o);
    checkLayout(c.d, o, r);
    REQUIRE(r.pieces.size() == c.d.ribbons.size());
    REQUIRE(r.sheets.size() == 1);
    // Sum of the strips' own (best-fit) bounding boxes: what box packing could at best fill.
    double boxes = 0, area = 0;
    for (const Piece& p : r.pieces) {
      Box b = boundingBox(p.placedOutline);
      boxes += b.width() * b.height();
      area += p.area;
    }
    INFO("used-area utilisation " << r.utilisationUsed << ", own boxes " << area / boxes);
    CHECK(r.utilisationUsed > c.minUsed);
    CHECK(r.utilisationUsed > 2.5 * area / boxes);
  }
}

// Labels follow the centreline: on a tightly curved strip (radius 20 mm, 10 mm wide) every
// character cell sits on the centreline, turned with the local tangent, and its whole cell
// (textWidth / size wide, text height tall) lies inside the cut outline.
TEST_CASE("labels on curved pieces follow the centreline and stay inside the strip", "[fab][labels]") {
  Design d;
  d.ribbons.push_back(test::arcRibbon(12, 100, 1.0, 0.05, 10, false));  // 100 mm at radius 20 mm
  RibbonCrossingRef c;
  c.crossing = 345;
  c.arclength = 50;
  c.edge = 50;
  d.ribbons[0].crossings.push_back(c);
  FabOptions o;
  FabResult r = runFab(d, o);
  checkLayout(d, o, r);
  int texts = 0, glyphs = 0;
  for (const Piece& p : r.pieces) {
    std::vector<double> cum = cumulativeLengths(p.centerline);
    for (const Mark& m : p.marks) {
      if (m.shape != Mark::Shape::Text) continue;
      ++texts;
      REQUIRE(m.glyphCenters.size() == m.text.size());
      REQUIRE(m.glyphAngles.size() == m.text.size());
      const double adv = 0.62 * m.height;  // fab's character cell (detail::textWidth)
      for (size_t k = 0; k < m.text.size(); ++k) {
        ++glyphs;
        const Vec2 g = m.glyphCenters[k];
        double onLine = INFINITY;
        for (size_t i = 0; i + 1 < p.centerline.size(); ++i)
          onLine = std::min(onLine, pointSegmentDistance(g, p.centerline[i], p.centerline[i + 1]));
        CHECK(onLine < 1e-9);
        const Vec2 t{std::cos(m.glyphAngles[k]), std::sin(m.glyphAngles[k])}, n{-t.y, t.x};
        for (double a : {-0.5, 0.5})
          for (double b : {-0.5, 0.5}) CHECK(pointInPolygon(g + t * (a * adv) + n * (b * m.height), p.outline));
      }
      // The cells turn with the strip: a multi-character label bends by the arc's turning.
      if (m.text.size() >= 3) {
        double turn = m.glyphAngles.back() - m.glyphAngles.front();
        double span = (m.glyphCenters.back() - m.glyphCenters.front()).norm();
        // curvature 1/20 mm; the tangents are per 1 mm edge, so up to one edge's turn (0.05) off
        CHECK(std::fabs(turn) == Approx(span / 20).margin(0.051));
        CHECK(std::fabs(turn) > 0.1);
      }
    }
  }
  CHECK(texts >= 2);  // the ribbon label and the crossing id at least
  CHECK(glyphs >= 5);
  auto dir = test::tempDir("fab-curved-labels");
  REQUIRE_NOTHROW(writeFabOutputs(r, d, o, dir.string()));
}

// Similar (not identical) arcs: 12 strips of 360-440 mm turning 80-100 degrees, 10 mm wide,
// one piece each. They stack as near-parallel copies, so the used area is filled far above
// what bounding-box shelves give; the same design shelf packed (a budget too small for any
// no-fit polygon) must stay below the threshold, so the check can fail. Measured 2026-12-14:
// nested 0.415 (trial plan + jostle, at load 8), shelf packed 0.11. Two runs give the same layout (the trial
// plan is fixed; the work budget is far from reached on 12 pieces).
TEST_CASE("similar arcs stack: used area far above shelf packing, deterministic", "[fab][nest]") {
  Design d;
  for (int i = 0; i < 12; ++i) {
    const int edges = 72 + 4 * (i % 5);                        // 360-440 mm
    const double total = (80.0 + 20.0 * ((i * 7) % 12) / 11.0) * M_PI / 180;  // 80-100 degrees
    DesignRibbon r = test::arcRibbon(i + 1, edges, 5.0, total / edges, 10, false);
    d.ribbons.push_back(r);
  }
  FabOptions o;
  o.pieceAreaFraction = 1;  // one piece per strip: this tests the nester
  FabResult r = runFab(d, o);
  checkLayout(d, o, r);
  REQUIRE(r.pieces.size() == 12);
  REQUIRE(r.sheets.size() == 1);
  INFO("used-area utilisation " << r.utilisationUsed << " after " << r.nestTrials << " trials, kept "
                                << r.nestTrial << ", jostled " << r.nestJostled);
  const double threshold = 0.38;
  CHECK(r.utilisationUsed > threshold);

  FabResult again = runFab(d, o);
  REQUIRE(again.pieces.size() == r.pieces.size());
  for (size_t i = 0; i < r.pieces.size(); ++i) {
    CHECK(again.pieces[i].place.t.x == r.pieces[i].place.t.x);
    CHECK(again.pieces[i].place.t.y == r.pieces[i].place.t.y);
    CHECK(again.pieces[i].place.angle == r.pieces[i].place.angle);
  }

  FabOptions shelf = o;
  shelf.budgetSeconds = 1e-9;  // past the budget at once: bounding-box shelves
  FabResult s = runFab(d, shelf);
  checkLayout(d, shelf, s);
  REQUIRE(s.budgetExceeded);
  INFO("shelf packed " << s.utilisationUsed);
  CHECK(s.utilisationUsed < threshold);
}

TEST_CASE("strips laid end to end sit at the spacing: nesting shapes end just past the outline", "[fab][nest]") {
  // Four straight 240 x 10 mm strips on a bed whose usable band (980 x 12 mm) holds one row:
  // end to end at 3 mm they take 4 x 240 + 3 x 3 = 969 mm. Nesting shapes whose ends reached a
  // whole tube radius (half-width + spacing/2 = 6.5 mm) past the outline would need 4 x 253 mm
  // and a second sheet.
  Design d;
  for (int i = 0; i < 4; ++i) d.ribbons.push_back(test::arcRibbon(i + 1, 48, 5.0, 0.0, 10, false));
  FabOptions o;
  o.bedWidth = 1000;
  o.bedHeight = 32;
  o.pieceAreaFraction = 1;
  FabResult r = runFab(d, o);
  checkLayout(d, o, r);
  REQUIRE(r.pieces.size() == 4);
  CHECK(r.sheets.size() == 1);
  CHECK(r.utilisationUsed > 0.95);  // 9600 mm^2 of strips in a 969 x 10 mm box: 0.99
  // The nesting shape extends spacing/2 (+ 1 um) past each flat end, and a tube radius sideways.
  for (const Piece& p : r.pieces) {
    Box b = boundingBox(p.nestShape), ob = boundingBox(p.outline);
    CHECK(b.width() - ob.width() == Approx(o.spacing + 2e-3).margin(1e-6));
    CHECK(b.height() - ob.height() == Approx(o.spacing + 2e-3).margin(1e-6));
  }
}

// Variable-width strips (the paper's density-based widths, e.g. 0.5-1.5 x on the Klein bottle):
// the nesting shape follows the strip's own width along its length. It must still contain the
// outline grown by spacing/2 (every outline point inside it, at least spacing/2 from its
// boundary, sampled along every outline edge), and it must be clearly smaller than a uniform
// tube at the widest width (which is what a single tube radius per piece gives).
TEST_CASE("variable-width strips: nesting shapes follow the width and contain the grown outline", "[fab][nest]") {
  Design d;
  const int edges = 120;
  for (int i = 0; i < 4; ++i) {
    DesignRibbon r = test::arcRibbon(i + 1, edges, 4.0, 0.0, 3, false);
    for (int k = 1; k < edges; ++k) r.turningAngles[k] = (i % 2 ? 0.012 : 0.006) * std::sin(2 * M_PI * k / edges + i);
    // Width 3 -> 9 -> 3 mm along the strip (piecewise linear, like the density-based widths).
    for (int k = 0; k < edges; ++k) r.widths[k] = 3 + 6 * (1 - std::fabs(2.0 * k / (edges - 1) - 1));
    d.ribbons.push_back(r);
  }
  FabOptions o;
  o.pieceAreaFraction = 1;
  FabResult r = runFab(d, o);
  checkLayout(d, o, r);
  REQUIRE(r.pieces.size() == 4);
  for (const Piece& p : r.pieces) {
    const Polygon& S = p.nestShape;
    REQUIRE(isSimplePolygon(S));
    double nearest = INFINITY;
    const size_t n = p.outline.size();
    for (size_t i = 0; i < n; ++i)
      for (int t = 0; t < 4; ++t) {
        const Vec2 q = p.outline[i] + (p.outline[(i + 1) % n] - p.outline[i]) * (t / 4.0);
        REQUIRE(pointInPolygon(q, S));
        for (size_t j = 0; j < S.size(); ++j) nearest = std::min(nearest, pointSegmentDistance(q, S[j], S[(j + 1) % S.size()]));
      }
    CHECK(nearest >= 0.5 * o.spacing - 1e-9);
    double maxHalf = 0;
    for (double h : p.halfWidths) maxHalf = std::max(maxHalf, h);
    // One tube radius per piece (the widest half-width + the simplification tolerance +
    // spacing/2) covers at least this much; the 3-9-3 mm strip's own width gives about 0.78 of it.
    const double uniformTube = p.length * (2 * (maxHalf + o.simplifyTolerance) + o.spacing);
    INFO("nesting shape " << std::fabs(signedArea(S)) << " mm^2, uniform tube " << uniformTube);
    CHECK(std::fabs(signedArea(S)) < 0.85 * uniformTube);
  }
}

// Local search over the piece order (after the fixed trial plan and the jostles): on 12 similar
// arcs it must find at least one order that lays out better than every trial of the plan, and
// the kept layout is never worse than without the search; it verifies like any other layout.
TEST_CASE("local search over the order improves on the trial plan", "[fab][nest]") {
  Design d;
  for (int i = 0; i < 12; ++i) {
    const int edges = 72 + 4 * (i % 5);                                      // 360-440 mm
    const double total = (80.0 + 20.0 * ((i * 7) % 12) / 11.0) * M_PI / 180;  // 80-100 degrees
    d.ribbons.push_back(test::arcRibbon(i + 1, edges, 5.0, total / edges, 10, false));
  }
  FabOptions o;
  o.pieceAreaFraction = 1;
  o.searchMoves = 0;
  FabResult plain = runFab(d, o);
  checkLayout(d, o, plain);
  CHECK(plain.nestSearched == 0);
  o.searchMoves = 60;
  FabResult searched = runFab(d, o);
  checkLayout(d, o, searched);
  REQUIRE(searched.sheets.size() == 1);
  INFO("used area: plan " << plain.utilisationUsed << ", with the search " << searched.utilisationUsed << " ("
                          << searched.nestSearched << " moves kept)");
  CHECK(searched.nestSearched > 0);
  CHECK(searched.utilisationUsed > plain.utilisationUsed);
}

// Free space enclosed by a concave piece is usable: a 270-degree arc (radius ~64 mm, 10 mm wide,
// a 137 x 117 mm box) fills the 145 x 120 mm work area (bed 165 x 140, margin 10) so tightly that a
// 60 mm straight strip fits nowhere on the sheet except inside the arc's bay, where the no-fit
// polygon of the pair has a pocket. Both must go on one sheet, verified exactly.
TEST_CASE("a short strip nests inside the bay of a C-shaped strip", "[fab][nest]") {
  Design d;
  d.mmPerUnit = 1;
  d.ribbons.push_back(test::arcRibbon(1, 60, 5.0, 1.5 * M_PI / 60, 10, false));
  d.ribbons.push_back(test::arcRibbon(2, 12, 5.0, 0.0, 10, false));
  FabOptions o;
  o.bedWidth = 165;
  o.bedHeight = 140;
  o.pieceAreaFraction = 1;  // one piece per ribbon: this tests the nester, not the splitting
  FabResult r = runFab(d, o);
  checkLayout(d, o, r);
  REQUIRE(r.pieces.size() == 2);
  CHECK(r.sheets.size() == 1);
  // the straight strip lies within the arc's bounding box (there is no room beside the arc)
  const Piece* arc = nullptr;
  const Piece* strip = nullptr;
  for (const Piece& p : r.pieces) (p.ribbon == 0 ? arc : strip) = &p;
  REQUIRE(arc);
  REQUIRE(strip);
  const Box a = boundingBox(arc->placedOutline), s = boundingBox(strip->placedOutline);
  INFO("arc box " << a.width() << " x " << a.height() << ", strip box " << s.width() << " x " << s.height());
  CHECK(std::max(a.width(), a.height()) > 135);
  CHECK(std::min(a.width(), a.height()) > 115);
  CHECK(s.width() * s.height() < 0.1 * a.width() * a.height());
  CHECK(s.xmin >= a.xmin);
  CHECK(s.xmax <= a.xmax);
  CHECK(s.ymin >= a.ymin);
  CHECK(s.ymax <= a.ymax);
}
