// Internal interfaces between the fab pipeline steps (pieces.cpp, marks.cpp, nest.cpp,
// output_cairo.cpp, fab.cpp). Millimetres throughout.
#pragma once
#include <chrono>
#include <string>
#include <vector>

#include "weft/fab/fab.hpp"

namespace weft::fab::detail {

// Geometry of one candidate piece [s0, s1] of a planar ribbon and why it is (not) acceptable.
struct PieceCheck {
  bool outlineSimple = false, nestSimple = false, fits = false;
  bool ok() const { return outlineSimple && nestSimple && fits; }
  std::string reason() const { return fits ? "self-intersection" : "bed"; }
};

// Builds centerline, outline and nesting shape of the interval; fills `check`. The piece frame is
// the planar ribbon frame (no rotation yet). With a kerf, the exact grown cut line is built only
// when `finalPiece` (the splitting's trial intervals test the design outline against a bed and
// nesting shape that leave room for it, so the verdict is the same).
void buildPieceGeometry(const PlanarRibbon& r, double s0, double s1, const FabOptions& o, Piece& piece,
                        PieceCheck& check, bool finalPiece = true);

// Splits every ribbon into pieces (and records the splits). Crossing arclengths in mm per ribbon.
struct RibbonPlan {
  PlanarRibbon planar;
  std::vector<double> crossingS;    // mm, sorted, one pass
  std::vector<int> crossingIds;     // matching crossingS
  std::vector<char> crossingOver;   // matching crossingS: 1 = this ribbon on the outside there
  double width = 0;                 // max width (mm)
  double tab = 0;
};
struct JoinAtPiece;
void splitRibbon(const Design& d, int ribbonIndex, const RibbonPlan& plan, const FabOptions& o, FabResult& result,
                 int& joinCounter, std::vector<JoinAtPiece>& joins);

// Adds crossing marks, labels, direction arrow and join marks to every piece (after splitting).
struct JoinAtPiece {
  int piece = -1;
  double s = 0;          // ribbon arclength of the join line
  std::string label;
  bool onTab = false;    // true: the join line lies on this piece's tab (its end); false: its start
};
void addMarks(const Design& d, const std::vector<RibbonPlan>& plans, const FabOptions& o, FabResult& result,
              const std::vector<JoinAtPiece>& joins);

// CPU seconds used by this process so far (user + system, all threads).
double processCpuSeconds();

// Nests the pieces onto sheets; fills placements and sheet lists. The first layout trial runs
// to the end (shelf packing past o.budgetSeconds wall seconds, counted from `start`); further
// trials and the compaction pass run while the work (CPU seconds) since the call stays below
// `optionalWork` and the wall time below o.budgetSeconds (a safety stop).
void nestPieces(const FabOptions& o, FabResult& result, std::chrono::steady_clock::time_point start,
                double optionalWork);

// Exact verification of a finished layout (fills the *Found counters).
void verifyLayout(FabResult& result);

// Distance kept between a crossing centre and a split/tab (half the crossing ribbon + 1 mm).
inline double crossingClearance(double width) { return 0.5 * width + 1.0; }

// Text width estimate used to lay out labels (cairo's sans at font size h).
inline double textWidth(const std::string& s, double h) { return 0.62 * h * (double)s.size(); }

}  // namespace weft::fab::detail
