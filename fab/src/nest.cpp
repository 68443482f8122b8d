// True-shape nesting of ribbon pieces onto sheets (the approach of Packaide: no-fit polygons
// from exact Minkowski sums, candidate positions on their boundaries), tuned for long, thin,
// concave strips. Millimetres; sheet origin at the lower-left corner.
//
// Each piece is nested by its nesting shape (outline grown by >= spacing/2, simplified), so two
// shapes with disjoint interiors keep the outlines at least `spacing` apart. For a piece B at an
// orientation, the feasible translations in a container (the sheet minus the margin, possibly
// narrowed, see below) are the inner-fit rectangle minus the union of the no-fit polygons
// NFP(A_i, B) of the pieces already there. Candidates are the vertices of that region: rectangle
// corners, NFP vertices (also of NFP holes: pockets inside a concave neighbour), NFP/rectangle
// and NFP/NFP edge intersections. Each is tested against the NFPs (double arithmetic, with a
// 1e-7 mm tolerance that the 1e-3 mm growth of the shapes absorbs) and scored; the best are
// verified exactly (CGAL, true outlines, distance >= spacing, inside the margin) before one is
// committed.
//
// Orientations: the piece's best-fit angle turned so that its long side lies along the sheet's
// long side, then stepped rotations 360/N apart. NFPs depend only on the two pieces and their
// relative rotation, so they are cached per unordered pair and relative step and rotated
// (quarter turns exactly) or negated (NFP(B, A) = -NFP(A, B)) on use; missing ones are computed
// in parallel (TBB).
//
// Layout trials share that cache: a "gravity" score (lowest centroid of the piece, then
// leftmost: bottom-left fill, which lays strips into the concavities of their neighbours) in
// containers of the full usable width and of narrower widths (strip packing with a fixed width:
// the height is what grows), the used-box score (area of the bounding box of everything on
// the sheet) and the skyline-waste score (area left empty under the piece, down to the top
// envelope of the placed shapes: the stacking move). Pieces go in decreasing area (or breadth,
// or slightly perturbed orders), first fit over the open sheets; the trial plan is a fixed
// list, followed by jostle passes (the best trial again, pieces in the previous layout's height
// order, top first). The trial with the fewest sheets, then the smallest total used box, is
// kept; a compaction pass then moves the pieces that define the used box to spots that shrink
// it (exact checks again). Past the wall budget, the remaining pieces of the first trial are
// shelf packed by bounding boxes (always valid, less dense); later trials run only while the
// work budget (CPU seconds of the process, load-independent) and the wall budget allow.
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <tuple>
#include <sys/resource.h>
#include <random>

#include "fab_internal.hpp"
#include "weft/fab/exact.hpp"

namespace weft::fab::detail {
namespace {

struct Orient {
  double angle = 0;
  int step = -1;       // k of the stepped rotation base + 2*pi*k/R; -1 for the extra (free) ones
  Polygon shape;       // nesting shape rotated (piece origin at 0)
  Polygon outline;     // outline rotated
  Box shapeBox, outlineBox;
  Vec2 centroid;       // of the nesting shape
  // Lower and upper envelope of the nesting shape, sampled every kProfileStep mm from
  // shapeBox.xmin (piece frame): the skyline score's view of the piece.
  std::vector<float> bottom, top;
};

constexpr double kProfileStep = 0.5;   // mm, envelope samples of a piece
constexpr double kSkylineColumn = 2.0;  // mm, skyline columns of a sheet
constexpr int kJostles = 6;             // jostle passes after the trial plan
constexpr double kCompactionShare = 1.0 / 6;  // of the optional work after the first trial
constexpr size_t kMaxCandidates = 6;      // feasible candidates kept per orientation

struct Placed {
  int piece, orient;
  Vec2 t;
  Box outlineBox;  // on the sheet
};

struct Sheet {
  std::vector<Placed> placed;
  double shapeArea = 0;
  // Skyline (Score::Waste): top of the placed nesting shapes per kSkylineColumn column of the
  // container, from its left side; empty until the first placement of such a trial.
  std::vector<double> sky;
};

struct Placement {
  int sheet = -1, orient = -1;
  Vec2 t;
  Polygon outline;  // placed outline
};

struct Layout {
  std::vector<Sheet> sheets;
  std::vector<Placement> at;
  bool budgetExceeded = false;
  int trial = -1;
  int moves = 0;  // by the compaction pass
  int jostled = 0;  // jostle passes that led to it
  int searched = 0;  // accepted local-search moves that led to it
  std::vector<int> order;  // the piece order it was laid out in
  double usedBoxArea() const {
    double a = 0;
    for (const Sheet& s : sheets) {
      Box b;
      for (const Placed& p : s.placed) b.add(p.outlineBox);
      if (!b.empty()) a += b.width() * b.height();
    }
    return a;
  }
};

// Gravity: lowest centroid, then leftmost. UsedBox: smallest box around the sheet's parts.
// Waste: least area left empty between the piece's lower side and the skyline of the parts
// below it (a strip laid snugly along its twin wastes only the spacing), plus a little gravity.
enum class Score { UsedBox, Gravity, Waste };

enum class Order { Area, Breadth };  // decreasing nesting-shape area / bounding-box breadth

struct Trial {
  Score score;
  double widthFraction;  // container width as a fraction of the usable bed width
  Order order = Order::Area;
  double lift = 0.05;    // Score::Waste: cost of raising the piece by 1 mm, in mm of gap under it
  unsigned shuffle = 0;  // > 0: the order perturbed by swaps of near neighbours (this seed)
};

struct Candidate {
  Vec2 t;
  double score;
};

bool boxesOverlap(const Box& a, const Box& b, double pad = 0) {
  return !(a.xmin > b.xmax + pad || b.xmin > a.xmax + pad || a.ymin > b.ymax + pad || b.ymin > a.ymax + pad);
}

Box shifted(const Box& b, const Vec2& t) { return Box{b.xmin + t.x, b.ymin + t.y, b.xmax + t.x, b.ymax + t.y}; }

Vec2 centroidOf(const Polygon& p) {
  double a = 0;
  Vec2 c;
  for (size_t i = 0, n = p.size(); i < n; ++i) {
    const Vec2 &u = p[i], &v = p[(i + 1) % n];
    double w = cross(u, v);
    a += w;
    c += (u + v) * w;
  }
  return std::fabs(a) > 1e-12 ? c / (3 * a) : (p.empty() ? Vec2() : p[0]);
}

// Rotation by 2*pi*k/R: exact for quarter turns, cos/sin otherwise.
Vec2 rotStep(const Vec2& v, int k, int R) {
  k = ((k % R) + R) % R;
  if ((4 * k) % R == 0) {
    switch ((4 * k) / R) {
      case 0: return v;
      case 1: return {-v.y, v.x};
      case 2: return {-v.x, -v.y};
      default: return {v.y, -v.x};
    }
  }
  const double a = 2 * M_PI * k / R, c = std::cos(a), s = std::sin(a);
  return {c * v.x - s * v.y, s * v.x + c * v.y};
}

// v -> rotStep(v, k, R) * sign + t with the rotation's cosine and sine computed once (quarter
// turns exact, as rotStep).
struct RotMap {
  double c = 1, s = 0, sign = 1;
  Vec2 t;
  RotMap(int k, int R, double sign_, const Vec2& t_) : sign(sign_), t(t_) {
    k = ((k % R) + R) % R;
    if ((4 * k) % R == 0) {
      static const double cs[4][2] = {{1, 0}, {0, 1}, {-1, 0}, {0, -1}};
      c = cs[(4 * k) / R][0];
      s = cs[(4 * k) / R][1];
    } else {
      const double a = 2 * M_PI * k / R;
      c = std::cos(a);
      s = std::sin(a);
    }
  }
  Vec2 operator()(const Vec2& v) const { return Vec2(c * v.x - s * v.y, s * v.x + c * v.y) * sign + t; }
};

bool segIntersect(const Vec2& a, const Vec2& b, const Vec2& c, const Vec2& d, Vec2& x) {
  Vec2 r = b - a, s = d - c;
  double den = cross(r, s);
  if (std::fabs(den) < 1e-14) return false;
  double t = cross(c - a, s) / den, u = cross(c - a, r) / den;
  if (t < -1e-12 || t > 1 + 1e-12 || u < -1e-12 || u > 1 + 1e-12) return false;
  x = a + r * t;
  return true;
}

// Lower and upper envelope of o.shape on vertical lines kProfileStep apart (every edge fills
// the samples within its x range, so the cost is the shape's x extent / step per side).
void envelopes(Orient& o) {
  const Box& b = o.shapeBox;
  const size_t n = (size_t)std::ceil(b.width() / kProfileStep) + 1;
  o.bottom.assign(n, INFINITY);
  o.top.assign(n, -INFINITY);
  const Polygon& P = o.shape;
  for (size_t i = 0, m = P.size(); i < m; ++i) {
    const Vec2 &a = P[i], &c = P[(i + 1) % m];
    const double x0 = std::min(a.x, c.x), x1 = std::max(a.x, c.x);
    const long k0 = std::max(0L, (long)std::ceil((x0 - b.xmin) / kProfileStep));
    const long k1 = std::min((long)n - 1, (long)std::floor((x1 - b.xmin) / kProfileStep));
    for (long k = k0; k <= k1; ++k) {
      const double x = b.xmin + k * kProfileStep;
      const double y = x1 - x0 > 1e-12 ? a.y + (x - a.x) * (c.y - a.y) / (c.x - a.x) : std::min(a.y, c.y);
      const double yhi = x1 - x0 > 1e-12 ? y : std::max(a.y, c.y);
      o.bottom[k] = std::min(o.bottom[k], (float)y);
      o.top[k] = std::max(o.top[k], (float)yhi);
    }
  }
  // Samples no edge reached (a vertical edge between two samples): take the neighbours'.
  for (size_t k = 0; k < n; ++k)
    if (!std::isfinite(o.bottom[k])) {
      o.bottom[k] = k > 0 ? o.bottom[k - 1] : (float)b.ymin;
      o.top[k] = k > 0 ? o.top[k - 1] : (float)b.ymax;
    }
}

class Nester {
 public:
  Nester(const FabOptions& o, FabResult& res, std::chrono::steady_clock::time_point start, double optionalWork)
      : m_o(o), m_res(res), m_start(start), m_optional(optionalWork), m_R(std::max(1, o.rotations)) {
    if (o.threads > 1) m_arena = std::make_unique<tbb::task_arena>(o.threads);
  }

  void run() {
    auto& pieces = m_res.pieces;
    m_orients.resize(pieces.size());
    m_area.resize(pieces.size());
    for (size_t i = 0; i < pieces.size(); ++i) {
      buildOrients((int)i);
      m_area[i] = std::fabs(signedArea(pieces[i].nestShape));
    }
    std::vector<int> byArea(pieces.size()), byBreadth;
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

    // The fixed trial plan, most useful first: bottom-left gravity in the full width, the
    // used-box and skyline-waste scores, gravity in narrower strips (the fixed width makes the
    // height the packed length), also with the broadest (most curved) pieces first so that
    // the straighter ones fill around them, and a few perturbed orders. Then "jostle" passes.
    // Trials stop early only when the work budget (CPU seconds) or, as a safety stop, the wall
    // budget runs out, so the same machine gives the same layout at any load until then.
    const std::vector<Trial> trials{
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
    std::vector<Layout> kept;  // the best few layouts, best first
    auto better = [](const Layout& a, const Layout& b) {
      return a.sheets.size() < b.sheets.size() ||
             (a.sheets.size() == b.sheets.size() && a.usedBoxArea() < b.usedBoxArea() * (1 - 1e-9));
    };
    auto keep = [&](Layout&& L) {
      ++m_res.nestTrials;
      kept.push_back(std::move(L));
      std::stable_sort(kept.begin(), kept.end(), better);
      if (kept.size() > 3) kept.pop_back();
    };
    // Cost of the last trial without its NFPs (later trials reuse the cached ones).
    double lastWork = 0, lastWall = 0;
    // Trials and jostles leave a sixth of the optional work to the compaction of the best
    // layouts (on the Klein bottle it moves 5-10 pieces and gains 1-1.5 points).
    auto roomFor = [&]() {
      return work() + 1.2 * lastWork <= m_optional - kCompactionShare * (m_optional - m_firstTrialWork) &&
             elapsed() + 1.2 * lastWall <= m_o.budgetSeconds;
    };
    // prefix/prefixLen: the first prefixLen pieces of `order` are those of prefix->order, laid
    // out as there (the greedy is deterministic, so replaying them gives the same state).
    auto runTrial = [&](const Trial& t, const std::vector<int>& order, bool mandatory, Layout& L,
                        const Layout* prefix = nullptr, size_t prefixLen = 0) {
      m_prefix = prefix;
      m_prefixLen = prefix ? prefixLen : 0;
      const double w0 = work(), t0 = elapsed(), nw0 = m_nfpWork, nt0 = m_res.secondsNfp;
      L = Layout{};
      L.at.resize(pieces.size());
      m_trial = t;
      m_order = order;
      m_abortSheets = kept.empty() ? -1 : (int)kept.front().sheets.size();
      L.order = order;
      const int st = layOut(L, mandatory);
      m_prefix = nullptr;
      m_prefixLen = 0;
      lastWork = std::max(0.0, work() - w0 - (m_nfpWork - nw0));
      lastWall = std::max(0.0, elapsed() - t0 - (m_res.secondsNfp - nt0));
      return st;
    };
    for (size_t k = 0; k < trials.size(); ++k) {
      if (!kept.empty() && !roomFor()) break;
      std::vector<int> order = trials[k].order == Order::Area ? byArea : byBreadth;
      if (trials[k].shuffle > 0) {  // swaps of near neighbours, a fixed seed per trial
        std::mt19937 rng(trials[k].shuffle);
        for (size_t i = 0; i + 1 < order.size(); ++i)
          if (rng() % 3 == 0) std::swap(order[i], order[std::min(order.size() - 1, i + 1 + rng() % 3)]);
      }
      Layout L;
      const int st = runTrial(trials[k], order, /*mandatory=*/kept.empty(), L);
      if (st < 0) return;  // cancelled
      if (k == 0) {  // the NFPs are paid for: allow the cheap trials a third of that work at least
        m_optional = std::max(m_optional, 1.35 * work());
        m_firstTrialWork = work();
      }
      if (st == 0) continue;  // aborted (more sheets than the best, a piece too wide, or out of time)
      L.trial = (int)k;
      keep(std::move(L));
    }
    // Jostle (Dowsland et al.): lay out again with the best layout's trial, in the order of the
    // previous layout's heights, top pieces first: pieces that ended on the ragged top go in
    // first, the gaps they left get filled by others.
    if (!kept.empty()) {
      Layout prev = kept.front();
      const Trial base = trials[kept.front().trial];
      for (int it = 0; it < kJostles && roomFor(); ++it) {
        std::vector<int> order(pieces.size());
        for (size_t i = 0; i < order.size(); ++i) order[i] = (int)i;
        std::vector<std::pair<int, double>> top(pieces.size());
        for (size_t i = 0; i < order.size(); ++i) top[i] = {prev.at[i].sheet, -boundingBox(prev.at[i].outline).ymax};
        std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return top[a] < top[b]; });
        Layout L;
        const int st = runTrial(base, order, false, L);
        if (st < 0) return;
        if (st == 0) break;
        L.trial = prev.trial;
        L.jostled = prev.jostled + 1;
        prev = L;
        keep(std::move(L));
      }
    }
    // Local search over the order (what is left of the trial work): the best layout's trial
    // again with its order changed by one move — a swap of two near pieces, a piece from the
    // ragged top moved earlier, or a short block reversed; a move is kept when the layout gets
    // better (fewer sheets, then a smaller used box). Seeded, so the same number of moves gives
    // the same layout. A move costs one trial (the NFPs are cached).
    if (!kept.empty() && kept.front().order.size() > 2) {
      std::mt19937 rng(12345);
      Layout cur = kept.front();
      const Trial base = trials[cur.trial];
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
        if (st < 0) return;
        if (st == 0 || !better(L, cur)) continue;
        L.trial = cur.trial;
        L.jostled = cur.jostled;
        L.searched = cur.searched + 1;
        cur = L;
        keep(std::move(L));
      }
    }
    // Compact the best few (compaction may reorder them), keep the best.
    m_trial = Trial{Score::UsedBox, 1.0};
    for (Layout& L : kept)
      if (!L.budgetExceeded) compact(L);
    std::stable_sort(kept.begin(), kept.end(), better);
    m_res.nestTrial = kept.front().trial;
    m_res.nestJostled = kept.front().jostled;
    m_res.nestSearched = kept.front().searched;
    commit(kept.front());
  }

 private:
  // Work done since the nesting started: CPU seconds of the process (all threads), which a
  // loaded machine inflates far less than wall seconds.
  double work() const { return processCpuSeconds() - m_cpu0; }

  double elapsed() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - m_start).count();
  }

  void buildOrients(int pi) {
    const Piece& p = m_res.pieces[pi];
    // Long side along the sheet's long side (only if it still fits the usable bed that way).
    double base = p.fitAngle;
    {
      Box b = rotatedBox(p.outline, base);
      const bool wide = b.width() >= b.height(), bedWide = m_o.bedWidth >= m_o.bedHeight;
      if (wide != bedWide && b.height() <= m_o.bedWidth - 2 * m_o.margin - 1e-6 &&
          b.width() <= m_o.bedHeight - 2 * m_o.margin - 1e-6)
        base += M_PI / 2;
    }
    const Polygon shape0 = rotated(p.nestShape, base);
    auto add = [&](double a, int step, Polygon shape) {
      Orient o;
      o.angle = a;
      o.step = step;
      o.shape = std::move(shape);
      o.outline = rotated(p.outline, a);
      o.shapeBox = boundingBox(o.shape);
      o.outlineBox = boundingBox(o.outline);
      o.centroid = centroidOf(o.shape);
      envelopes(o);
      m_orients[pi].push_back(std::move(o));
    };
    for (int k = 0; k < m_R; ++k) {
      Polygon s;
      s.reserve(shape0.size());
      for (const Vec2& v : shape0) s.push_back(rotStep(v, k, m_R));
      add(base + 2 * M_PI * k / m_R, k, std::move(s));
    }
    if (m_o.freeRotation) {
      Polygon hull = convexHull(p.nestShape);
      std::vector<std::pair<double, double>> scored;
      for (size_t i = 0; i < hull.size(); ++i) {
        Vec2 e = hull[(i + 1) % hull.size()] - hull[i];
        double a = -std::atan2(e.y, e.x);
        Box b = rotatedBox(hull, a);
        scored.push_back({b.width() * b.height(), a});
      }
      std::sort(scored.begin(), scored.end());
      for (size_t i = 0; i < std::min<size_t>(2, scored.size()); ++i)
        for (double a : {scored[i].second, scored[i].second + M_PI}) add(a, -1, rotated(p.nestShape, a));
    }
  }

  // Cache key of the NFP of (a, oa) fixed and (b, ob) moving, and how to map the cached polygon:
  // cached = NFP(a' at step 0, b' at step r) for a' < b' (stepped orientations), or the full key
  // for the extra orientations.
  struct NfpKey {
    int a, oa, b, ob;
    bool operator<(const NfpKey& o) const { return std::tie(a, oa, b, ob) < std::tie(o.a, o.oa, o.b, o.ob); }
  };
  struct NfpUse {
    NfpKey key;
    int rot = 0;       // rotate the cached polygon by this step
    double sign = 1;   // then negate (-1) when the pair was swapped
  };
  struct CachedNfp {
    PolygonWithHoles nfp;
    Box box;  // of the outer loop
  };
  NfpUse nfpUse(int a, int oa, int b, int ob) const {
    const int sa = m_orients[a][oa].step, sb = m_orients[b][ob].step;
    if (sa < 0 || sb < 0) return {{a, oa, b, ob}, 0, 1};
    if (a < b) return {{a, 0, b, ((sb - sa) % m_R + m_R) % m_R}, sa, 1};
    return {{b, 0, a, ((sa - sb) % m_R + m_R) % m_R}, sb, -1};
  }

  // Computes the missing NFPs of `keys` (in parallel).
  void ensureNfps(std::vector<NfpKey> keys) {
    std::sort(keys.begin(), keys.end());
    keys.erase(std::unique(keys.begin(), keys.end(), [](const NfpKey& x, const NfpKey& y) {
                 return !(x < y) && !(y < x);
               }), keys.end());
    std::vector<NfpKey> missing;
    for (const NfpKey& k : keys)
      if (!m_cache.count(k)) missing.push_back(k);
    if (missing.empty()) return;
    const double t0 = elapsed(), w0 = work();
    std::vector<PolygonWithHoles> out(missing.size());
    auto one = [&](size_t i) {
      const NfpKey& k = missing[i];
      out[i] = noFitPolygon(m_orients[k.a][k.oa].shape, m_orients[k.b][k.ob].shape);
    };
    if (missing.size() > 1 && m_arena) {
      m_arena->execute([&] { tbb::parallel_for(size_t(0), missing.size(), one); });
    } else {
      for (size_t i = 0; i < missing.size(); ++i) one(i);
    }
    for (size_t i = 0; i < missing.size(); ++i) {
      const Box b = boundingBox(out[i].outer);
      m_cache.emplace(missing[i], CachedNfp{std::move(out[i]), b});
    }
    m_res.nfpsComputed += (int)missing.size();
    m_res.secondsNfp += elapsed() - t0;
    m_nfpWork += work() - w0;
    m_res.workNfp = m_nfpWork;
  }

  // The cached NFP of (a, oa) fixed and (b, ob) moving and how to map it (computed if missing).
  const CachedNfp& cachedNfp(int a, int oa, int b, int ob, NfpUse& u) {
    u = nfpUse(a, oa, b, ob);
    auto it = m_cache.find(u.key);
    if (it == m_cache.end()) {
      ensureNfps({u.key});
      it = m_cache.find(u.key);
    }
    return it->second;
  }

  // The container of the current trial on a sheet: the usable bed, narrowed for strip trials.
  Box container() const {
    const double m = m_o.margin;
    const double w = (m_o.bedWidth - 2 * m) * m_trial.widthFraction;
    return Box{m, m, m + w, m_o.bedHeight - m};
  }

  struct Edge {
    Vec2 a, b;
    int owner;
  };
  // Buffers of candidates() (kept between calls to avoid reallocations).
  struct Scratch {
    std::vector<Edge> edges;
    std::vector<Vec2> pts;
    std::vector<Candidate> byBound;
    std::vector<std::vector<int>> grid;
    std::vector<int> bandStart, bandList, bandFill, touched;
    std::vector<char> parity, near;
  };

  // Best few feasible translations of piece pi at orientation oi on a sheet, best first.
  //
  // The NFPs of the placed pieces are mapped (rotation step, sign, translation) straight into
  // one edge list in sheet coordinates, without copying the cached polygons. A candidate p is
  // blocked by NFP k when it lies inside k's region (even-odd over all of k's loops: the outer
  // boundary minus the pockets) and farther than the tolerance from every edge of k; both are
  // decided with horizontal bands over the inner-fit rectangle (each band lists the edges whose
  // y range meets it), so a test costs the edges of one band instead of every vertex of every
  // NFP whose box contains p.
  std::vector<Candidate> candidates(const Sheet& sh, int pi, int oi, Scratch& sc) {
    const Orient& O = m_orients[pi][oi];
    const double eps = 1e-7, tol = 1e-7;
    const Box c = container();
    Box ifp{c.xmin - O.outlineBox.xmin + eps, c.ymin - O.outlineBox.ymin + eps, c.xmax - O.outlineBox.xmax - eps,
            c.ymax - O.outlineBox.ymax - eps};
    if (ifp.xmin > ifp.xmax || ifp.ymin > ifp.ymax) return {};
    std::vector<Edge>& edges = sc.edges;
    edges.clear();
    int owners = 0;
    Box occupied;
    std::vector<Vec2>& pts = sc.pts;
    pts.assign({{ifp.xmin, ifp.ymin}, {ifp.xmax, ifp.ymin}, {ifp.xmin, ifp.ymax}, {ifp.xmax, ifp.ymax}});
    auto inIfp = [&](const Vec2& p) {
      return p.x >= ifp.xmin && p.x <= ifp.xmax && p.y >= ifp.ymin && p.y <= ifp.ymax;
    };
    for (const Placed& pl : sh.placed) {
      occupied.add(pl.outlineBox);
      // Cheap reject by boxes: the NFP lies within the sum of the shapes' boxes.
      const Box& A = m_orients[pl.piece][pl.orient].shapeBox;
      Box b{A.xmin - O.shapeBox.xmax + pl.t.x, A.ymin - O.shapeBox.ymax + pl.t.y, A.xmax - O.shapeBox.xmin + pl.t.x,
            A.ymax - O.shapeBox.ymin + pl.t.y};
      if (!boxesOverlap(b, ifp)) continue;
      NfpUse u;
      const CachedNfp& cn = cachedNfp(pl.piece, pl.orient, pi, oi, u);
      // The mapped NFP's box (exact for quarter turns, a superset otherwise).
      Box nb;
      for (const Vec2& q : {Vec2(cn.box.xmin, cn.box.ymin), Vec2(cn.box.xmax, cn.box.ymin),
                            Vec2(cn.box.xmin, cn.box.ymax), Vec2(cn.box.xmax, cn.box.ymax)})
        nb.add(rotStep(q, u.rot, m_R) * u.sign + pl.t);
      if (!boxesOverlap(nb, ifp)) continue;
      const int k = owners++;
      const RotMap map(u.rot, m_R, u.sign, pl.t);
      auto addLoop = [&](const Polygon& loop) {
        const size_t n = loop.size();
        if (n == 0) return;
        const size_t e0 = edges.size();
        for (size_t i = 0; i < n; ++i) edges.push_back({map(loop[i]), {}, k});
        for (size_t i = 0; i < n; ++i) edges[e0 + i].b = edges[e0 + (i + 1) % n].a;
        for (size_t i = e0; i < e0 + n; ++i) {
          const Vec2 &a = edges[i].a, &b = edges[i].b;
          if (inIfp(a)) pts.push_back(a);
          // Crossings with the inner-fit rectangle's sides.
          for (double x : {ifp.xmin, ifp.xmax})
            if ((a.x - x) * (b.x - x) < 0) {
              double y = a.y + (x - a.x) * (b.y - a.y) / (b.x - a.x);
              if (y >= ifp.ymin && y <= ifp.ymax) pts.push_back({x, y});
            }
          for (double y : {ifp.ymin, ifp.ymax})
            if ((a.y - y) * (b.y - y) < 0) {
              double x = a.x + (y - a.y) * (b.x - a.x) / (b.y - a.y);
              if (x >= ifp.xmin && x <= ifp.xmax) pts.push_back({x, y});
            }
        }
      };
      addLoop(cn.nfp.outer);
      for (const Polygon& h : cn.nfp.holes) addLoop(h);
    }
    // Intersections between edges of different NFPs (grid over the inner-fit rectangle).
    if (owners > 1) {
      const int G = 64;
      double cw = std::max(1e-6, (ifp.xmax - ifp.xmin) / G), chh = std::max(1e-6, (ifp.ymax - ifp.ymin) / G);
      std::vector<std::vector<int>>& grid = sc.grid;
      grid.resize((size_t)G * G);
      for (auto& cell : grid) cell.clear();
      for (size_t e = 0; e < edges.size(); ++e) {
        Box b;
        b.add(edges[e].a);
        b.add(edges[e].b);
        if (!boxesOverlap(b, ifp)) continue;
        int x0 = std::clamp((int)((b.xmin - ifp.xmin) / cw), 0, G - 1), x1 = std::clamp((int)((b.xmax - ifp.xmin) / cw), 0, G - 1);
        int y0 = std::clamp((int)((b.ymin - ifp.ymin) / chh), 0, G - 1), y1 = std::clamp((int)((b.ymax - ifp.ymin) / chh), 0, G - 1);
        if ((size_t)(x1 - x0 + 1) * (y1 - y0 + 1) > 4096) continue;  // huge edge: endpoints suffice
        for (int y = y0; y <= y1; ++y)
          for (int x = x0; x <= x1; ++x) grid[(size_t)y * G + x].push_back((int)e);
      }
      for (const auto& cell : grid)
        for (size_t i = 0; i < cell.size(); ++i)
          for (size_t j = i + 1; j < cell.size(); ++j) {
            const Edge &e1 = edges[cell[i]], &e2 = edges[cell[j]];
            if (e1.owner == e2.owner) continue;
            Vec2 x;
            if (segIntersect(e1.a, e1.b, e2.a, e2.b, x) && inIfp(x)) pts.push_back(x);
          }
    }
    // Bands: edges by the rows of the inner-fit rectangle their y range (grown by tol) meets.
    const int rows = std::clamp((int)(edges.size() / 4), 1, 2048);
    const double y0 = ifp.ymin, rh = std::max(1e-9, (ifp.ymax - ifp.ymin) / rows);
    auto rowOf = [&](double y) { return std::clamp((int)std::floor((y - y0) / rh), 0, rows - 1); };
    std::vector<int>& start = sc.bandStart;
    std::vector<int>& list = sc.bandList;
    start.assign((size_t)rows + 1, 0);
    auto edgeRows = [&](const Edge& e, int& r0, int& r1) {
      const double lo = std::min(e.a.y, e.b.y) - tol, hi = std::max(e.a.y, e.b.y) + tol;
      if (hi < ifp.ymin || lo > ifp.ymax) return false;
      r0 = rowOf(lo);
      r1 = rowOf(hi);
      return true;
    };
    for (const Edge& e : edges) {
      int r0, r1;
      if (!edgeRows(e, r0, r1)) continue;
      for (int r = r0; r <= r1; ++r) ++start[(size_t)r + 1];
    }
    for (int r = 0; r < rows; ++r) start[(size_t)r + 1] += start[r];
    list.resize((size_t)start[rows]);
    {
      std::vector<int>& fill = sc.bandFill;
      fill.assign(start.begin(), start.end() - 1);
      for (size_t i = 0; i < edges.size(); ++i) {
        int r0, r1;
        if (!edgeRows(edges[i], r0, r1)) continue;
        for (int r = r0; r <= r1; ++r) list[(size_t)fill[r]++] = (int)i;
      }
    }
    std::vector<char>& parity = sc.parity;
    std::vector<char>& near = sc.near;
    parity.assign((size_t)owners, 0);
    near.assign((size_t)owners, 0);
    std::vector<int>& touched = sc.touched;
    const double tol2 = tol * tol;
    auto blockedAt = [&](const Vec2& p) {
      const int r = rowOf(p.y);
      touched.clear();
      for (int j = start[r]; j < start[(size_t)r + 1]; ++j) {
        const Edge& e = edges[(size_t)list[(size_t)j]];
        const Vec2 &a = e.a, &b = e.b;
        bool touch = false;
        if ((a.y > p.y) != (b.y > p.y)) {
          const double x = a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y);
          if (p.x < x) parity[(size_t)e.owner] ^= 1, touch = true;
        }
        if (p.x >= std::min(a.x, b.x) - tol && p.x <= std::max(a.x, b.x) + tol && !near[(size_t)e.owner]) {
          const Vec2 ab = b - a, ap = p - a;
          const double l2 = dot(ab, ab);
          const double t = l2 > 0 ? std::clamp(dot(ap, ab) / l2, 0.0, 1.0) : 0.0;
          const Vec2 d = ap - ab * t;
          if (dot(d, d) <= tol2) near[(size_t)e.owner] = 1, touch = true;
        }
        if (touch) touched.push_back(e.owner);
      }
      bool blocked = false;
      for (int k : touched) {
        if (parity[(size_t)k] && !near[(size_t)k]) blocked = true;
      }
      for (int k : touched) parity[(size_t)k] = near[(size_t)k] = 0;
      return blocked;
    };
    // Scores: the skyline-waste score is its lift and drift terms plus the waste below the
    // piece (>= 0), the others are cheap. Points go in the order of that lower bound; the
    // blocked test (the cost) runs only until the best kMaxCandidates feasible scores are
    // known to beat every remaining bound.
    const double W = m_o.bedWidth, H = m_o.bedHeight;
    auto lowerBound = [&](const Vec2& p) {
      if (m_trial.score == Score::Waste)
        return m_trial.lift * O.shapeBox.width() * (O.centroid.y + p.y - c.ymin) + 1e-3 * (O.centroid.x + p.x);
      if (m_trial.score == Score::Gravity) {
        // Bottom-left fill by the centroid: lowest first, then leftmost.
        const Vec2 g = O.centroid + p;
        return g.y + 0.05 * g.x;
      }
      const Box nb = shifted(O.outlineBox, p);
      Box u = occupied;
      u.add(nb);
      return u.width() * u.height() + 1e-3 * W * H * ((nb.xmin + nb.xmax) / W + (nb.ymin + nb.ymax) / H);
    };
    std::vector<Candidate>& byBound = sc.byBound;
    byBound.clear();
    for (const Vec2& p : pts) byBound.push_back({p, lowerBound(p)});
    std::sort(byBound.begin(), byBound.end(), [](const Candidate& a, const Candidate& b) {
      return a.score < b.score || (a.score == b.score && (a.t.x < b.t.x || (a.t.x == b.t.x && a.t.y < b.t.y)));
    });
    std::vector<Candidate> out;
    for (const Candidate& cb : byBound) {
      if (out.size() >= kMaxCandidates && cb.score >= out.back().score) break;
      if (owners > 0 && blockedAt(cb.t)) continue;
      const double score =
          m_trial.score == Score::Waste ? cb.score + wasteBelow(sh, O, cb.t, c) : cb.score;
      auto at = std::upper_bound(out.begin(), out.end(), score,
                                 [](double v, const Candidate& x) { return v < x.score; });
      out.insert(at, Candidate{cb.t, score});
      if (out.size() > kMaxCandidates) out.pop_back();
    }
    return out;
  }

  // Skyline columns of the container c.
  static size_t skyColumns(const Box& c) { return (size_t)std::ceil(c.width() / kSkylineColumn) + 1; }

  // Area between the lower envelope of piece orientation O at translation t and the sheet's
  // skyline, over the columns the piece spans (columns where the piece passes under the
  // skyline, into a pocket, cost nothing).
  double wasteBelow(const Sheet& sh, const Orient& O, const Vec2& t, const Box& c) const {
    const double x0 = O.shapeBox.xmin + t.x;
    const long n = (long)O.bottom.size();
    const long j0 = std::max(0L, (long)std::ceil((x0 - c.xmin) / kSkylineColumn - 0.5));
    const long j1 = (long)std::floor((x0 + O.shapeBox.width() - c.xmin) / kSkylineColumn - 0.5);
    double w = 0;
    for (long j = j0; j <= j1; ++j) {
      const double xc = c.xmin + (j + 0.5) * kSkylineColumn;
      long k = std::lround((xc - x0) / kProfileStep);
      if (k < 0 || k >= n) continue;
      const double sky = sh.sky.empty() || j >= (long)sh.sky.size() ? c.ymin : sh.sky[j];
      const double gap = O.bottom[k] + t.y - sky;
      if (gap > 0) w += gap;
    }
    return w * kSkylineColumn;
  }

  // Raises the skyline of sheet sh (container c) to the top of the placed piece.
  void raiseSkyline(Sheet& sh, const Orient& O, const Vec2& t, const Box& c) const {
    if (sh.sky.empty()) sh.sky.assign(skyColumns(c), c.ymin);
    const double x0 = O.shapeBox.xmin + t.x;
    for (size_t k = 0; k < O.top.size(); ++k) {
      const double x = x0 + k * kProfileStep;
      const long j = (long)std::floor((x - c.xmin) / kSkylineColumn);
      if (j < 0 || j >= (long)sh.sky.size()) continue;
      sh.sky[j] = std::max(sh.sky[j], (double)O.top[k] + t.y);
    }
  }

  bool verify(const Sheet& sh, int pi, int oi, const Vec2& t, Polygon& placedOutline) {
    const Orient& O = m_orients[pi][oi];
    placedOutline = transformed(m_res.pieces[pi].outline, Rigid2{O.angle, t});
    const double m = m_o.margin;
    for (const Vec2& v : placedOutline)
      if (!(v.x >= m && v.x <= m_o.bedWidth - m && v.y >= m && v.y <= m_o.bedHeight - m)) return false;
    Box b = boundingBox(placedOutline);
    for (const Placed& pl : sh.placed) {
      if (pl.piece == pi) continue;
      if (!boxesOverlap(b, pl.outlineBox, m_o.spacing + 1)) continue;
      if (!separatedAtLeast(m_placedOutline[pl.piece]->outline, placedOutline, m_o.spacing)) return false;
    }
    return true;
  }

  // Verified candidates of piece pi on sheet s of L, best first (at most `want`).
  std::vector<std::pair<Candidate, int>> ranked(const Sheet& sh, int pi) {
    // The NFPs this piece needs against everything on the sheet, computed in parallel.
    std::vector<NfpKey> keys;
    for (const Placed& pl : sh.placed)
      for (size_t oi = 0; oi < m_orients[pi].size(); ++oi)
        keys.push_back(nfpUse(pl.piece, pl.orient, pi, (int)oi).key);
    ensureNfps(std::move(keys));
    // The orientations are independent (the NFP cache is only read here): one task each.
    const size_t no = m_orients[pi].size();
    if (m_scratch.size() < no) m_scratch.resize(no);
    std::vector<std::vector<Candidate>> per(no);
    auto one = [&](size_t oi) { per[oi] = candidates(sh, pi, (int)oi, m_scratch[oi]); };
    if (no > 1 && m_arena) {
      m_arena->execute([&] { tbb::parallel_for(size_t(0), no, one); });
    } else {
      for (size_t oi = 0; oi < no; ++oi) one(oi);
    }
    std::vector<std::pair<Candidate, int>> all;
    for (size_t oi = 0; oi < no; ++oi)
      for (const Candidate& c : per[oi]) all.push_back({c, (int)oi});
    std::sort(all.begin(), all.end(), [](auto& a, auto& b) { return a.first.score < b.first.score; });
    return all;
  }

  void bindOutlines(Layout& L) {
    m_placedOutline.assign(L.at.size(), nullptr);
    for (size_t i = 0; i < L.at.size(); ++i) m_placedOutline[i] = &L.at[i];
  }

  bool placeOn(Layout& L, int s, int pi) {
    std::vector<std::pair<Candidate, int>> all = ranked(L.sheets[s], pi);
    for (size_t k = 0; k < std::min<size_t>(all.size(), 8); ++k) {
      Polygon placed;
      if (!verify(L.sheets[s], pi, all[k].second, all[k].first.t, placed)) continue;
      commitPlacement(L, s, pi, all[k].second, all[k].first.t, std::move(placed));
      return true;
    }
    return false;
  }

  void commitPlacement(Layout& L, int s, int pi, int oi, const Vec2& t, Polygon placed) {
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
  int layOut(Layout& L, bool mandatory) {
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
  void compact(Layout& L) {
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
  void shelfPack(Layout& L, const std::vector<int>& rest) {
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

  void commit(const Layout& L) {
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

  const FabOptions& m_o;
  FabResult& m_res;
  std::chrono::steady_clock::time_point m_start;
  double m_optional;  // optional trials and compaction stop after this much work (CPU s)
  double m_cpu0 = processCpuSeconds();
  double m_nfpWork = 0;  // CPU seconds spent on NFPs
  double m_firstTrialWork = 0;  // work when the first (mandatory) trial ended
  int m_R;
  Trial m_trial{Score::Gravity, 1.0};
  int m_abortSheets = -1;
  const Layout* m_prefix = nullptr;  // layOut replays the first m_prefixLen placements of this
  size_t m_prefixLen = 0;
  std::vector<std::vector<Orient>> m_orients;
  std::vector<double> m_area;
  std::vector<int> m_order;
  std::vector<const Placement*> m_placedOutline;
  std::map<NfpKey, CachedNfp> m_cache;
  std::vector<Scratch> m_scratch;  // one per orientation (they are evaluated in parallel)
  std::unique_ptr<tbb::task_arena> m_arena;
};

}  // namespace

double processCpuSeconds() {
  rusage u{};
  if (getrusage(RUSAGE_SELF, &u) != 0) return 0;
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

void nestPieces(const FabOptions& o, FabResult& result, std::chrono::steady_clock::time_point start,
                double optionalWork) {
  Nester n(o, result, start, optionalWork);
  n.run();
}

void verifyLayout(FabResult& r) {
  r.overlapsFound = r.offSheetFound = r.nonSimpleFound = 0;
  for (const Piece& p : r.pieces) {
    if (!isSimplePolygon(p.placedOutline)) ++r.nonSimpleFound;
    for (const Vec2& v : p.placedOutline)
      if (!(v.x >= r.margin && v.x <= r.bedWidth - r.margin && v.y >= r.margin && v.y <= r.bedHeight - r.margin)) {
        ++r.offSheetFound;
        break;
      }
  }
  for (const SheetInfo& s : r.sheets)
    for (size_t i = 0; i < s.pieces.size(); ++i)
      for (size_t j = i + 1; j < s.pieces.size(); ++j) {
        const Piece &a = r.pieces[s.pieces[i]], &b = r.pieces[s.pieces[j]];
        Box ba = boundingBox(a.placedOutline), bb = boundingBox(b.placedOutline);
        if (!boxesOverlap(ba, bb, r.spacing + 1)) continue;
        if (!separatedAtLeast(a.placedOutline, b.placedOutline, r.spacing)) ++r.overlapsFound;
      }
}

}  // namespace weft::fab::detail
