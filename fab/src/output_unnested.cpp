// Un-nested pieces (pieces.svg, pieces.dxf): every piece once, turned to its best-fit angle with
// its long side along x and stacked in one column in piece order, for users who nest in their
// own tool (LightBurn, Deepnest). Millimetres, sheet frame y-up.
#include <algorithm>
#include <cmath>

#include "output_internal.hpp"

namespace weft::fab::detail {

std::vector<Piece> unnestedPieces(const FabResult& r, double gap, double margin, double& width, double& height) {
  std::vector<Piece> out;
  out.reserve(r.pieces.size());
  double y = margin + 2 * std::clamp(0.5 * margin, 1.5, 4.0);  // above the title band
  double widest = 0;
  // Bottom to top in reverse piece order, so the first piece is at the top of the page.
  for (size_t k = r.pieces.size(); k-- > 0;) {
    Piece p = r.pieces[k];
    double a = p.fitAngle;
    Box b = rotatedBox(p.outline, a);
    if (b.height() > b.width()) {
      a += M_PI / 2;
      b = rotatedBox(p.outline, a);
    }
    p.place = Rigid2{a, {margin - b.xmin, y - b.ymin}};
    p.placedOutline = transformed(p.outline, p.place);
    p.sheet = -1;
    y += b.height() + gap;
    widest = std::max(widest, b.width());
    out.push_back(std::move(p));
  }
  std::reverse(out.begin(), out.end());
  width = widest + 2 * margin;
  height = y - gap + margin;
  return out;
}

}  // namespace weft::fab::detail
