// Internal interfaces of the output writers (output_cairo.cpp: SVG/PDF and templates,
// output_dxf.cpp: DXF, output_svg.cpp: structured SVG). Millimetres, sheet frame y-up with the
// origin at the sheet's lower-left corner.
#pragma once
#include <filesystem>
#include <string>
#include <vector>

#include "fab_internal.hpp"
#include "weft/fab/fab.hpp"

namespace weft::fab::detail {

// Staged writing of one writeFabOutputs call (output_cairo.cpp): a file goes to tmpPath(final)
// first and commit() moves it into place once every file of the call is written.
std::filesystem::path tmpPath(const std::filesystem::path& final);
void commit(const std::filesystem::path& tmp, const std::filesystem::path& final);

// One drawing to write: pieces at their placements on a page of width x height mm, a title
// engraved in the bottom margin band (empty: none).
struct Drawing {
  std::vector<const Piece*> pieces;
  double width = 0, height = 0;
  std::string title;
  Vec2 titleCenter;
  double titleSize = 3;
};

// The sheet s of a layout, with its title and legend.
Drawing sheetDrawing(const FabResult& r, int s);

// Every piece once, un-nested: each turned to its best-fit angle with the long side along x and
// stacked in one column, `gap` mm apart, inside a margin (for users who nest in their own tool).
// The returned pieces carry the placements (place, placedOutline).
std::vector<Piece> unnestedPieces(const FabResult& r, double gap, double margin, double& width, double& height);

// DXF (AutoCAD R2000, AC1015) of a drawing, written to `file` (already a temporary path).
void writeDxf(const Drawing& d, const FabOptions& o, const std::filesystem::path& file, const std::string& shown);

// Structured SVG of a drawing (one group per piece, cut/score/engrave layers).
void writeSvg(const Drawing& d, const FabOptions& o, const std::filesystem::path& file, const std::string& shown);

// The legend of the over/under symbols (sheet titles, template pages, pieces.svg).
inline constexpr const char* kOverUnderLegend = "beside each crossing hole: O = this ribbon goes over (outside), U = under";

// SVG path data (page frame, y down: y' = pageHeight - y) of the filled glyph outlines that
// cairo draws for a text mark of a placed piece, or for a straight centred text.
std::string filledTextPath(const Mark& m, const Rigid2& place, double pageHeight);
std::string filledTextPath(const std::string& text, const Vec2& center, double angle, double size, double pageHeight);

}  // namespace weft::fab::detail
