// Marks on cut pieces (piece frame, mm): crossing pin holes (cut) or dots (engraved) with the
// crossing id, the ribbon label "R<n>" (+ part "k/N"), a direction arrow along increasing rest
// arclength, and join marks on both sides of every split (a scored line where the other piece's
// edge lands and the join label "J<k>" inside the overlap). Beside every crossing mark an
// over/under symbol: a filled engraved triangle where this ribbon goes over (on the outside of
// the model, the weaving guide's "over"), a hollow scored triangle where it goes under. Labels
// are laid out in the longest stretches of the piece that are free of crossings and joins.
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

// Over: filled (engraved) triangle pointing to the piece's left (+n); under: hollow (scored)
// triangle pointing to the right. Side a (mm), centred at arclength u.
Mark overUnderSymbol(const Frame& f, double u, bool over, double a, int crossing) {
  Vec2 t;
  Vec2 c = f.at(u, &t);
  Vec2 n = perpCcw(t) * (over ? 1.0 : -1.0);
  Mark m;
  m.shape = Mark::Shape::Path;
  m.kind = over ? MarkKind::Engrave : MarkKind::Score;
  m.filled = over;
  m.closed = true;
  m.crossing = crossing;
  const double hh = 0.5 * a * 0.866;  // half the triangle's height
  m.points = {c + n * hh, c - n * hh - t * (0.5 * a), c - n * hh + t * (0.5 * a)};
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

}  // namespace

void addMarks(const Design& d, const std::vector<RibbonPlan>& plans, const FabOptions& o, FabResult& result,
              const std::vector<JoinAtPiece>& joins) {
  for (size_t pi = 0; pi < result.pieces.size(); ++pi) {
    Piece& p = result.pieces[pi];
    const RibbonPlan& plan = plans[p.ribbon];
    Frame f(p);
    const double len = f.length();
    const double own = len - p.tab;  // local arclength where the tab begins
    double hwMin = *std::min_element(p.halfWidths.begin(), p.halfWidths.end());
    const double h = std::clamp(0.9 * hwMin, 1.2, 5.0);  // text size fits the ribbon width
    std::vector<std::pair<double, double>> busy{{-1, 1.5}, {len - 1.5, len + 1}};
    p.marks.clear();
    p.crossings.clear();
    p.crossingOver.clear();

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
        std::string id = std::to_string(plan.crossingIds[c]);
        double tw = textWidth(id, h);
        double off = m.radius + 0.8 + 0.5 * tw;
        // Put the id after the crossing unless the piece ends there.
        double uText = (u + off + 0.5 * tw < len) ? u + off : u - off;
        p.marks.push_back(textMark(f, uText, id, h));
        p.marks.back().crossing = plan.crossingIds[c];
        // The over/under symbol on the other side of the hole (or past the id if that side is
        // off the piece), sized like the text but never wider than the strip.
        const bool over = c < plan.crossingOver.size() && plan.crossingOver[c];
        const double a = std::min(1.1 * h, 1.6 * f.halfWidth(u));
        const double gap = m.radius + 0.6 + 0.5 * a;
        double uSym = uText > u ? u - gap : u + gap;
        if (uSym - 0.5 * a < 0 || uSym + 0.5 * a > len)
          uSym = uText > u ? uText + 0.5 * tw + 0.6 + 0.5 * a : uText - 0.5 * tw - 0.6 - 0.5 * a;
        uSym = std::clamp(uSym, std::min(0.5 * a, 0.5 * len), std::max(len - 0.5 * a, 0.5 * len));
        p.marks.push_back(overUnderSymbol(f, uSym, over, a, plan.crossingIds[c]));
        double lo = std::min({u - m.radius, uText - 0.5 * tw, uSym - 0.5 * a}) - 1;
        double hi = std::max({u + m.radius, uText + 0.5 * tw, uSym + 0.5 * a}) + 1;
        busy.push_back({lo, hi});
        p.crossings.push_back(plan.crossingIds[c]);
        p.crossingOver.push_back(over ? 1 : 0);
      }
    }
    // Joins.
    for (const JoinAtPiece& j : joins) {
      if (j.piece != (int)pi) continue;
      double tw = textWidth(j.label, h);
      if (j.onTab) {
        double u = j.s - p.s0;  // == own
        p.marks.push_back(acrossLine(f, u));
        p.marks.push_back(textMark(f, u + 0.5 * p.tab, j.label, h));
        busy.push_back({u - 1, len + 1});
      } else {
        // The previous piece's tab covers [0, tab] here: its end edge lands at u = tab.
        const RibbonPlan& rp = plans[p.ribbon];
        double tab = rp.tab;
        p.marks.push_back(acrossLine(f, std::min(tab, len)));
        p.marks.push_back(textMark(f, 0.5 * tab, j.label, h));
        busy.push_back({-1, tab + 1});
      }
      (void)tw;
    }
    // Free stretches for the label and the arrow.
    std::sort(busy.begin(), busy.end());
    std::vector<std::pair<double, double>> gaps;
    double reach = busy.front().second;
    for (size_t i = 1; i < busy.size(); ++i) {
      if (busy[i].first > reach) gaps.push_back({reach, busy[i].first});
      reach = std::max(reach, busy[i].second);
    }
    std::sort(gaps.begin(), gaps.end(), [](auto& a, auto& b) { return a.second - a.first > b.second - b.first; });
    std::string label = p.label + (p.parts > 1 ? " " + std::to_string(p.part) + "/" + std::to_string(p.parts) : "");
    const double lw = textWidth(label, h) + 2, aw = std::max(3.0 * h, 6.0);
    double mid = gaps.empty() ? 0.5 * own : 0.5 * (gaps[0].first + gaps[0].second);
    if (!gaps.empty() && gaps[0].second - gaps[0].first >= lw + aw + 2) {
      double u0 = 0.5 * (gaps[0].first + gaps[0].second) - 0.5 * (lw + aw + 2);
      p.marks.push_back(textMark(f, u0 + 0.5 * lw, label, h));
      addArrow(f, u0 + lw + 2, u0 + lw + 2 + aw, p.marks);
    } else {
      p.marks.push_back(textMark(f, mid, label, h));
      double am = gaps.size() > 1 ? 0.5 * (gaps[1].first + gaps[1].second) : std::min(len, mid + 0.5 * lw + 1);
      addArrow(f, std::max(0.0, am - 0.5 * aw), std::min(len, am + 0.5 * aw), p.marks);
    }
    (void)d;
  }
}

}  // namespace weft::fab::detail
