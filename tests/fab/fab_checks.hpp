// Layout checks shared by the fab tests (issue 5, item 7): simple pieces, inside the sheet minus
// the margin, pairwise spacing (exact, plus an independent double check), length preserved.
#pragma once
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>

#include "weft/design.hpp"
#include "weft/fab/exact.hpp"
#include "weft/fab/fab.hpp"

namespace weft::test {

using weft::Design;
using weft::fab::cross;
using weft::fab::FabOptions;
using weft::fab::FabResult;
using weft::fab::isSimplePolygon;
using weft::fab::Piece;
using weft::fab::pointSegmentDistance;
using weft::fab::Polygon;
using weft::fab::separatedAtLeast;
using weft::fab::SheetInfo;
using weft::fab::signedArea;
using weft::fab::Vec2;

inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Independent double-precision simplicity check (brute force, proper crossings and touching).
inline bool bruteSimple(const Polygon& P) {
  const size_t n = P.size();
  auto orient = [](const Vec2& a, const Vec2& b, const Vec2& c) { return cross(b - a, c - a); };
  for (size_t i = 0; i < n; ++i)
    for (size_t j = i + 1; j < n; ++j) {
      if (j == i + 1 || (i == 0 && j == n - 1)) continue;
      const Vec2 &a = P[i], &b = P[(i + 1) % n], &c = P[j], &d = P[(j + 1) % n];
      double o1 = orient(a, b, c), o2 = orient(a, b, d), o3 = orient(c, d, a), o4 = orient(c, d, b);
      if (((o1 > 0 && o2 < 0) || (o1 < 0 && o2 > 0)) && ((o3 > 0 && o4 < 0) || (o3 < 0 && o4 > 0))) return false;
    }
  return true;
}

inline double minBoundaryDistance(const Polygon& a, const Polygon& b) {
  double best = INFINITY;
  for (const Vec2& p : a)
    for (size_t j = 0; j < b.size(); ++j) best = std::min(best, pointSegmentDistance(p, b[j], b[(j + 1) % b.size()]));
  for (const Vec2& p : b)
    for (size_t j = 0; j < a.size(); ++j) best = std::min(best, pointSegmentDistance(p, a[j], a[(j + 1) % a.size()]));
  return best;
}

// thorough: also the independent O(n^2) double checks (slow on big designs).
inline void checkLayout(const Design& d, const FabOptions& o, const FabResult& r, bool thorough = true) {
  REQUIRE(r.status == "ok");
  REQUIRE(!r.pieces.empty());
  REQUIRE(!r.sheets.empty());
  CHECK(r.overlapsFound == 0);
  CHECK(r.offSheetFound == 0);
  CHECK(r.nonSimpleFound == 0);
  std::set<int> seen;
  for (const SheetInfo& s : r.sheets)
    for (int p : s.pieces) CHECK(seen.insert(p).second);
  CHECK(seen.size() == r.pieces.size());
  for (const Piece& p : r.pieces) {
    REQUIRE(p.sheet >= 0);
    CHECK(isSimplePolygon(p.placedOutline));
    if (thorough) CHECK(bruteSimple(p.placedOutline));
    CHECK(signedArea(p.outline) > 0);
    for (const Vec2& v : p.placedOutline) {  // exact: plain double comparisons
      REQUIRE(v.x >= o.margin);
      REQUIRE(v.x <= o.bedWidth - o.margin);
      REQUIRE(v.y >= o.margin);
      REQUIRE(v.y <= o.bedHeight - o.margin);
    }
  }
  for (const SheetInfo& s : r.sheets)
    for (size_t i = 0; i < s.pieces.size(); ++i)
      for (size_t j = i + 1; j < s.pieces.size(); ++j) {
        const Polygon &a = r.pieces[s.pieces[i]].placedOutline, &b = r.pieces[s.pieces[j]].placedOutline;
        REQUIRE(separatedAtLeast(a, b, o.spacing));  // exact rational verdict
        if (thorough) CHECK(minBoundaryDistance(a, b) >= o.spacing - 1e-9);
      }
  // Centerline length preserved by splitting, up to the overlap tabs.
  for (size_t ri = 0; ri < d.ribbons.size(); ++ri) {
    double want = 0, got = 0;
    for (double l : d.ribbons[ri].restLengths) want += l * r.mmPerUnit;
    for (const Piece& p : r.pieces)
      if (p.ribbon == (int)ri) got += p.length - p.tab;
    CHECK(got == Approx(want).epsilon(1e-9));
  }
  CHECK(r.utilisation > 0);
  CHECK(r.utilisation <= 1);
}

}  // namespace weft::test
