// Marks on cut pieces (piece frame, mm): crossing pin holes (cut) or dots (engraved) with the
// crossing id, the ribbon label "R<n>" (+ part "k/N"), a direction arrow along increasing rest
// arclength, and join marks on both sides of every split (a scored line where the other piece's
// edge lands and the join label "J<k>" inside the overlap). Beside every crossing mark the
// over/under letter: "O" where this ribbon goes over (on the outside of the model), "U" where
// it goes under — the weaving guide's letters; text marks are drawn upright for reading, so the
// letter reads the same whatever the piece's rotation on the sheet, and the hole stands between
// it and the crossing id (no "O" next to a digit).
//
// Layout: every mark takes the strip's whole width over an arclength interval of the centreline
// (text is centred on it), so marks with disjoint intervals cannot overlap. Holes and join lines
// are fixed; then join labels (inside their overlap), letters (next to their hole), crossing ids
// (on the other side) and the ribbon label with the arrow (largest free stretch) each take the
// free position nearest to where they belong, shrinking down to 1 mm text where crowded;
// FabResult::labelsShrunk / labelsUnplaced count the ones that had to shrink or found no room.
#include <algorithm>
#include <cmath>

#include "fab_internal.hpp"

namespace weft::fab::detail {

namespace {

struct Frame {
  const Piece& p;
  std::vector<double> cum;
  explicit Frame(const Piece& piece) : p(piece), cum(cumulativeLengths(piece.centerline)) {}
  double length() const { return cum.back(); }
  Vec2 at(double u, Vec2* t = nullptr) const { return pointAtArclength(p.centerline, cum, u, t); }
  double halfWidth(double u) const {
    size_t k = std::upper_bound(cum.begin(), cum.end(), std::clamp(u, 0.0, length())) - cum.begin();
    k = std::clamp<size_t>(k, 1, p.halfWidths.size());
    return p.halfWidths[k - 1];
  }
};

Mark textMark(const Frame& f, double u, const std::string& s, double h) {
  Mark m;
  m.shape = Mark::Shape::Text;
  m.kind = MarkKind::Engrave;
  Vec2 t;
  m.center = f.at(u, &t);
  m.angle = std::atan2(t.y, t.x);
  m.text = s;
  m.height = h;
  // One cell per character along the centreline, centred at u: the label bends with the strip.
  const double adv = s.empty() ? 0 : textWidth(s, h) / (double)s.size();
  for (size_t k = 0; k < s.size(); ++k) {
    double uk = std::clamp(u + ((double)k + 0.5 - 0.5 * (double)s.size()) * adv, 0.0, f.length());
    Vec2 tk;
    m.glyphCenters.push_back(f.at(uk, &tk));
    m.glyphAngles.push_back(std::atan2(tk.y, tk.x));
  }
  return m;
}

Mark acrossLine(const Frame& f, double u) {
  Vec2 t;
  Vec2 c = f.at(u, &t);
  Vec2 n = perpCcw(t);
  double hw = f.halfWidth(u);
  Mark m;
  m.shape = Mark::Shape::Path;
  m.kind = MarkKind::Score;
  m.points = {c - n * hw, c + n * hw};
  return m;
}

void addArrow(const Frame& f, double u0, double u1, std::vector<Mark>& out) {
  Mark shaft;
  shaft.kind = MarkKind::Score;
  for (int i = 0; i <= 8; ++i) shaft.points.push_back(f.at(u0 + (u1 - u0) * i / 8.0));
  Vec2 t;
  Vec2 tip = f.at(u1, &t);
  Vec2 n = perpCcw(t);
  double len = u1 - u0;
  double spread = std::min(0.6 * f.halfWidth(u1), 0.3 * len);
  Mark head;
  head.kind = MarkKind::Score;
  head.points = {tip - t * (0.35 * len) + n * spread, tip, tip - t * (0.35 * len) - n * spread};
  out.push_back(shaft);
  out.push_back(head);
}

// Occupied arclength intervals of a piece's centreline: every mark (text, hole, line) takes the
// strip's whole width over its interval, so marks whose intervals are disjoint cannot overlap.
class Occupancy {
 public:
  explicit Occupancy(double len) : m_len(len) {}
  void add(double lo, double hi) { m_busy.push_back({lo, hi}); }
  bool isFree(double lo, double hi) const {
    if (lo < 0 || hi > m_len) return false;
    for (const auto& b : m_busy)
      if (lo < b.second && b.first < hi) return false;
    return true;
  }
  // The centre nearest to `want` within [lo, hi] where an item of width w (plus `gap` on both
  // sides) is free; NaN if none. Candidates: `want` and the positions touching a busy interval.
  double nearest(double want, double w, double gap, double lo, double hi) const {
    std::vector<double> cands{want};
    const double half = 0.5 * w + gap;
    for (const auto& b : m_busy) {
      cands.push_back(b.second + half + 1e-9);
      cands.push_back(b.first - half - 1e-9);
    }
    cands.push_back(half);
    cands.push_back(m_len - half);
    double best = NAN;
    for (double c : cands) {
      if (c < lo || c > hi || !isFree(c - half, c + half)) continue;
      if (std::isnan(best) || std::fabs(c - want) < std::fabs(best - want)) best = c;
    }
    return best;
  }
  // Largest free stretch within [lo, hi].
  std::pair<double, double> largestGap(double lo, double hi) const {
    std::vector<std::pair<double, double>> b = m_busy;
    std::sort(b.begin(), b.end());
    std::pair<double, double> best{lo, lo};
    double reach = lo;
    for (const auto& x : b) {
      if (x.first > reach && std::min(x.first, hi) - reach > best.second - best.first) best = {reach, std::min(x.first, hi)};
      reach = std::max(reach, x.second);
    }
    if (hi - reach > best.second - best.first) best = {reach, hi};
    return best;
  }

 private:
  double m_len;
  std::vector<std::pair<double, double>> m_busy;
};

}  // namespace

void addMarks(const Design& d, const std::vector<RibbonPlan>& plans, const FabOptions& o, FabResult& result,
              const std::vector<JoinAtPiece>& joins) {
  result.labelsShrunk = result.labelsUnplaced = 0;
  for (size_t pi = 0; pi < result.pieces.size(); ++pi) {
    Piece& p = result.pieces[pi];
    const RibbonPlan& plan = plans[p.ribbon];
    Frame f(p);
    const double len = f.length();
    const double own = len - p.tab;  // local arclength where the tab begins
    double hwMin = *std::min_element(p.halfWidths.begin(), p.halfWidths.end());
    const double h = std::clamp(0.9 * hwMin, 1.2, 5.0);  // text size fits the ribbon width
    const double hMin = std::min(h, 1.0);                // labels shrink down to this where crowded
    // Between neighbouring marks: the glyphs' overhang of their 0.62 x size cells (DejaVu's "O"
    // is 0.69 em wide) and the squeeze of the cells on the inner side of a bend.
    const double gap = 0.06 * h + 0.12;
    Occupancy occ(len);
    occ.add(-1, 0.6);  // the flat end cuts
    occ.add(len - 0.6, len + 1);
    p.marks.clear();
    p.crossings.clear();
    p.crossingOver.clear();
    // Places text s near `want` within [lo, hi], shrinking it while it does not fit; false if
    // it cannot be placed at all.
    auto placeText = [&](const std::string& s, double want, double lo, double hi, int crossing) {
      for (double size = h; size >= hMin - 1e-9; size *= 0.85) {
        const double w = textWidth(s, size);
        const double u = occ.nearest(want, w, gap, lo, hi);
        if (std::isnan(u)) continue;
        occ.add(u - 0.5 * w - gap, u + 0.5 * w + gap);
        p.marks.push_back(textMark(f, u, s, size));
        p.marks.back().crossing = crossing;
        if (size < h) ++result.labelsShrunk;
        return true;
      }
      ++result.labelsUnplaced;
      return false;
    };

    // Fixed marks first: crossing holes/dots and join lines.
    struct CrossingAt {
      double u;
      int id;
      bool over;
      double radius;
    };
    std::vector<CrossingAt> here;
    // Crossings (own part only; the tab lies on the next piece, which marks them itself).
    const double L = plan.planar.length;
    for (size_t c = 0; c < plan.crossingS.size(); ++c) {
      for (int wrap = -1; wrap <= 2; ++wrap) {
        double s = plan.crossingS[c] + wrap * L;
        if (!plan.planar.closed && wrap != 0) continue;
        double u = s - p.s0;
        if (u < -1e-9 || u >= own - 1e-9 || u > len) continue;
        Mark m;
        m.shape = Mark::Shape::Circle;
        m.crossing = plan.crossingIds[c];
        m.center = f.at(u);
        if (o.marks == MarkStyle::Holes) {
          m.kind = MarkKind::Cut;
          // kerf compensation: the beam runs inside the hole, half the kerf in from its edge
          m.radius = std::max(0.05, 0.5 * o.holeDiameter - 0.5 * o.kerf);
        } else {
          m.kind = MarkKind::Engrave;
          m.radius = std::max(0.4, 0.5 * o.holeDiameter);
          m.filled = true;
        }
        p.marks.push_back(m);
        occ.add(u - m.radius - 0.3, u + m.radius + 0.3);
        const bool over = c < plan.crossingOver.size() && plan.crossingOver[c];
        here.push_back({u, plan.crossingIds[c], over, m.radius});
        p.crossings.push_back(plan.crossingIds[c]);
        p.crossingOver.push_back(over ? 1 : 0);
      }
    }
    struct JoinText {
      std::string label;
      double want, lo, hi;
    };
    std::vector<JoinText> joinTexts;
    for (const JoinAtPiece& j : joins) {
      if (j.piece != (int)pi) continue;
      if (j.onTab) {
        double u = j.s - p.s0;  // == own
        p.marks.push_back(acrossLine(f, u));
        occ.add(u - 0.3, u + 0.3);
        joinTexts.push_back({j.label, u + 0.5 * p.tab, u, len});
      } else {
        // The previous piece's tab covers [0, tab] here: its end edge lands at u = tab.
        double tab = std::min(plans[p.ribbon].tab, len);
        p.marks.push_back(acrossLine(f, tab));
        occ.add(tab - 0.3, tab + 0.3);
        joinTexts.push_back({j.label, 0.5 * tab, 0, tab});
      }
    }
    // Then the texts, most important first: join labels inside their overlap, the over/under
    // letter right beside its hole, the ribbon label (largest free stretch), the crossing ids
    // on the other side of their holes (they may move up to `reach` away).
    for (const JoinText& j : joinTexts) placeText(j.label, j.want, j.lo, j.hi, -1);
    const double reach = 6 * h + 3;  // how far from its hole a crossing's texts may go
    for (const CrossingAt& c : here) {
      const double w = textWidth("O", h);
      placeText(c.over ? "O" : "U", c.u - (c.radius + 0.3 + gap + 0.5 * w), c.u - reach, c.u + reach, c.id);
    }
    // The ribbon label and the direction arrow in the largest free stretch of the own part.
    std::string label = p.label + (p.parts > 1 ? " " + std::to_string(p.part) + "/" + std::to_string(p.parts) : "");
    const auto g = occ.largestGap(0, own);
    const double lw = textWidth(label, h), aw = std::max(3.0 * h, 6.0);
    bool arrowLater = false;
    if (g.second - g.first >= lw + aw + 4 * gap) {
      const double u0 = 0.5 * (g.first + g.second) - 0.5 * (lw + aw + 2 * gap);
      placeText(label, u0 + 0.5 * lw, g.first, g.second, -1);
      occ.add(u0 + lw + gap, u0 + lw + 2 * gap + aw);
      addArrow(f, u0 + lw + 2 * gap, u0 + lw + 2 * gap + aw, p.marks);
    } else {
      // Crowded: the label anywhere on the piece (also on its tab), else its short form.
      const int unplaced = result.labelsUnplaced;
      if (!placeText(label, 0.5 * (g.first + g.second), 0, len, -1) && p.parts > 1 &&
          placeText(p.label + "-" + std::to_string(p.part), 0.5 * (g.first + g.second), 0, len, -1))
        result.labelsUnplaced = unplaced;
      arrowLater = true;
    }
    for (const CrossingAt& c : here) {
      const std::string id = std::to_string(c.id);
      const double w = textWidth(id, h);
      placeText(id, c.u + (c.radius + 0.3 + gap + 0.5 * w), c.u - reach, c.u + reach, c.id);
    }
    if (arrowLater) {  // the direction arrow where there is room left
      const auto g2 = occ.largestGap(0, len);
      const double a = std::min(aw, g2.second - g2.first - 2 * gap);
      if (a >= 2.0) {
        const double m = 0.5 * (g2.first + g2.second);
        occ.add(m - 0.5 * a, m + 0.5 * a);
        addArrow(f, m - 0.5 * a, m + 0.5 * a, p.marks);
      }
    }
    (void)d;
  }
}

}  // namespace weft::fab::detail
