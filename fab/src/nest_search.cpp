// The nester's search (see the top of nest.cpp): the fixed trial plan, jostle passes and a local
// search over the piece order, each a greedy first-fit layout (layOut) over the open sheets; the
// compaction of the best layouts; the shelf fallback past the wall budget; and the commit of the
// winner into the FabResult. Millimetres. Deterministic while the work budget is not reached.
#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include "nest_internal.hpp"
#include "weft/fab/exact.hpp"

namespace weft::fab::detail::nesting {

namespace {
// The fixed trial plan, most useful first: bottom-left gravity in the full width, the
// used-box and skyline-waste scores, gravity in narrower strips (the fixed width makes the
// height the packed length), also with the broadest (most curved) pieces first so that
// the straighter ones fill around them, and a few perturbed orders. Then "jostle" passes.
// Trials stop early only when the work budget (CPU seconds) or, as a safety stop, the wall
// budget runs out, so the same machine gives the same layout at any load until then.
const std::vector<Trial>& trialPlan() {
  static const std::vector<Trial> trials{
      {Score::Gravity, 1.0},  {Score::UsedBox, 1.0},  {Score::Waste, 1.0},  {Score::Gravity, 0.7},
      {Score::Gravity, 0.5},  {Score::Waste, 1.0, Order::Area, 0.5},  {Score::Gravity, 1.0, Order::Breadth},
      {Score::Gravity, 0.7, Order::Breadth}, {Score::Gravity, 0.85}, {Score::Gravity, 0.6},
      {Score::Gravity, 0.4},  {Score::Gravity, 0.5, Order::Breadth}, {Score::Waste, 0.5, Order::Area, 0.5},
      {Score::Gravity, 0.85, Order::Breadth}, {Score::Gravity, 0.6, Order::Breadth}, {Score::UsedBox, 0.6},
      {Score::Gravity, 0.45}, {Score::Gravity, 0.35}, {Score::Gravity, 0.4, Order::Breadth},
      {Score::Gravity, 0.4, Order::Area, 0, 1}, {Score::Gravity, 0.5, Order::Area, 0, 2},
      {Score::Gravity, 0.7, Order::Area, 0, 3}, {Score::UsedBox, 1.0, Order::Breadth},
      // Then more of the kinds that won on the reference designs, where the work budget allows:
      // skyline waste with a steep lift cost in narrower containers, gravity in widths between
      // the ones above, more perturbed orders.
      {Score::Waste, 0.6, Order::Area, 0.5}, {Score::Waste, 0.7, Order::Area, 0.5},
      {Score::Waste, 0.85, Order::Area, 0.5}, {Score::Gravity, 0.38}, {Score::Gravity, 0.42},
      {Score::Gravity, 0.55}, {Score::Gravity, 0.65}, {Score::Waste, 0.4, Order::Area, 0.5},
      {Score::Waste, 1.0, Order::Area, 1.0}, {Score::Gravity, 0.4, Order::Area, 0, 4},
      {Score::Gravity, 0.6, Order::Area, 0, 5}, {Score::Waste, 0.6, Order::Area, 0.5, 6},
      {Score::Waste, 1.0, Order::Area, 0.5, 7}, {Score::Gravity, 0.85, Order::Area, 0, 8}};
  return trials;
}
}  // namespace

bool betterLayout(const Layout& a, const Layout& b) {
  return a.sheets.size() < b.sheets.size() ||
         (a.sheets.size() == b.sheets.size() && a.usedBoxArea() < b.usedBoxArea() * (1 - 1e-9));
}

void Nester::run() {
  auto& pieces = m_res.pieces;
  m_orients.resize(pieces.size());
  m_area.resize(pieces.size());
  for (size_t i = 0; i < pieces.size(); ++i) {
    buildOrients((int)i);
    m_area[i] = std::fabs(signedArea(pieces[i].nestShape));
  }
  std::vector<int> byArea, byBreadth;
  sortOrders(byArea, byBreadth);
  if (!runTrialPlan(byArea, byBreadth)) return;  // cancelled
  if (!jostle()) return;
  if (!localSearch()) return;
  // Compact the best few (compaction may reorder them), keep the best.
  m_trial = Trial{Score::UsedBox, 1.0};
  for (Layout& L : m_kept)
    if (!L.budgetExceeded) compact(L);
  std::stable_sort(m_kept.begin(), m_kept.end(), betterLayout);
  m_res.nestTrial = m_kept.front().trial;
  m_res.nestJostled = m_kept.front().jostled;
  m_res.nestSearched = m_kept.front().searched;
  commit(m_kept.front());
}

void Nester::sortOrders(std::vector<int>& byArea, std::vector<int>& byBreadth) const {
  const auto& pieces = m_res.pieces;
  byArea.resize(pieces.size());
  for (size_t i = 0; i < byArea.size(); ++i) byArea[i] = (int)i;
  byBreadth = byArea;
  std::stable_sort(byArea.begin(), byArea.end(), [&](int a, int b) { return m_area[a] > m_area[b]; });
  auto breadth = [&](int i) {
    const Box& b = m_orients[i][0].outlineBox;
    return std::min(b.width(), b.height());
  };
  std::stable_sort(byBreadth.begin(), byBreadth.end(), [&](int a, int b) {
    // Breadth in 5 % buckets, then area.
    int ba = (int)std::floor(std::log(std::max(breadth(a), 1e-3)) / std::log(1.05));
    int bb = (int)std::floor(std::log(std::max(breadth(b), 1e-3)) / std::log(1.05));
    return ba != bb ? ba > bb : m_area[a] > m_area[b];
  });
}

void Nester::keep(Layout&& L) {
  ++m_res.nestTrials;
  m_kept.push_back(std::move(L));
  std::stable_sort(m_kept.begin(), m_kept.end(), betterLayout);
  if (m_kept.size() > 3) m_kept.pop_back();
}

// Trials and jostles leave a sixth of the optional work to the compaction of the best
// layouts (on the Klein bottle it moves 5-10 pieces and gains 1-1.5 points).
bool Nester::roomFor() const {
  return work() + 1.2 * m_lastWork <= m_optional - kCompactionShare * (m_optional - m_firstTrialWork) &&
         elapsed() + 1.2 * m_lastWall <= m_o.budgetSeconds;
}

// prefix/prefixLen: the first prefixLen pieces of `order` are those of prefix->order, laid
// out as there (the greedy is deterministic, so replaying them gives the same state).
int Nester::runTrial(const Trial& t, const std::vector<int>& order, bool mandatory, Layout& L, const Layout* prefix,
                     size_t prefixLen) {
  m_prefix = prefix;
  m_prefixLen = prefix ? prefixLen : 0;
  const double w0 = work(), t0 = elapsed(), nw0 = m_nfpWork, nt0 = m_res.secondsNfp;
  L = Layout{};
  L.at.resize(m_res.pieces.size());
  m_trial = t;
  m_order = order;
  m_abortSheets = m_kept.empty() ? -1 : (int)m_kept.front().sheets.size();
  L.order = order;
  const int st = layOut(L, mandatory);
  m_prefix = nullptr;
  m_prefixLen = 0;
  // Cost of the last trial without its NFPs (later trials reuse the cached ones).
  m_lastWork = std::max(0.0, work() - w0 - (m_nfpWork - nw0));
  m_lastWall = std::max(0.0, elapsed() - t0 - (m_res.secondsNfp - nt0));
  return st;
}

bool Nester::runTrialPlan(const std::vector<int>& byArea, const std::vector<int>& byBreadth) {
  const std::vector<Trial>& trials = trialPlan();
  for (size_t k = 0; k < trials.size(); ++k) {
    if (!m_kept.empty() && !roomFor()) break;
    std::vector<int> order = trials[k].order == Order::Area ? byArea : byBreadth;
    if (trials[k].shuffle > 0) {  // swaps of near neighbours, a fixed seed per trial
      std::mt19937 rng(trials[k].shuffle);
      for (size_t i = 0; i + 1 < order.size(); ++i)
        if (rng() % 3 == 0) std::swap(order[i], order[std::min(order.size() - 1, i + 1 + rng() % 3)]);
    }
    Layout L;
    const int st = runTrial(trials[k], order, /*mandatory=*/m_kept.empty(), L);
    if (st < 0) return false;  // cancelled
    if (k == 0) {  // the NFPs are paid for: allow the cheap trials a third of that work at least
      m_optional = std::max(m_optional, 1.35 * work());
      m_firstTrialWork = work();
    }
    if (st == 0) continue;  // aborted (more sheets than the best, a piece too wide, or out of time)
    L.trial = (int)k;
    keep(std::move(L));
  }
  return true;
}

// Jostle (Dowsland et al.): lay out again with the best layout's trial, in the order of the
// previous layout's heights, top pieces first: pieces that ended on the ragged top go in
// first, the gaps they left get filled by others.
bool Nester::jostle() {
  const auto& pieces = m_res.pieces;
  if (!m_kept.empty()) {
    Layout prev = m_kept.front();
    const Trial base = trialPlan()[m_kept.front().trial];
    for (int it = 0; it < kJostles && roomFor(); ++it) {
      std::vector<int> order(pieces.size());
      for (size_t i = 0; i < order.size(); ++i) order[i] = (int)i;
      std::vector<std::pair<int, double>> top(pieces.size());
      for (size_t i = 0; i < order.size(); ++i) top[i] = {prev.at[i].sheet, -boundingBox(prev.at[i].outline).ymax};
      std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return top[a] < top[b]; });
      Layout L;
      const int st = runTrial(base, order, false, L);
      if (st < 0) return false;
      if (st == 0) break;
      L.trial = prev.trial;
      L.jostled = prev.jostled + 1;
      prev = L;
      keep(std::move(L));
    }
  }
  return true;
}

// Local search over the order (what is left of the trial work): the best layout's trial
// again with its order changed by one move — a swap of two near pieces, a piece from the
// ragged top moved earlier, or a short block reversed; a move is kept when the layout gets
// better (fewer sheets, then a smaller used box). Seeded, so the same number of moves gives
// the same layout. A move costs one trial (the NFPs are cached).
bool Nester::localSearch() {
  if (!m_kept.empty() && m_kept.front().order.size() > 2) {
    std::mt19937 rng(12345);
    Layout cur = m_kept.front();
    const Trial base = trialPlan()[cur.trial];
    const size_t n = cur.order.size();
    // At most as many moves as trials and jostles ran before (a move costs about one trial, so
    // a variant whose trials are cheap leaves the rest of the work budget to the next
    // piece-size variants). A count, not a time, so the layout stays deterministic while the
    // work budget is not reached.
    // A move re-lays only the pieces from the first changed position on (the prefix is
    // replayed), so it costs that share of a trial; the cap counts those shares.
    const double cap = std::min(m_o.searchMoves, m_res.nestTrials);
    double spent = 0;
    for (int it = 0; it < m_o.searchMoves && spent < cap && roomFor(); ++it) {
      std::vector<int> order = cur.order;
      const unsigned kind = rng() % 3;
      if (kind == 0) {  // swap near neighbours
        const size_t i = rng() % (n - 1), j = std::min(n - 1, i + 1 + rng() % 8);
        std::swap(order[i], order[j]);
      } else if (kind == 1) {  // one of the highest pieces (top fifth) moved earlier
        std::vector<std::pair<double, size_t>> tops;
        for (size_t k = 0; k < n; ++k) {
          const Placement& a = cur.at[order[k]];
          tops.push_back({-(double)a.sheet * 1e9 - boundingBox(a.outline).ymax, k});
        }
        std::sort(tops.begin(), tops.end());
        const size_t pick = tops[rng() % std::max<size_t>(1, n / 5)].second;
        if (pick == 0) continue;
        const size_t to = rng() % pick;
        const int piece = order[pick];
        order.erase(order.begin() + pick);
        order.insert(order.begin() + to, piece);
      } else {  // reverse a block of 2-6
        const size_t len = 2 + rng() % 5, i = rng() % (n - 1), j = std::min(n, i + len);
        std::reverse(order.begin() + i, order.begin() + j);
      }
      size_t same = 0;
      while (same < n && order[same] == cur.order[same]) ++same;
      if (same == n) continue;
      spent += double(n - same) / n;
      Layout L;
      const int st = runTrial(base, order, false, L, &cur, same);
      if (st < 0) return false;
      if (st == 0 || !betterLayout(L, cur)) continue;
      L.trial = cur.trial;
      L.jostled = cur.jostled;
      L.searched = cur.searched + 1;
      cur = L;
      keep(std::move(L));
    }
  }
  return true;
}

void Nester::bindOutlines(Layout& L) {
  m_placedOutline.assign(L.at.size(), nullptr);
  for (size_t i = 0; i < L.at.size(); ++i) m_placedOutline[i] = &L.at[i];
}

bool Nester::placeOn(Layout& L, int s, int pi) {
  std::vector<std::pair<Candidate, int>> all = ranked(L.sheets[s], pi);
  for (size_t k = 0; k < std::min<size_t>(all.size(), 8); ++k) {
    Polygon placed;
    if (!verify(L.sheets[s], pi, all[k].second, all[k].first.t, placed)) continue;
    commitPlacement(L, s, pi, all[k].second, all[k].first.t, std::move(placed));
    return true;
  }
  return false;
}

void Nester::commitPlacement(Layout& L, int s, int pi, int oi, const Vec2& t, Polygon placed) {
  Placement& a = L.at[pi];
  a.sheet = s;
  a.orient = oi;
  a.t = t;
  a.outline = std::move(placed);
  L.sheets[s].placed.push_back({pi, oi, t, boundingBox(a.outline)});
  L.sheets[s].shapeArea += m_area[pi];
  if (m_trial.score == Score::Waste) raiseSkyline(L.sheets[s], m_orients[pi][oi], t, container());
}

// One greedy layout for the current trial. Returns 1 done, 0 aborted, -1 cancelled.
int Nester::layOut(Layout& L, bool mandatory) {
  bindOutlines(L);
  const double sheetArea = m_o.bedWidth * m_o.bedHeight;
  const size_t n = m_order.size();
  for (size_t k = 0; k < n; ++k) {
    int pi = m_order[k];
    if (k < m_prefixLen) {  // replay
      const Placement& a = m_prefix->at[pi];
      while ((int)L.sheets.size() <= a.sheet) L.sheets.emplace_back();
      commitPlacement(L, a.sheet, pi, a.orient, a.t, a.outline);
      continue;
    }
    if (m_o.progress && !m_o.progress(0.3 + 0.6 * k / std::max<size_t>(1, n), "nesting")) {
      m_res.status = "cancelled";
      return -1;
    }
    if (elapsed() > m_o.budgetSeconds) {
      if (!mandatory) return 0;
      L.budgetExceeded = true;
      shelfPack(L, std::vector<int>(m_order.begin() + k, m_order.end()));
      return 1;
    }
    bool done = false;
    for (size_t s = 0; s < L.sheets.size() && !done; ++s) {
      if (sheetArea - L.sheets[s].shapeArea < 0.9 * m_area[pi]) continue;
      done = placeOn(L, (int)s, pi);
    }
    if (!done) {
      if (m_abortSheets >= 0 && (int)L.sheets.size() + 1 > m_abortSheets) return 0;
      L.sheets.emplace_back();
      done = placeOn(L, (int)L.sheets.size() - 1, pi);
    }
    if (!done) {
      L.sheets.pop_back();
      if (m_trial.widthFraction < 1.0) return 0;  // too wide for this narrowed container
      // Cannot happen for a piece that passed the split check; keep the layout valid anyway.
      m_res.warnings.push_back("piece " + m_res.pieces[pi].label + " " + std::to_string(m_res.pieces[pi].part) +
                               " could not be nested; shelf packed");
      shelfPack(L, {pi});
    }
  }
  return 1;
}

// Moves the pieces that define a sheet's used box to spots that shrink it (used-box score in
// the full usable bed, exact checks), while that helps and the time allows.
void Nester::compact(Layout& L) {
  bindOutlines(L);
  for (size_t s = 0; s < L.sheets.size(); ++s) {
    for (int round = 0; round < 4 * (int)L.sheets[s].placed.size(); ++round) {
      if (work() > m_optional || elapsed() > m_o.budgetSeconds) return;
      Sheet& sh = L.sheets[s];
      Box box;
      for (const Placed& p : sh.placed) box.add(p.outlineBox);
      const double area = box.width() * box.height();
      // Pieces on the box's top or right side, smallest first (easiest to move into a gap).
      std::vector<int> edge;
      for (size_t i = 0; i < sh.placed.size(); ++i) {
        const Box& b = sh.placed[i].outlineBox;
        if (b.ymax >= box.ymax - 1e-9 || b.xmax >= box.xmax - 1e-9 || b.ymin <= box.ymin + 1e-9 ||
            b.xmin <= box.xmin + 1e-9)
          edge.push_back((int)i);
      }
      std::sort(edge.begin(), edge.end(),
                [&](int a, int b) { return m_area[sh.placed[a].piece] < m_area[sh.placed[b].piece]; });
      bool improved = false;
      for (int idx : edge) {
        if (work() > m_optional || elapsed() > m_o.budgetSeconds) return;
        Sheet rest = sh;
        rest.placed.erase(rest.placed.begin() + idx);
        const int pi = sh.placed[idx].piece;
        Box others;
        for (const Placed& p : rest.placed) others.add(p.outlineBox);
        int tries = 0;
        for (auto& c : ranked(rest, pi)) {
          Box u = others;
          u.add(shifted(m_orients[pi][c.second].outlineBox, c.first.t));
          if (u.width() * u.height() >= area * (1 - 1e-6)) continue;
          if (++tries > 8) break;
          Polygon placed;
          if (!verify(rest, pi, c.second, c.first.t, placed)) continue;
          rest.shapeArea -= m_area[pi];
          L.sheets[s] = std::move(rest);
          commitPlacement(L, (int)s, pi, c.second, c.first.t, std::move(placed));
          ++L.moves;
          improved = true;
          break;
        }
        if (improved) break;
      }
      if (!improved) break;
    }
  }
}

// Bounding-box shelves on fresh sheets (fallback past the budget).
void Nester::shelfPack(Layout& L, const std::vector<int>& rest) {
  const double m = m_o.margin, gap = m_o.spacing + 0.01;
  double x = m, y = m, rowH = 0;
  int s = -1;
  for (int pi : rest) {
    int oi = 0;  // the fit angle
    const Orient& O = m_orients[pi][oi];
    double w = O.outlineBox.width(), h = O.outlineBox.height();
    if (s >= 0 && x + w > m_o.bedWidth - m) {
      x = m;
      y += rowH + gap;
      rowH = 0;
    }
    if (s < 0 || y + h > m_o.bedHeight - m) {
      L.sheets.emplace_back();
      s = (int)L.sheets.size() - 1;
      x = m;
      y = m;
      rowH = 0;
    }
    Vec2 t{x - O.outlineBox.xmin + 1e-6, y - O.outlineBox.ymin + 1e-6};
    commitPlacement(L, s, pi, oi, t, transformed(m_res.pieces[pi].outline, Rigid2{O.angle, t}));
    x += w + gap;
    rowH = std::max(rowH, h);
  }
}

void Nester::commit(const Layout& L) {
  for (size_t i = 0; i < m_res.pieces.size(); ++i) {
    Piece& p = m_res.pieces[i];
    const Placement& a = L.at[i];
    p.sheet = a.sheet;
    p.place = Rigid2{m_orients[i][a.orient].angle, a.t};
    p.placedOutline = a.outline;
  }
  m_res.budgetExceeded = L.budgetExceeded;
  m_res.compactionMoves = L.moves;
  m_res.sheets.clear();
  const double sheetArea = m_o.bedWidth * m_o.bedHeight;
  double used = 0, usedBoxes = 0;
  for (size_t s = 0; s < L.sheets.size(); ++s) {
    SheetInfo si;
    si.index = (int)s;
    Box occ;
    for (const Placed& pl : L.sheets[s].placed) {
      si.pieces.push_back(pl.piece);
      si.usedArea += m_res.pieces[pl.piece].area;
      occ.add(pl.outlineBox);
    }
    si.utilisation = si.usedArea / sheetArea;
    used += si.usedArea;
    if (!occ.empty()) usedBoxes += occ.width() * occ.height();
    m_res.sheets.push_back(si);
  }
  m_res.totalOutlineArea = used;
  m_res.utilisation = L.sheets.empty() ? 0 : used / (sheetArea * L.sheets.size());
  m_res.utilisationUsed = usedBoxes > 0 ? used / usedBoxes : 0;
}

}  // namespace weft::fab::detail::nesting
