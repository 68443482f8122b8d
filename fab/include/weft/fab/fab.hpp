// weft fabrication: from a Design (planar ribbon rest shapes + crossings) to cut pieces nested on
// laser-cutter sheets, and the files that go with them (sheet-NN.svg, cutplan.pdf, paper
// templates, fab_report.json).
//
// Pipeline (all in millimetres; design lengths times mmPerUnit):
//   1. planar centerline of each ribbon (reference-notes §9.2) and crossing positions on it;
//   2. splitting into pieces: a piece is an arclength interval of a ribbon plus an overlap tab
//      past its end (closed ribbons always get one to reconnect); it must have a simple outline,
//      a simple spacing-inflated nesting shape, and fit the bed minus the margin at some
//      rotation. Splits go between crossings; greedy farthest cuts give the fewest pieces;
//   3. marks: crossing holes/dots and ids, ribbon label, direction arrow, join marks on both sides
//      of every split (scored/engraved, never cut except pin holes);
//   4. true-shape nesting: no-fit polygons (CGAL Minkowski sums) of the spacing-inflated shapes,
//      decreasing-area first fit over sheets, stepped (or free) rotations, a placement score,
//      a time budget; every placement is verified exactly (distance >= spacing, inside margin);
//   5. writing (separate step): cairo SVG/PDF at 1:1 mm, paper templates, JSON report.
//
// Usable from the GUI: runFab(design, options) returns a FabResult; writeFabOutputs writes it.
// FabOptions::progress is called between steps and pieces; returning false cancels.
#pragma once
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "weft/design.hpp"
#include "weft/fab/geometry.hpp"

namespace weft::fab {

enum class MarkStyle { Holes, Dots };
enum class LabelStyle { Filled, Stroke };  // labels as filled glyph outlines or single strokes
enum class MarkKind { Cut, Score, Engrave };  // red cut, blue scored line, black engraved fill

struct Mark {
  enum class Shape { Path, Circle, Text } shape = Shape::Path;
  MarkKind kind = MarkKind::Score;
  std::vector<Vec2> points;  // Path
  bool closed = false;       // Path
  Vec2 center;               // Circle centre / Text centre
  double radius = 0;         // Circle
  bool filled = false;       // Circle (engraved dot) or closed Path (engraved area)
  int crossing = -1;         // crossing id for the marks of a crossing (hole/dot, id, over/under letter)
  std::string text;          // Text
  double angle = 0;          // Text baseline direction (radians)
  double height = 3;         // Text cap height (mm)
  // Text that follows the centreline (curved pieces): per character of `text`, the centre of
  // its cell (detail::textWidth / size wide) on the centreline and the local baseline direction
  // (piece frame). Empty: straight text at center / angle.
  std::vector<Vec2> glyphCenters;
  std::vector<double> glyphAngles;
};

struct FabOptions {
  double bedWidth = 1000, bedHeight = 610;  // mm (Trotec Speedy 400 bed)
  double margin = 10;                       // mm kept free along the sheet edges
  double spacing = 3;                       // mm between parts (covers the kerf)
  double mmPerUnit = 0;                     // 0: the design's own scale
  double sizeMm = 0;                        // > 0: rescale so the woven model's largest extent is this
  MarkStyle marks = MarkStyle::Holes;
  double holeDiameter = 1.1;       // mm, pin holes at crossings
  double tabLength = 0;            // mm overlap tab; 0: max(20 mm, 2 ribbon widths)
  int rotations = 2;               // stepped rotations tried per piece (multiples of 360/n)
  bool freeRotation = false;       // also try orientations aligned with the piece's hull edges
  double budgetSeconds = 60;       // nesting time budget (wall); past it, remaining pieces are shelf packed
  // Work budget for the optional search (piece-size variants, layout trials, compaction) in CPU
  // seconds of the process; 0: 3/4 of the wall budget. CPU seconds grow far less with the load of
  // a shared machine than wall seconds, so the search (and the layout) is the same at any load
  // as long as the wall budget, a safety stop, is not reached.
  double workSeconds = 0;
  double simplifyTolerance = 0.4;  // mm, nesting shapes simplify the centerline this much
  // Local search after the trial plan and jostles: at most this many order changes of the best
  // layout are tried (while the work budget allows); 0 turns it off.
  int searchMoves = 400;
  // Largest bounding box (at the piece's best rotation) a piece may have, as a fraction of the
  // usable bed. 1 gives the fewest pieces; smaller values split sprawling curved pieces into
  // shorter ones that nest densely. 0 (auto): try a breadth limit of 8 widths, 1/4, 14 widths,
  // 1/16, 1/8, 1 and 1/2 (in that order, while the budget allows) and keep the layout with the
  // fewest sheets, then the best used-area utilisation.
  double pieceAreaFraction = 0;
  // > 0: also limit every piece's breadth (the short side of its best-fit bounding box) to this
  // many mm, so curved pieces stay nearly straight bands that stack in rows. 0: no limit (the
  // automatic choice also tries 8 and 14 ribbon widths, at least 1/20 and 1/10 of the usable
  // bed's short side).
  double pieceBreadth = 0;
  // Automatic choice between piece-size variants: fewest sheets, then the best used-area
  // utilisation; with preferFewestPieces, fewest sheets, then the fewest pieces.
  bool preferFewestPieces = false;
  int threads = 2;                 // threads computing no-fit polygons (TBB)
  std::string paper = "a4";        // a4 | letter
  double paperOverlap = 10;        // mm shared by neighbouring template pages (tiled templates)
  // Paper templates: "nested" places the pieces directly on the printable area of each page
  // (a second split + nest with the page as the bed: pieces longer than a page get the usual
  // join marks, nothing else is taped); "tiled" tiles the laser sheets over pages.
  std::string templates = "nested";
  // Laser kerf (mm): every outer cut line is offset outward and every hole inward by kerf/2
  // (exact Minkowski offset), so the parts come out at their design size; the spacing is kept
  // between the offset cut lines.
  double kerf = 0;
  double cutSpeed = 20;            // mm/s, for the job summary's estimated cutting time
  bool dxfSingleLayer = false;     // DXF: everything on layer 0, colour 7
  // Labels in the SVG/PDF sheets: filled outlines (raster engraving) or single strokes (scored);
  // the DXF's ENGRAVE layer always holds single strokes (no DXF TEXT, no fonts needed).
  LabelStyle labels = LabelStyle::Filled;
  // Progress hook: fraction in [0,1] and the current step; return false to cancel.
  std::function<bool(double, const std::string&)> progress;
};

struct Piece {
  int ribbon = -1;         // index in Design::ribbons
  std::string label;       // DesignRibbon::label ("R3")
  int part = 1, parts = 1; // 1-based part index along the ribbon, and count
  double s0 = 0, s1 = 0;   // rest arclength interval on the ribbon (mm, s1 includes the tab)
  double tab = 0;          // overlap tab length at the end of the piece (mm)
  Polyline centerline;     // piece frame
  std::vector<double> halfWidths;  // per centerline edge
  Polygon outline;         // cut line, simple, counter-clockwise (piece frame): designOutline grown by kerf/2
  Polygon designOutline;   // the part's own outline (the cut line without kerf compensation)
  Polygon nestShape;       // outline grown by >= spacing/2, simplified (piece frame)
  std::vector<Mark> marks; // piece frame
  std::vector<int> crossings;  // crossing ids marked on this piece
  // Per entry of `crossings`: 1 = this ribbon goes over there (on the outside of the model, the
  // weaving guide's "over"), marked by the letter "O"; 0 = under, the letter "U".
  std::vector<int> crossingOver;
  double length = 0;       // centerline length including the tab (mm)
  double area = 0;         // designOutline area (mm^2): the part
  double cutArea = 0;      // outline area (mm^2): the part plus the kerf compensation
  double fitAngle = 0;     // a rotation at which the piece fits the bed
  // Placement (filled by nesting).
  int sheet = -1;
  Rigid2 place;            // piece frame -> sheet (mm, origin at the sheet's lower-left corner)
  Polygon placedOutline;
};

struct SplitInfo {
  int ribbon = -1;
  std::string label;     // ribbon label
  std::string join;      // join label printed on both sides ("J4")
  double arclength = 0;  // mm along the ribbon where the next piece starts
  std::string reason;    // "self-intersection", "bed", "closed-loop"
};

struct SheetInfo {
  int index = 0;  // 0-based; files are numbered from 1
  std::vector<int> pieces;
  double usedArea = 0;  // outline area on the sheet
  double utilisation = 0;
};

// What the cutter does for a layout (fab_report.json "job", printed by `weft fab`).
struct JobSummary {
  double cutLength = 0;     // mm: outlines and pin holes (the kerf-compensated lines)
  double scoreLength = 0;   // mm: scored lines (joins, arrows, hollow symbols)
  double engraveLength = 0; // mm: single-stroke labels (as the DXF has them)
  int pierces = 0;          // closed cut paths (one pierce each)
  int sheets = 0;
  double materialArea = 0;  // mm^2: sheets x bed area
  double usedBoxArea = 0;   // mm^2: sum over sheets of the bounding box of the parts on it
  double partArea = 0;      // mm^2: the parts themselves (design outlines)
  double cutSpeed = 0;      // mm/s
  double cutSeconds = 0;    // cutLength / cutSpeed
  double scoreSeconds = 0;  // scoreLength / cutSpeed (scoring usually runs faster)
};
JobSummary summariseJob(const struct FabResult& result, double cutSpeed);

struct FabResult {
  std::string status = "ok";  // ok | cancelled | failed
  std::string message;
  double mmPerUnit = 1;
  double bedWidth = 0, bedHeight = 0, margin = 0, spacing = 0, kerf = 0;
  JobSummary job;
  std::vector<Piece> pieces;
  std::vector<SheetInfo> sheets;
  std::vector<SplitInfo> splits;
  double totalOutlineArea = 0;
  double utilisation = 0;          // outline area / (sheets x sheet area)
  double utilisationUsed = 0;      // outline area / union of the used part of every sheet (bbox)
  // "over" on the pieces is the guide's: the ribbon on the outside of the model (crossing normals
  // point outward when true, as render/src/guide.cpp decides).
  bool normalsPointOutside = true;
  double totalRibbonLength = 0;    // mm, sum of ribbon rest lengths
  bool budgetExceeded = false;
  double pieceAreaFraction = 1;  // the piece-size limit of the kept layout
  double pieceBreadth = 0;       // and its breadth limit (mm, 0 = none)
  int variantsTried = 1;
  // Nesting of the kept variant: layout trials completed, which one was kept (index into the
  // nester's trial list: 0 gravity full width, 1 used box, 2 skyline waste, then gravity in
  // narrower strips and others, see docs/fab.md),
  // no-fit polygons computed, pieces moved by the compaction pass.
  int nestTrials = 0, nestTrial = -1, nfpsComputed = 0, compactionMoves = 0;
  int nestJostled = 0;    // jostle passes (re-layouts in the previous layout's height order) behind the kept one
  int nestSearched = 0;   // accepted local-search moves (order changes) behind the kept one
  double workNest = 0;    // CPU seconds of the process spent nesting (kept variant)
  double workNfp = 0;     // of which on no-fit polygons
  double workTotal = 0;   // CPU seconds of the process for the whole run
  double secondsNfp = 0;  // wall seconds spent computing no-fit polygons (kept variant)
  int overlapsFound = 0, offSheetFound = 0, nonSimpleFound = 0;  // exact verification counts
  int labelsShrunk = 0;    // text marks set smaller than their piece's text size to fit
  int labelsUnplaced = 0;  // text marks that found no free place on their piece (left out)
  double secondsSplit = 0, secondsNest = 0, secondsVerify = 0;  // of the kept variant
  double secondsTotal = 0;  // all variants
  std::vector<std::string> warnings;
  // The paper templates' own layout (FabOptions::templates == "nested"): the pieces split and
  // nested with the printable area of a page as the bed; null for tiled templates.
  std::shared_ptr<const FabResult> paper;
};

// Printable content area of a template page (mm): the page less an 8 mm margin and a 10 mm
// label band.
void templatePageArea(const std::string& paper, double& width, double& height);

// Runs steps 1-4. Throws InputError for a design that cannot be fabricated as asked (bad scale,
// a ribbon wider than the bed); other problems are reported in FabResult::status/warnings.
FabResult runFab(const Design& design, const FabOptions& options);

// Step 5: writes sheet-NN.svg, cutplan.pdf, templates-<paper>.pdf and fab_report.json into dir
// (created if needed; every file written atomically). Returns the written paths.
std::vector<std::string> writeFabOutputs(const FabResult& result, const Design& design, const FabOptions& options,
                                         const std::string& dir);

// --- building blocks (exposed for tests and the GUI) ---

// Planar centerline of a ribbon in mm (first vertex at the origin, heading 0). For a closed
// ribbon the edge list is repeated `repeatClosed` times so intervals may wrap around.
struct PlanarRibbon {
  Polyline points;                 // vertices
  std::vector<double> cum;         // arclength at each vertex
  std::vector<double> halfWidths;  // per edge
  double length = 0;               // one pass over the ribbon
  bool closed = false;
};
PlanarRibbon planarRibbon(const DesignRibbon& ribbon, double mmPerUnit, int repeatClosed = 3);
// Sub-chain of a planar ribbon between arclengths s0 < s1 (interpolated end points).
void extractInterval(const PlanarRibbon& r, double s0, double s1, Polyline& points, std::vector<double>& halfWidths);

// Ink boxes of the glyphs of a text mark of a placed piece as the SVG/PDF draw it (cairo's text
// extents of DejaVu Sans), one quad per glyph (sheet frame).
std::vector<Polygon> textMarkGlyphBoxes(const Mark& m, const Rigid2& place);

// Label legibility of placed pieces as drawn: text marks whose glyph boxes overlap another text
// mark's, a crossing hole/dot, a scored line (join line, arrow), or leave their piece's cut line.
struct LabelCollisions {
  int labels = 0;           // text marks checked
  int withLabel = 0;        // pairs of text marks
  int withMark = 0;         // (text mark, hole/dot or scored line) pairs
  int withCut = 0;          // text marks crossing or outside the cut line
  int total() const { return withLabel + withMark + withCut; }
};
LabelCollisions countLabelCollisions(const std::vector<const Piece*>& pieces);

// Writes the report JSON text (used by writeFabOutputs).
std::string fabReportJson(const FabResult& result, const Design& design, const FabOptions& options);

}  // namespace weft::fab
