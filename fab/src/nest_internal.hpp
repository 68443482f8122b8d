// The nester's internals (fab/src/nest*.cpp; the method is described at the top of nest.cpp):
// the layout data (orientations, sheets, placements, layouts, trials), small exact-where-possible
// geometry helpers, the no-fit-polygon cache and the Nester that runs the trials.
//   nest.cpp            orientations of the pieces, nestPieces(), verifyLayout()
//   nest_nfp.cpp        NfpCache: NFPs per unordered pair and relative rotation step
//   nest_candidates.cpp candidate translations on a sheet, scores, exact verification
//   nest_search.cpp     the trial plan, jostle passes, local search over the order, compaction,
//                       greedy layout, shelf fallback, commit into the FabResult
// Millimetres; sheet origin at the lower-left corner. Internal header (not installed).
#pragma once
#include <tbb/task_arena.h>

#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <tuple>
#include <algorithm>
#include <vector>

#include "fab_internal.hpp"
#include "weft/fab/exact.hpp"
#include "weft/fab/geometry.hpp"

namespace weft::fab::detail::nesting {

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

inline bool boxesOverlap(const Box& a, const Box& b, double pad = 0) {
  return !(a.xmin > b.xmax + pad || b.xmin > a.xmax + pad || a.ymin > b.ymax + pad || b.ymin > a.ymax + pad);
}

inline Box shifted(const Box& b, const Vec2& t) { return Box{b.xmin + t.x, b.ymin + t.y, b.xmax + t.x, b.ymax + t.y}; }

inline Vec2 centroidOf(const Polygon& p) {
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
inline Vec2 rotStep(const Vec2& v, int k, int R) {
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

inline bool segIntersect(const Vec2& a, const Vec2& b, const Vec2& c, const Vec2& d, Vec2& x) {
  Vec2 r = b - a, s = d - c;
  double den = cross(r, s);
  if (std::fabs(den) < 1e-14) return false;
  double t = cross(c - a, s) / den, u = cross(c - a, r) / den;
  if (t < -1e-12 || t > 1 + 1e-12 || u < -1e-12 || u > 1 + 1e-12) return false;
  x = a + r * t;
  return true;
}

// Lower and upper envelope of o.shape on vertical lines kProfileStep apart (nest.cpp).
void envelopes(Orient& o);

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

// No-fit polygons of the nesting shapes per unordered pair of pieces and relative rotation step
// (the extra, free orientations per full key). NFP(B, A) = -NFP(A, B) and a common rotation of
// both pieces rotates the NFP, so one cached polygon serves every orientation pair with the same
// relative step. Not thread-safe for writes: compute() runs the Minkowski sums in parallel and
// inserts serially; lookups are read-only.
class NfpCache {
 public:
  // orients: per piece its orientations (outlives the cache); R: rotation steps; arena: where the
  // missing NFPs are computed in parallel (nullptr: serially).
  NfpCache(const std::vector<std::vector<Orient>>& orients, int R, tbb::task_arena* arena)
      : m_orients(orients), m_R(R), m_arena(arena) {}
  // The cached entry and mapping for (a, oa) fixed and (b, ob) moving.
  NfpUse use(int a, int oa, int b, int ob) const;
  // The keys of `keys` not cached yet (sorted, without duplicates).
  std::vector<NfpKey> missing(std::vector<NfpKey> keys) const;
  // Computes and caches the NFPs of `keys` (none of them cached yet).
  void compute(const std::vector<NfpKey>& keys);
  // The cached entry of key (nullptr when missing).
  const CachedNfp* find(const NfpKey& key) const;

 private:
  const std::vector<std::vector<Orient>>& m_orients;
  int m_R;
  tbb::task_arena* m_arena;
  std::map<NfpKey, CachedNfp> m_cache;
};

// Better layout: fewer sheets, then a smaller total used box.
bool betterLayout(const Layout& a, const Layout& b);

class Nester {
 public:
  Nester(const FabOptions& o, FabResult& res, std::chrono::steady_clock::time_point start, double optionalWork)
      : m_o(o),
        m_res(res),
        m_start(start),
        m_optional(optionalWork),
        m_R(std::max(1, o.rotations)),
        m_arena(o.threads > 1 ? std::make_unique<tbb::task_arena>(o.threads) : nullptr),
        m_nfps(m_orients, m_R, m_arena.get()) {}

  void run();

 private:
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
    // the bands of the inner-fit rectangle (bandRows rows of height bandHeight from bandY0)
    int bandRows = 1;
    double bandY0 = 0, bandHeight = 1;
  };

  // --- search (nest_search.cpp)
  // The piece orders of the trial plan: decreasing area, decreasing breadth (5 % buckets).
  void sortOrders(std::vector<int>& byArea, std::vector<int>& byBreadth) const;
  // The fixed trial plan (false: cancelled).
  bool runTrialPlan(const std::vector<int>& byArea, const std::vector<int>& byBreadth);
  // Jostle passes on the best layout (false: cancelled).
  bool jostle();
  // Local search over the best layout's order (false: cancelled).
  bool localSearch();
  // One trial into L (prefix: replay its first prefixLen placements). Returns layOut's status.
  int runTrial(const Trial& t, const std::vector<int>& order, bool mandatory, Layout& L,
               const Layout* prefix = nullptr, size_t prefixLen = 0);
  void keep(Layout&& L);
  bool roomFor() const;
  int layOut(Layout& L, bool mandatory);
  void compact(Layout& L);
  void shelfPack(Layout& L, const std::vector<int>& rest);
  void commit(const Layout& L);
  bool placeOn(Layout& L, int s, int pi);
  void commitPlacement(Layout& L, int s, int pi, int oi, const Vec2& t, Polygon placed);
  void bindOutlines(Layout& L);

  // --- orientations and NFPs (nest.cpp, nest_nfp.cpp)
  // Work done since the nesting started: CPU seconds of the process (all threads), which a
  // loaded machine inflates far less than wall seconds.
  double work() const { return processCpuSeconds() - m_cpu0; }
  double elapsed() const;
  void buildOrients(int pi);
  NfpUse nfpUse(int a, int oa, int b, int ob) const { return m_nfps.use(a, oa, b, ob); }
  void ensureNfps(std::vector<NfpKey> keys);
  const CachedNfp& cachedNfp(int a, int oa, int b, int ob, NfpUse& u);

  // --- candidates (nest_candidates.cpp)
  Box container() const;
  std::vector<Candidate> candidates(const Sheet& sh, int pi, int oi, Scratch& sc);
  int gatherNfpEdges(const Sheet& sh, int pi, int oi, const Box& ifp, Scratch& sc, Box& occupied);
  static void addNfpCrossings(const Box& ifp, Scratch& sc);
  static void buildBands(const Box& ifp, double tol, Scratch& sc, int owners);
  static bool blockedAt(const Vec2& p, double tol, Scratch& sc);
  double lowerBound(const Orient& O, const Vec2& p, const Box& c, const Box& occupied) const;
  static size_t skyColumns(const Box& c) { return (size_t)std::ceil(c.width() / kSkylineColumn) + 1; }
  double wasteBelow(const Sheet& sh, const Orient& O, const Vec2& t, const Box& c) const;
  void raiseSkyline(Sheet& sh, const Orient& O, const Vec2& t, const Box& c) const;
  bool verify(const Sheet& sh, int pi, int oi, const Vec2& t, Polygon& placedOutline);
  std::vector<std::pair<Candidate, int>> ranked(const Sheet& sh, int pi);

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
  std::unique_ptr<tbb::task_arena> m_arena;
  NfpCache m_nfps;
  std::vector<Scratch> m_scratch;  // one per orientation (they are evaluated in parallel)
  // the search state
  std::vector<Layout> m_kept;  // the best few layouts, best first
  double m_lastWork = 0, m_lastWall = 0;  // cost of the last trial without its NFPs
};

}  // namespace weft::fab::detail::nesting
