// runFab: the fabrication pipeline driver (planar ribbons -> pieces -> marks -> nesting -> exact
// verification) and the fab_report.json writer. Millimetres; see weft/fab/fab.hpp.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <tuple>
#include <nlohmann/json.hpp>

#include "fab_internal.hpp"
#include "weft/errors.hpp"
#include "weft/fab/stroke_font.hpp"

namespace weft::fab {

namespace {
// At most this many pieces in the first piece-size variant that is nested: NFP work grows with
// the square of the count, and the first variant must leave the default work budget room for
// trials (fab_report.json's nest seconds on the reference designs, docs/fab.md).
constexpr size_t kFirstVariantPieces = 130;
// Default work budget (CPU seconds of the layout search) as a share of the wall budget: on an
// idle 2-core machine the search then ends well inside the wall budget (NFPs run on 2 threads).
constexpr double kDefaultWorkShare = 0.75;

// Whether layout a beats b (same sheet count): a denser used area, and where a has more pieces
// (more glue joints) its used boxes must also be smaller by at least 2 % of one sheet: splitting
// further pays only where it saves material worth mentioning (not for a single small strip).
bool denserEnough(const FabResult& a, const FabResult& b, double sheetArea) {
  if (!(a.utilisationUsed > b.utilisationUsed + 1e-9)) return false;
  if (a.pieces.size() <= b.pieces.size()) return true;
  const double boxA = a.totalOutlineArea / std::max(1e-12, a.utilisationUsed);
  const double boxB = b.totalOutlineArea / std::max(1e-12, b.utilisationUsed);
  return boxB - boxA >= 0.02 * sheetArea;
}

double secondsSince(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

double physicalScale(const Design& d, const FabOptions& o) {
  if (o.sizeMm > 0) {
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY), hi = -lo;
    for (const DesignRibbon& r : d.ribbons)
      for (const auto& p : r.points) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
    double extent = (hi - lo).maxCoeff();
    if (!(extent > 0) || !std::isfinite(extent))
      throw InputError("--size: the design has no woven geometry to measure (no ribbon points)");
    return o.sizeMm / extent;
  }
  double s = o.mmPerUnit > 0 ? o.mmPerUnit : d.mmPerUnit;
  if (!(s > 0) || !std::isfinite(s)) throw InputError("design: mmPerUnit must be positive (use --size)");
  return s;
}
}  // namespace

FabResult runFab(const Design& design, const FabOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  if (!(o.bedWidth > 0) || !(o.bedHeight > 0) || !std::isfinite(o.bedWidth) || !std::isfinite(o.bedHeight))
    throw InputError("--bed: sizes must be positive");
  if (!(o.margin >= 0) || 2 * o.margin >= std::min(o.bedWidth, o.bedHeight))
    throw InputError("--margin: must be >= 0 and leave room on the bed");
  if (!(o.spacing >= 0) || !std::isfinite(o.spacing)) throw InputError("--spacing: must be >= 0");
  if (!(o.kerf >= 0) || !std::isfinite(o.kerf)) throw InputError("--kerf: must be >= 0");
  // The spacing is kept between the kerf-compensated cut lines (the beam centres): below the
  // kerf the beams of two neighbours would overlap.
  if (o.kerf > o.spacing) throw InputError("--kerf: must not exceed --spacing (the gap between cut lines)");
  if (!(o.cutSpeed > 0) || !std::isfinite(o.cutSpeed)) throw InputError("--cut-speed: must be positive (mm/s)");
  if (!(o.budgetSeconds > 0)) throw InputError("--budget: must be positive");
  if (!(o.workSeconds >= 0) || !std::isfinite(o.workSeconds)) throw InputError("--work: must be >= 0 CPU seconds");
  if (design.ribbons.empty()) throw InputError("design: no ribbons to fabricate");
  if (o.templates != "nested" && o.templates != "tiled")
    throw InputError("--templates: use nested or tiled, got '" + o.templates + "'");

  FabResult res;
  res.bedWidth = o.bedWidth;
  res.bedHeight = o.bedHeight;
  res.margin = o.margin;
  res.spacing = o.spacing;
  res.kerf = o.kerf;
  res.mmPerUnit = physicalScale(design, o);
  const double mm = res.mmPerUnit;

  // Over/under as the weaving guide shows it (render/src/guide.cpp planGuide): "over" = on the
  // outside of the model, with the crossing normals' global orientation from their centroid.
  {
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (const auto& c : design.crossings) centroid += c.position;
    if (!design.crossings.empty()) centroid /= double(design.crossings.size());
    double sum = 0;
    for (const auto& c : design.crossings) sum += c.normal.dot(c.position - centroid);
    res.normalsPointOutside = sum >= 0;
  }
  constexpr double kMaxRibbonMm = 1e5, kMaxTotalMm = 1e6;
  double totalLength = 0, widthLength = 0;  // widthLength: sum of edge length x width (mm^2)
  std::vector<detail::RibbonPlan> plans(design.ribbons.size());
  for (size_t i = 0; i < design.ribbons.size(); ++i) {
    const DesignRibbon& rib = design.ribbons[i];
    detail::RibbonPlan& pl = plans[i];
    double wmax = 0, len = 0;
    for (double w : rib.widths) wmax = std::max(wmax, w * mm);
    for (double l : rib.restLengths) len += l * mm;
    for (size_t k = 0; k < rib.restLengths.size() && k < rib.widths.size(); ++k)
      widthLength += rib.restLengths[k] * mm * rib.widths[k] * mm;
    // Absurd sizes (a corrupt mm_per_unit or rest length) would split into millions of pieces.
    if (!std::isfinite(len) || len > kMaxRibbonMm || !std::isfinite(wmax))
      throw InputError("design: ribbon " + rib.label + " would be " + std::to_string(len / 1000) +
                       " m long (more than 100 m: is mm_per_unit or a rest length wrong? use --size)");
    totalLength += len;
    if (totalLength > kMaxTotalMm)
      throw InputError("design: the ribbons would be more than 1 km long in total (is mm_per_unit wrong? use --size)");
    pl.width = wmax;
    std::vector<std::tuple<double, int, char>> cs;
    for (const RibbonCrossingRef& c : rib.crossings) {
      double s = c.arclength * mm;
      if (rib.closed) s = std::fmod(std::fmod(s, len) + len, len);
      cs.push_back({s, c.crossing, char(c.over == res.normalsPointOutside ? 1 : 0)});
    }
    std::sort(cs.begin(), cs.end());
    for (auto& c : cs) {
      pl.crossingS.push_back(std::get<0>(c));
      pl.crossingIds.push_back(std::get<1>(c));
      pl.crossingOver.push_back(std::get<2>(c));
    }
    // Default tab: 2 widths (at least 20 mm), shortened to fit between crossings (the median
    // gap less the clearances on both sides), but never below 1 width / 8 mm.
    if (o.tabLength > 0) {
      pl.tab = o.tabLength;
    } else {
      std::vector<double> gaps;
      for (size_t k = 1; k < cs.size(); ++k) gaps.push_back(std::get<0>(cs[k]) - std::get<0>(cs[k - 1]));
      if (rib.closed && !cs.empty()) gaps.push_back(std::get<0>(cs.front()) + len - std::get<0>(cs.back()));
      double tab = std::max(20.0, 2 * wmax);
      if (!gaps.empty()) {
        std::nth_element(gaps.begin(), gaps.begin() + gaps.size() / 2, gaps.end());
        double fitGap = gaps[gaps.size() / 2] - 2 * detail::crossingClearance(wmax) - 1.0;
        tab = std::min(tab, std::max(fitGap, std::max(8.0, wmax)));
      }
      pl.tab = tab;
    }
    int reps = rib.closed ? 3 + (int)std::ceil(pl.tab / std::max(len, 1e-9)) : 1;
    pl.planar = planarRibbon(rib, mm, reps);
    res.totalRibbonLength += pl.planar.length;
  }

  // Split + mark + nest once per piece-size limit; keep the fewest sheets, then the best
  // used-area utilisation (or the fewest pieces when asked).
  struct Variant {
    double frac, breadth;  // piece-size limits (fraction of the usable bed; breadth in mm, 0 = none)
  };
  std::vector<Variant> fracs;
  // Breadth limits for the automatic variants: a few ribbon widths (nearly straight bands), but
  // not below a twentieth / tenth of the usable bed's short side.
  const double shortSide = std::min(o.bedWidth, o.bedHeight) - 2 * o.margin;
  double widest = 0;
  for (const auto& pl : plans) widest = std::max(widest, pl.width);
  const double narrowBand = std::max(8 * widest, shortSide / 20), wideBand = std::max(14 * widest, shortSide / 10);
  // Nearly straight bands: 3 widths (a sagitta of one width), at least 1/30 of the short side.
  const double straightBand = std::max(3 * widest, shortSide / 30);
  // Designs whose widths vary (the paper's density-based widths) have most of their length far
  // narrower than the widest ribbon: bands of 4 mean widths (at least 1/50 of the short side)
  // nest those thin strips nearly straight (the Klein bottle at 250 mm: 2.7-8 mm strips, 17.5 mm
  // bands: 32 -> 36.5 % of the used area for 95 -> 108 pieces).
  const double meanWidth = totalLength > 0 ? widthLength / totalLength : widest;
  const double meanBand = std::max(4 * meanWidth, shortSide / 50);
  const bool varyingWidths = meanWidth < 0.7 * widest && meanBand < 0.8 * straightBand;
  // (push_back throughout: GCC 12 warns falsely (-Wnonnull) about assigning initializer lists)
  if (o.pieceAreaFraction > 0 || o.pieceBreadth > 0)
    fracs.push_back({o.pieceAreaFraction > 0 ? std::min(1.0, o.pieceAreaFraction) : 1.0, o.pieceBreadth});
  else if (o.preferFewestPieces)
    for (double f : {1.0, 0.5, 0.25}) fracs.push_back({f, 0});
  else {  // shorter, straighter pieces nest denser: try those first
    if (varyingWidths) fracs.push_back(Variant{1.0, meanBand});
    for (Variant v : {Variant{1.0, straightBand}, Variant{1.0, narrowBand}, Variant{0.25, 0}, Variant{1.0, wideBand},
                      Variant{0.0625, 0}, Variant{0.125, 0}, Variant{1.0, 0}, Variant{0.5, 0}})
      fracs.push_back(v);
  }
  const FabResult base = res;
  bool have = false;
  // The search is planned in work (CPU seconds of the process), the wall budget is a safety stop.
  const double cpu0 = detail::processCpuSeconds();
  auto workSince = [&](double c) { return detail::processCpuSeconds() - c; };
  const double workBudget = o.workSeconds > 0 ? o.workSeconds : kDefaultWorkShare * o.budgetSeconds;
  double lastVariant = 0, lastVariantWork = 0, lastNest = 0, lastNfpWork = 0;
  size_t lastPieces = 0;
  std::string lastError;
  for (size_t v = 0; v < fracs.size(); ++v) {
    const double used = secondsSince(start), usedWork = workSince(cpu0);
    // Start another variant only if one more like the last still fits the work and wall budgets.
    if (have && (usedWork + 1.2 * lastVariantWork > workBudget || used + 1.2 * lastVariant > o.budgetSeconds))
      break;
    FabOptions ov = o;
    ov.pieceAreaFraction = fracs[v].frac;
    ov.pieceBreadth = fracs[v].breadth;
    ov.budgetSeconds = o.budgetSeconds - used;
    if (o.progress) {
      ov.progress = [&, v](double f, const std::string& step) {
        return o.progress((v + f) / fracs.size(), step);
      };
    }
    FabResult r = base;
    const auto tv0 = std::chrono::steady_clock::now();
    const double cv0 = detail::processCpuSeconds();
    int joinCounter = 0;
    std::vector<detail::JoinAtPiece> joins;
    try {
      for (size_t i = 0; i < design.ribbons.size(); ++i) {
        if (ov.progress && !ov.progress(0.3 * i / design.ribbons.size(), "splitting")) {
          r.status = "cancelled";
          return r;
        }
        detail::splitRibbon(design, (int)i, plans[i], ov, r, joinCounter, joins);
      }
    } catch (const InputError& e) {
      // A tighter piece-size limit may be impossible where the full bed is not; if even the
      // full bed (f = 1) fails, nothing can work.
      if (fracs[v].frac >= 1.0 && fracs[v].breadth <= 0) throw;
      lastError = e.what();
      continue;
    }
    // Nesting time grows with the square of the piece count (pairs of no-fit polygons): skip a
    // variant that would not finish within the budget (it would end shelf packed).
    // (the NFP work, 1.3x for the first trial's placements; wall time as the safety stop).
    // The first variant to nest pays the full NFP work of its pieces: leave one with many pieces
    // to later (fewer-piece) variants.
    if (!have && r.pieces.size() > kFirstVariantPieces && v + 1 < fracs.size()) continue;
    if (have && lastPieces > 0) {
      const double ratio = double(r.pieces.size()) / lastPieces;
      if (workSince(cpu0) + 1.3 * lastNfpWork * ratio * ratio > workBudget ||
          secondsSince(start) + lastNest * ratio * ratio > o.budgetSeconds)
        continue;
    }
    detail::addMarks(design, plans, ov, r, joins);
    r.secondsSplit = secondsSince(tv0);
    const auto tn = std::chrono::steady_clock::now();
    const double cn = detail::processCpuSeconds();
    ov.budgetSeconds = o.budgetSeconds - secondsSince(start);  // wall, from the start of nesting
    // Optional nesting work (more layout trials, compaction): the first nested variant (the
    // straightest pieces, usually the densest) gets 3/4 of the work left, later ones an even
    // share of what is left.
    const double left = workBudget - workSince(cpu0);
    const double share = have ? left / double(fracs.size() - v) : 0.75 * left;
    detail::nestPieces(ov, r, tn, share);
    r.secondsNest = secondsSince(tn);
    r.workNest = workSince(cn);
    if (r.status == "cancelled") return r;
    lastVariant = secondsSince(tv0);
    lastVariantWork = workSince(cv0);
    lastNest = r.secondsNest;
    lastNfpWork = r.workNfp;
    lastPieces = r.pieces.size();
    r.pieceAreaFraction = fracs[v].frac;
    r.pieceBreadth = fracs[v].breadth;
    r.variantsTried = (int)v + 1;
    bool better = !have || r.sheets.size() < res.sheets.size();
    if (have && r.sheets.size() == res.sheets.size()) {
      if (o.preferFewestPieces)
        better = r.pieces.size() < res.pieces.size() ||
                 (r.pieces.size() == res.pieces.size() && r.utilisationUsed > res.utilisationUsed);
      else  // more pieces (more glue joints) must pay: see denserEnough
        better = denserEnough(r, res, o.bedWidth * o.bedHeight) ||
                 (r.pieces.size() < res.pieces.size() && !denserEnough(res, r, o.bedWidth * o.bedHeight));
    }
    if (better) {
      int tried = r.variantsTried;
      res = std::move(r);
      res.variantsTried = tried;
      have = true;
    } else {
      res.variantsTried = (int)v + 1;
    }
  }

  if (!have) throw InputError(lastError.empty() ? "no layout found" : lastError);
  const auto tv = std::chrono::steady_clock::now();
  detail::verifyLayout(res);
  res.secondsVerify = secondsSince(tv);
  if (res.overlapsFound || res.offSheetFound || res.nonSimpleFound) {
    res.status = "failed";
    res.message = "exact verification found " + std::to_string(res.overlapsFound) + " overlaps, " +
                  std::to_string(res.offSheetFound) + " pieces off the sheet, " +
                  std::to_string(res.nonSimpleFound) + " non-simple outlines";
  }
  res.job = summariseJob(res, o.cutSpeed);
  if (o.templates == "nested" && res.status == "ok") {
    // The paper templates: the same design split and nested with a page as the bed (no kerf,
    // a 2 mm gap for scissors), with a small share of the budgets.
    FabOptions po = o;
    po.templates = "tiled";
    templatePageArea(o.paper, po.bedWidth, po.bedHeight);
    po.margin = 0;
    po.spacing = 2;
    po.kerf = 0;
    po.pieceAreaFraction = 0;
    po.pieceBreadth = 0;
    po.budgetSeconds = std::max(5.0, o.budgetSeconds - secondsSince(start));
    po.workSeconds = std::max(1.0, 0.25 * workBudget);
    po.progress = nullptr;
    try {
      res.paper = std::make_shared<FabResult>(runFab(design, po));
    } catch (const InputError& e) {  // e.g. a ribbon wider than the page: tile the sheets instead
      res.warnings.push_back(std::string("paper templates tiled: ") + e.what());
    }
  }
  res.secondsTotal = secondsSince(start);
  res.workTotal = workSince(cpu0);
  if (o.progress) o.progress(1.0, "done");
  return res;
}

void templatePageArea(const std::string& paper, double& width, double& height) {
  const bool letter = paper == "letter";
  width = (letter ? 215.9 : 210.0) - 2 * 8;
  height = (letter ? 279.4 : 297.0) - 2 * 8 - 10;
}

JobSummary summariseJob(const FabResult& r, double cutSpeed) {
  JobSummary j;
  j.cutSpeed = cutSpeed;
  j.sheets = (int)r.sheets.size();
  j.materialArea = j.sheets * r.bedWidth * r.bedHeight;
  auto pathLength = [](const Mark& m) {
    double l = polylineLength(m.points);
    if (m.closed && m.points.size() > 2) l += (m.points.front() - m.points.back()).norm();
    return l;
  };
  for (const SheetInfo& s : r.sheets) {
    Box b;
    for (int pi : s.pieces) b.add(boundingBox(r.pieces[pi].placedOutline));
    if (!b.empty()) j.usedBoxArea += b.width() * b.height();
  }
  for (const Piece& p : r.pieces) {
    j.partArea += p.area;
    j.cutLength += polylineLength(p.placedOutline) +
                   (p.placedOutline.empty() ? 0.0 : (p.placedOutline.front() - p.placedOutline.back()).norm());
    ++j.pierces;
    for (const Mark& m : p.marks) {
      const double len = m.shape == Mark::Shape::Circle ? 2 * M_PI * m.radius
                         : m.shape == Mark::Shape::Path ? pathLength(m) : 0.0;
      if (m.kind == MarkKind::Cut) {
        j.cutLength += len;
        if (m.shape == Mark::Shape::Circle || m.closed) ++j.pierces;
      } else if (m.kind == MarkKind::Score) {
        j.scoreLength += len;
      }
      if (m.shape == Mark::Shape::Text)
        for (const Polyline& s : textMarkStrokes(m, p.place)) j.engraveLength += polylineLength(s);
    }
  }
  j.cutSeconds = j.cutLength / cutSpeed;
  j.scoreSeconds = j.scoreLength / cutSpeed;
  return j;
}

std::string fabReportJson(const FabResult& r, const Design& d, const FabOptions& o) {
  nlohmann::json j;
  j["schema"] = "weft.fab/1";
  j["status"] = r.status;
  if (!r.message.empty()) j["message"] = r.message;
  j["design_stage"] = d.stage;
  j["design_hash"] = designContentHash(d);  // weft guide --fab checks it against its design
  j["mm_per_unit"] = r.mmPerUnit;
  j["bed"] = {{"width_mm", r.bedWidth}, {"height_mm", r.bedHeight}};
  j["margin_mm"] = r.margin;
  j["spacing_mm"] = r.spacing;
  // kerf compensation: cut lines = part outlines grown by kerf/2, holes shrunk by kerf/2; the
  // spacing is measured between the compensated cut lines
  j["kerf_mm"] = r.kerf;
  j["labels"] = o.labels == LabelStyle::Stroke ? "stroke" : "filled";
  j["dxf_layers"] = o.dxfSingleLayer ? "single (layer 0, colour 7)" : "CUT (red, 1), SCORE (blue, 5), ENGRAVE (black, 7)";
  j["job"] = {{"cut_length_m", r.job.cutLength / 1000},
              {"score_length_m", r.job.scoreLength / 1000},
              {"engrave_stroke_length_m", r.job.engraveLength / 1000},
              {"pierces", r.job.pierces},
              {"sheets", r.job.sheets},
              {"material_area_m2", r.job.materialArea * 1e-6},
              {"used_box_area_m2", r.job.usedBoxArea * 1e-6},
              {"part_area_m2", r.job.partArea * 1e-6},
              {"cut_speed_mm_s", r.job.cutSpeed},
              {"estimated_cut_seconds", r.job.cutSeconds},
              {"estimated_score_seconds", r.job.scoreSeconds}};
  j["marks"] = o.marks == MarkStyle::Holes ? "holes" : "dots";
  j["paper"] = o.paper;
  j["templates"] = o.templates;
  if (r.paper) {
    const FabResult& p = *r.paper;
    double pw = 0, ph = 0;
    templatePageArea(o.paper, pw, ph);
    nlohmann::json pages = nlohmann::json::array();
    for (const SheetInfo& s : p.sheets) {
      std::vector<std::string> names;
      for (int pi : s.pieces)
        names.push_back(p.pieces[pi].label +
                        (p.pieces[pi].parts > 1 ? " " + std::to_string(p.pieces[pi].part) + "/" +
                                                      std::to_string(p.pieces[pi].parts)
                                                : ""));
      pages.push_back({{"page", s.index + 2}, {"pieces", names}});
    }
    j["template_pages"] = {{"status", p.status},
                           {"pages", p.sheets.size()},
                           {"pieces", p.pieces.size()},
                           {"printable_area_mm", {pw, ph}},
                           {"piece_area_mm2", p.totalOutlineArea},
                           {"utilisation", p.utilisation},
                           {"per_page", pages}};
  }
  j["rotations"] = o.rotations;
  j["over_marks"] = "letter beside the crossing hole: O = this ribbon goes over (outside) there, U = under";
  j["labels_shrunk"] = r.labelsShrunk;
  j["labels_unplaced"] = r.labelsUnplaced;
  {  // as drawn: glyph boxes (cairo's extents) against other labels, marks and the cut lines
    std::vector<const Piece*> all;
    for (const Piece& p : r.pieces) all.push_back(&p);
    const LabelCollisions lc = countLabelCollisions(all);
    j["label_collisions"] = {{"labels", lc.labels}, {"with_label", lc.withLabel}, {"with_mark", lc.withMark},
                             {"with_cut_line", lc.withCut}};
  }
  j["normals_point_outside"] = r.normalsPointOutside;
  j["free_rotation"] = o.freeRotation;
  nlohmann::json pieces = nlohmann::json::array();
  for (size_t i = 0; i < r.pieces.size(); ++i) {
    const Piece& p = r.pieces[i];
    pieces.push_back({{"index", i},
                      {"ribbon", d.ribbons[p.ribbon].id},
                      {"label", p.label},
                      {"part", p.part},
                      {"parts", p.parts},
                      {"length_mm", p.length},
                      {"tab_mm", p.tab},
                      {"area_mm2", p.area},
                      {"cut_area_mm2", p.cutArea},
                      {"start_mm", p.s0},
                      {"end_mm", p.s1},
                      {"crossings", p.crossings},
                      {"crossing_over", p.crossingOver},
                      {"sheet", p.sheet + 1},
                      {"x_mm", p.place.t.x},
                      {"y_mm", p.place.t.y},
                      {"angle_deg", p.place.angle * 180 / M_PI}});
  }
  j["pieces"] = pieces;
  nlohmann::json sheets = nlohmann::json::array();
  char name[64];
  for (const SheetInfo& s : r.sheets) {
    std::snprintf(name, sizeof name, "sheet-%02d.svg", s.index + 1);
    sheets.push_back({{"index", s.index + 1},
                      {"file", name},
                      {"pieces", s.pieces},
                      {"outline_area_mm2", s.usedArea},
                      {"utilisation", s.utilisation}});
  }
  j["sheets"] = sheets;
  j["sheet_count"] = r.sheets.size();
  j["piece_count"] = r.pieces.size();
  j["utilisation"] = r.utilisation;
  j["utilisation_used_area"] = r.utilisationUsed;
  j["total_outline_area_mm2"] = r.totalOutlineArea;
  j["total_ribbon_length_mm"] = r.totalRibbonLength;
  nlohmann::json splits = nlohmann::json::array();
  int nSelf = 0, nBed = 0, nLoop = 0;
  for (const SplitInfo& s : r.splits) {
    splits.push_back({{"ribbon", d.ribbons[s.ribbon].id}, {"label", s.label}, {"join", s.join},
                      {"arclength_mm", s.arclength}, {"reason", s.reason}});
    (s.reason == "bed" ? nBed : s.reason == "closed-loop" ? nLoop : nSelf)++;
  }
  j["splits"] = splits;
  j["split_counts"] = {{"self-intersection", nSelf}, {"bed", nBed}, {"closed-loop", nLoop}};
  j["verification"] = {{"exact", true},
                       {"overlaps", r.overlapsFound},
                       {"off_sheet", r.offSheetFound},
                       {"non_simple", r.nonSimpleFound}};
  j["budget_s"] = o.budgetSeconds;
  j["budget_exceeded"] = r.budgetExceeded;
  j["piece_area_fraction"] = r.pieceAreaFraction;
  j["piece_breadth_mm"] = r.pieceBreadth;
  j["variants_tried"] = r.variantsTried;
  j["prefer"] = o.preferFewestPieces ? "pieces" : "utilisation";
  j["nest"] = {{"trials", r.nestTrials}, {"kept_trial", r.nestTrial}, {"nfps", r.nfpsComputed},
               {"compaction_moves", r.compactionMoves}, {"threads", o.threads},
               {"nfp_seconds", r.secondsNfp}, {"nfp_cpu_seconds", r.workNfp}, {"jostled", r.nestJostled}, {"searched", r.nestSearched},
               {"cpu_seconds", r.workNest}};
  j["seconds"] = {{"split", r.secondsSplit}, {"nest", r.secondsNest}, {"verify", r.secondsVerify}, {"total", r.secondsTotal}};
  j["cpu_seconds"] = r.workTotal;
  j["work_budget_cpu_s"] = o.workSeconds > 0 ? o.workSeconds : kDefaultWorkShare * o.budgetSeconds;
  j["warnings"] = r.warnings;
  return j.dump(1);
}

}  // namespace weft::fab
