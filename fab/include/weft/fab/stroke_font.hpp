// Single-stroke vector text for labels that a laser scores instead of raster-engraving: the
// Hershey "futural" (simplex sans) glyphs from Debian's hershey-fonts-data, read at build time
// (fab/CMakeLists.txt embeds /usr/share/hershey-fonts/futural.jhf) and parsed on first use.
//
// Units: millimetres. A glyph box is `size` high in the same sense as the cairo font size used
// for filled labels (cap height 0.65 x size), and a character advances detail::textWidth's
// 0.62 x size cell for digits and capitals, so stroke and filled labels take the same space.
// Strokes are open polylines (a dot or a closed loop of a glyph is a polyline that ends where it
// starts).
#pragma once
#include <string>
#include <vector>

#include "weft/fab/fab.hpp"
#include "weft/fab/geometry.hpp"

namespace weft::fab {

struct StrokeText {
  std::vector<Polyline> strokes;
  double advance = 0;  // total advance width (mm)
};

// Strokes of `text` with the baseline from the origin along +x, y up, font size `size` (mm).
// Characters outside printable ASCII are drawn as '?'.
StrokeText strokeText(const std::string& text, double size);

// Advance width of one character at font size `size` (mm).
double strokeAdvance(char c, double size);

// The strokes of a text mark of a placed piece, in sheet coordinates, laid out like the filled
// text of the SVG/PDF: straight text centred at the mark's centre and kept upright for reading
// (turned over where the baseline would run leftward), or one glyph per cell along the
// centreline (Mark::glyphCenters), the cells read in reverse where the strip runs right to left.
std::vector<Polyline> textMarkStrokes(const Mark& m, const Rigid2& place);

// Straight text centred at `center` (sheet frame), baseline at `angle`, kept upright.
std::vector<Polyline> centredTextStrokes(const std::string& text, const Vec2& center, double angle, double size);

}  // namespace weft::fab
