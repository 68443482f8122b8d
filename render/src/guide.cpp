// Weaving guide: step order (planGuide), stable camera choice, step images and guide.pdf.
// See guide.hpp for the rules. Page size A4 portrait (points); lengths printed in mm.
#include "weft/render/guide.hpp"

#include <cairo-pdf.h>
#include <cairo.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "overlay.hpp"
#include "weft/errors.hpp"
#include "weft/render/design_scene.hpp"
#include "weft/render/render_design.hpp"

namespace weft::render {

namespace fs = std::filesystem;

int GuideStep::newCrossings() const {
  return static_cast<int>(std::count_if(crossings.begin(), crossings.end(),
                                        [](const GuideCrossing& c) { return c.withPlaced; }));
}

// ------------------------------------------------------------------------------------------
// Order
// ------------------------------------------------------------------------------------------

GuidePlan planGuide(const Design& design) {
  GuidePlan plan;
  const int nr = static_cast<int>(design.ribbons.size());
  std::map<int, int> ribbonById, crossingById;
  for (int i = 0; i < nr; ++i) ribbonById[design.ribbons[i].id] = i;
  for (size_t c = 0; c < design.crossings.size(); ++c) crossingById[design.crossings[c].id] = int(c);

  // Orientation of "over": normals pointing away from the centre of the crossings?
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& c : design.crossings) centroid += c.position;
  if (!design.crossings.empty()) centroid /= double(design.crossings.size());
  double s = 0;
  for (const auto& c : design.crossings) s += c.normal.dot(c.position - centroid);
  plan.normalsPointOutside = s >= 0;

  auto counts = crossingCounts(design);
  std::vector<int> total(nr, 0);
  for (int i = 0; i < nr; ++i)
    for (int j = 0; j < nr; ++j) total[i] += counts[i][j];

  std::vector<int> order;
  std::vector<char> placed(nr, 0);
  auto place = [&](int r) {
    order.push_back(r);
    placed[r] = 1;
  };
  while (static_cast<int>(order.size()) < nr) {
    int best = -1;
    long bestKey[3] = {0, 0, 0};
    if (!order.empty()) {
      int last = order.back();
      for (int r = 0; r < nr; ++r) {
        if (placed[r]) continue;
        long withPlaced = 0;
        for (int q : order) withPlaced += counts[r][q];
        long key[3] = {withPlaced, counts[r][last], total[r]};
        if (withPlaced > 0 && (best < 0 || std::lexicographical_compare(bestKey, bestKey + 3, key, key + 3))) {
          best = r;
          std::copy(key, key + 3, bestKey);
        }
      }
    }
    if (best >= 0) {
      place(best);
      continue;
    }
    // Start (or restart) with the best pair among the unplaced ribbons.
    int a = -1, b = -1;
    long pairKey[2] = {0, 0};
    for (int i = 0; i < nr; ++i)
      for (int j = i + 1; j < nr; ++j) {
        if (placed[i] || placed[j] || counts[i][j] == 0) continue;
        long key[2] = {counts[i][j], total[i] + total[j]};
        if (a < 0 || std::lexicographical_compare(pairKey, pairKey + 2, key, key + 2)) {
          a = i, b = j;
          std::copy(key, key + 2, pairKey);
        }
      }
    if (a < 0) {  // isolated ribbon
      for (int r = 0; r < nr; ++r)
        if (!placed[r] && (a < 0 || total[r] > total[a])) a = r;
      place(a);
      continue;
    }
    if (total[b] > total[a]) std::swap(a, b);
    place(a);
    place(b);
  }

  std::vector<char> before(nr, 0);
  for (int r : order) {
    GuideStep step;
    step.ribbon = r;
    for (const auto& ref : design.ribbons[r].crossings) {
      auto it = crossingById.find(ref.crossing);
      if (it == crossingById.end()) continue;
      const DesignCrossing& dc = design.crossings[it->second];
      GuideCrossing gc;
      gc.crossing = it->second;
      gc.id = dc.id;
      auto ia = ribbonById.find(dc.ribbonA), ib = ribbonById.find(dc.ribbonB);
      int ra = ia == ribbonById.end() ? -1 : ia->second, rb = ib == ribbonById.end() ? -1 : ib->second;
      gc.other = (ra == r) ? rb : ra;
      if (ra == r && rb == r) gc.other = r;
      gc.over = ref.over;
      gc.outside = ref.over == plan.normalsPointOutside;
      gc.withPlaced = gc.other == r || (gc.other >= 0 && before[gc.other]);
      step.crossings.push_back(gc);
    }
    before[r] = 1;
    plan.steps.push_back(std::move(step));
  }
  return plan;
}

// ------------------------------------------------------------------------------------------
// Images
// ------------------------------------------------------------------------------------------

namespace {

const Eigen::Vector3f kHighlight(0.86f, 0.16f, 0.36f);
const Eigen::Vector3f kPlacedGrey(0.74f, 0.74f, 0.72f);

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

struct CandidateView {
  ViewDirection dir;
  Camera camera;
};

std::vector<CandidateView> candidateViews(const DesignGeometry& g, double aspect) {
  std::vector<CandidateView> out;
  std::vector<Eigen::Vector3d> pts = g.allPoints();
  auto add = [&](double az, double el) {
    CandidateView v;
    v.dir = orbitView(az, el);
    v.camera = fitCameraLeaving(pts, v.dir, aspect, 0.0, 0.19, 1.06);  // legend on top
    out.push_back(v);
  };
  add(30, 25);  // the preferred starting view (index 0)
  for (double el : {-30.0, 15.0, 50.0})
    for (int k = 0; k < 8; ++k) add(k * 45.0, el);
  add(0, 90);
  add(0, -90);
  return out;
}

// Pixels of the new ribbon (ID 2) not hidden by the placed ones (ID 1) in a small flat render.
long visiblePixels(Renderer& renderer, const MeshBuffer& placed, const MeshBuffer& fresh, const Camera& cam) {
  Scene scene;
  scene.ground = false;
  scene.meshes = {placed, fresh};
  RenderSettings s;
  s.width = 160;
  s.height = 120;
  s.flat = true;
  s.shadows = false;
  s.readDepth = false;
  Image img = renderer.render(scene, cam, s);
  long n = 0;
  for (uint32_t p : img.pixels) n += Image::red(p) == 2;
  return n;
}

MeshBuffer recolored(const MeshBuffer& m, const Eigen::Vector4f& c) {
  MeshBuffer out = m;
  std::fill(out.colors.begin(), out.colors.end(), c);
  return out;
}

struct Rect {
  double x0, y0, x1, y1;
  bool overlaps(const Rect& o) const { return x0 < o.x1 && o.x0 < x1 && y0 < o.y1 && o.y0 < y1; }
};

// Legend swatches: 0 = new ribbon, 1 = placed, 2 = over badge, 3 = under badge, 4 = later.
struct LegendLine {
  int swatch;
  std::string text;
};

void drawLegendPanel(cairo_t* cr, double x, double y, double font, const std::vector<LegendLine>& lines,
                     const std::string& headline) {
  cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_BOLD);
  cairo_set_font_size(cr, font * 1.35);
  cairo_text_extents_t e;
  cairo_text_extents(cr, headline.c_str(), &e);
  double w = e.x_advance;
  cairo_set_font_size(cr, font);
  for (const auto& l : lines) {
    cairo_text_extents(cr, l.text.c_str(), &e);
    w = std::max(w, e.x_advance + font * 2.6);
  }
  double h = font * 2.2 + lines.size() * font * 1.6 + font * 0.6;
  overlay::roundedRect(cr, x, y, w + font * 1.6, h, font * 0.5);
  cairo_set_source_rgba(cr, 1, 1, 1, 0.9);
  cairo_fill(cr);
  cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
  cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_BOLD);
  cairo_set_font_size(cr, font * 1.35);
  cairo_move_to(cr, x + font * 0.8, y + font * 1.75);
  cairo_show_text(cr, headline.c_str());
  double ly = y + font * 2.2 + font * 0.8;
  for (size_t i = 0; i < lines.size(); ++i, ly += font * 1.6) {
    double sx = x + font * 1.6, sy = ly;
    const int kind = lines[i].swatch;
    if (kind == 0) {
      overlay::setColor(cr, kHighlight);
      cairo_rectangle(cr, sx - font * 0.7, sy - font * 0.35, font * 1.4, font * 0.7);
      cairo_fill(cr);
    } else if (kind == 1) {
      overlay::setColor(cr, kPlacedGrey * 0.9f);
      cairo_rectangle(cr, sx - font * 0.7, sy - font * 0.35, font * 1.4, font * 0.7);
      cairo_fill(cr);
    } else if (kind == 2) {
      overlay::badge(cr, "O", sx, sy, font * 0.7, {1, 1, 1}, {0, 0, 0}, {0, 0, 0});
    } else if (kind == 3) {
      overlay::badge(cr, "U", sx, sy, font * 0.7, {0.1f, 0.1f, 0.1f}, {1, 1, 1}, {0, 0, 0});
    } else {
      overlay::badge(cr, "#", sx, sy, font * 0.6, {0.93f, 0.93f, 0.93f}, {0.45f, 0.45f, 0.45f},
                     {0.6f, 0.6f, 0.6f});
    }
    cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
    cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
    cairo_set_font_size(cr, font);
    cairo_text_extents(cr, lines[i].text.c_str(), &e);
    cairo_move_to(cr, x + font * 2.8, ly - e.height / 2 - e.y_bearing);
    cairo_show_text(cr, lines[i].text.c_str());
  }
}

// Annotates a step image: crossing badges (ids, over/under), the ribbon label, the legend.
void annotateStep(Image& img, const Camera& cam, const Design& design, const DesignGeometry& g,
                  const GuideStep& step, int stepNumber, int stepCount, bool normalsOutside) {
  overlay::Canvas canvas(img);
  cairo_t* cr = canvas.cr;
  const double font = std::max(12.0, img.height / 55.0);
  const double tol = std::max(2.5 * g.thickness, 0.3 * g.meanWidth);
  const RibbonGeometry& rg = g.ribbons[step.ribbon];
  const std::string& label = design.ribbons[step.ribbon].label;
  std::vector<Rect> taken;

  auto screen = [&](const Eigen::Vector3d& p, Eigen::Vector2d& px) {
    double depth;
    return cam.project(p, img.width, img.height, px, depth);
  };
  // Ribbon screen direction near a world point (nearest centerline vertex).
  auto ribbonDirection = [&](const Eigen::Vector3d& p) {
    size_t best = 0;
    for (size_t k = 0; k < rg.points.size(); ++k)
      if ((rg.points[k] - p).squaredNorm() < (rg.points[best] - p).squaredNorm()) best = k;
    size_t a = best > 0 ? best - 1 : best, b = std::min(best + 1, rg.points.size() - 1);
    Eigen::Vector2d pa, pb;
    screen(rg.points[a], pa);
    screen(rg.points[b], pb);
    Eigen::Vector2d d = pb - pa;
    return d.norm() > 1e-9 ? Eigen::Vector2d(d.normalized()) : Eigen::Vector2d(1, 0);
  };

  // Crossing badges: new crossings first (they matter most), then the later ones.
  int hidden = 0;
  std::set<int> drawn;
  for (int pass = 0; pass < 2; ++pass)
    for (const GuideCrossing& c : step.crossings) {
      if (c.withPlaced != (pass == 0) || drawn.count(c.crossing)) continue;
      const Eigen::Vector3d& p = g.crossings[c.crossing].centre;
      Eigen::Vector2d px;
      if (!overlay::visible(img, cam, p, tol) || !screen(p, px)) {
        if (c.withPlaced) ++hidden;
        continue;
      }
      drawn.insert(c.crossing);
      // the cut parts' letters: O = over (outside), U = under
      std::string text = c.withPlaced ? std::string(c.outside ? "O " : "U ") + std::to_string(c.id)
                                      : std::to_string(c.id);
      double size = c.withPlaced ? font : font * 0.8;
      Eigen::Vector2d dir = ribbonDirection(p), perp(-dir.y(), dir.x());
      cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_BOLD);
      cairo_set_font_size(cr, size);
      cairo_text_extents_t e;
      cairo_text_extents(cr, text.c_str(), &e);
      double bw = std::max(size * 1.45, e.width + size * 0.8), bh = size * 1.45;
      // Off the crossing (so it stays visible), beside the new ribbon; first free spot wins.
      Eigen::Vector2d where = px + perp * (bh * 1.3);
      for (double dist : {1.3, 2.2, 3.2})
        for (double side : {1.0, -1.0})
          for (double along : {0.0, 1.0, -1.0}) {
            Eigen::Vector2d q = px + perp * side * (bh * dist) + dir * along * bw * 0.8;
            Rect r{q.x() - bw / 2, q.y() - bh / 2, q.x() + bw / 2, q.y() + bh / 2};
            bool free = r.x0 > 0 && r.y0 > 0 && r.x1 < img.width && r.y1 < img.height;
            for (const Rect& t : taken) free = free && !r.overlaps(t);
            if (free) {
              where = q;
              goto placed;
            }
          }
    placed:
      taken.push_back({where.x() - bw / 2, where.y() - bh / 2, where.x() + bw / 2, where.y() + bh / 2});
      cairo_set_source_rgba(cr, 0.1, 0.1, 0.1, 0.8);
      cairo_set_line_width(cr, std::max(1.0, size * 0.1));
      cairo_move_to(cr, px.x(), px.y());
      cairo_line_to(cr, where.x(), where.y());
      cairo_stroke(cr);
      cairo_arc(cr, px.x(), px.y(), size * 0.22, 0, 6.2831853);
      cairo_fill(cr);
      if (!c.withPlaced)
        overlay::badge(cr, text, where.x(), where.y(), size, {0.93f, 0.93f, 0.93f}, {0.4f, 0.4f, 0.4f},
                       {0.6f, 0.6f, 0.6f});
      else if (c.outside)
        overlay::badge(cr, text, where.x(), where.y(), size, {1, 1, 1}, {0, 0, 0}, {0, 0, 0});
      else
        overlay::badge(cr, text, where.x(), where.y(), size, {0.1f, 0.1f, 0.1f}, {1, 1, 1}, {0, 0, 0});
    }

  // Ribbon label: a visible centerline point far from the badges, near the middle of the frame.
  double bestScore = -1;
  Eigen::Vector2d labelAt(img.width / 2.0, img.height / 2.0), anchor = labelAt;
  for (size_t k = 0; k < rg.points.size(); ++k) {
    if (!overlay::visible(img, cam, rg.points[k], tol)) continue;
    Eigen::Vector2d px;
    if (!screen(rg.points[k], px)) continue;
    Eigen::Vector2d perp = ribbonDirection(rg.points[k]);
    perp = Eigen::Vector2d(-perp.y(), perp.x());
    for (double side : {1.0, -1.0}) {
      Eigen::Vector2d q = px + side * perp * font * 3.2;
      double bw = font * 1.6 * (label.size() + 1), bh = font * 2.2;
      Rect r{q.x() - bw / 2, q.y() - bh / 2, q.x() + bw / 2, q.y() + bh / 2};
      if (r.x0 < 0 || r.y0 < 0 || r.x1 > img.width || r.y1 > img.height) continue;
      double clearance = 1e9;
      for (const Rect& t : taken) {
        double dx = std::max({0.0, t.x0 - r.x1, r.x0 - t.x1}), dy = std::max({0.0, t.y0 - r.y1, r.y0 - t.y1});
        clearance = std::min(clearance, std::hypot(dx, dy));
      }
      double centrality = 1 - (q - Eigen::Vector2d(img.width / 2.0, img.height / 2.0)).norm() / img.width;
      double score = std::min(clearance, font * 6) + centrality * font * 2;
      if (score > bestScore) bestScore = score, labelAt = q, anchor = px;
    }
  }
  if (bestScore >= 0) {
    cairo_set_source_rgb(cr, kHighlight.x() * 0.6, kHighlight.y() * 0.6, kHighlight.z() * 0.6);
    cairo_set_line_width(cr, std::max(2.0, font * 0.15));
    cairo_move_to(cr, anchor.x(), anchor.y());
    cairo_line_to(cr, labelAt.x(), labelAt.y());
    cairo_stroke(cr);
    overlay::badge(cr, label, labelAt.x(), labelAt.y(), font * 1.5, kHighlight, {1, 1, 1},
                   kHighlight * 0.6f);
  }
  // Start of the ribbon (crossings are listed from there).
  if (!rg.points.empty() && overlay::visible(img, cam, rg.points.front(), tol)) {
    Eigen::Vector2d px;
    if (screen(rg.points.front(), px)) {
      overlay::badge(cr, "start", px.x(), px.y(), font * 0.75, kHighlight * 0.6f, {1, 1, 1}, {1, 1, 1});
    }
  }

  (void)normalsOutside;
  std::string head = "Step " + std::to_string(stepNumber) + " of " + std::to_string(stepCount) +
                     ": add " + label;
  std::vector<LegendLine> lines;
  if (stepNumber == 1) {
    lines = {{0, label + ": the first ribbon"}, {4, "its crossings (numbers as on the cut parts)"}};
  } else {
    lines = {{0, label + ": the ribbon to add now"},
             {1, "already woven"},
             {2, label + " goes OVER here (on the outside)"},
             {3, label + " goes UNDER here (on the inside)"},
             {4, "crossing with a later ribbon (numbers as on the parts)"}};
  }
  drawLegendPanel(cr, font * 0.6, font * 0.6, font * 0.8, lines, head);
  if (hidden > 0) {
    std::string t = std::to_string(hidden) + " new crossing" + (hidden == 1 ? " is" : "s are") +
                    " on the far side (see the list)";
    cairo_set_source_rgb(cr, 0.15, 0.15, 0.15);
    cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
    cairo_set_font_size(cr, font);
    cairo_move_to(cr, font, img.height - font);
    cairo_show_text(cr, t.c_str());
  }
}

// ------------------------------------------------------------------------------------------
// fab_report.json
// ------------------------------------------------------------------------------------------

struct FabInfo {
  bool found = false;
  std::string path;
  std::map<int, std::vector<std::string>> piecesByRibbon;  // ribbon id -> lines
  std::map<int, std::vector<std::string>> joinsByRibbon;
};

FabInfo readFabReport(const std::string& designPath, const std::string& fabDir) {
  FabInfo info;
  std::vector<fs::path> candidates;
  if (!fabDir.empty()) candidates.push_back(fs::path(fabDir) / "fab_report.json");
  else if (!designPath.empty()) {
    fs::path dir = fs::path(designPath).parent_path();
    if (dir.empty()) dir = ".";
    candidates.push_back(dir / "fab_report.json");
    candidates.push_back(dir / "fab" / "fab_report.json");
  }
  for (const auto& c : candidates) {
    std::error_code ec;
    if (!fs::is_regular_file(c, ec)) continue;
    std::ifstream in(c);
    nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
    if (j.is_discarded() || !j.is_object()) {
      if (!fabDir.empty()) throw InputError(c.string(), 0, "not a valid fab_report.json");
      continue;
    }
    info.found = true;
    info.path = c.string();
    try {
    if (j.contains("pieces") && j["pieces"].is_array())
      for (const auto& p : j["pieces"]) {
        if (!p.is_object() || !p.contains("ribbon") || !p["ribbon"].is_number_integer()) continue;
        int rid = p["ribbon"].get<int>();
        std::string line = p.value("label", std::string("R?"));
        int part = p.value("part", 1), parts = p.value("parts", 1);
        if (parts > 1) line += " part " + std::to_string(part) + "/" + std::to_string(parts);
        if (p.contains("length_mm") && p["length_mm"].is_number())
          line += ", " + fmt("%.0f mm", p["length_mm"].get<double>());
        if (p.contains("sheet") && p["sheet"].is_number_integer())
          line += ", sheet " + std::to_string(p["sheet"].get<int>());
        info.piecesByRibbon[rid].push_back(line);
      }
    if (j.contains("splits") && j["splits"].is_array())
      for (const auto& s : j["splits"]) {
        if (!s.is_object() || !s.contains("ribbon") || !s["ribbon"].is_number_integer()) continue;
        std::string line = "join " + s.value("join", std::string("?"));
        if (s.contains("arclength_mm") && s["arclength_mm"].is_number())
          line += fmt(" at %.0f mm", s["arclength_mm"].get<double>());
        info.joinsByRibbon[s["ribbon"].get<int>()].push_back(line);
      }
    } catch (const nlohmann::json::exception&) {  // e.g. a "label" that is not a string
      throw InputError(c.string(), 0, "not a valid fab_report.json (a field has the wrong type)");
    }
    break;
  }
  if (!fabDir.empty() && !info.found)
    throw InputError((fs::path(fabDir) / "fab_report.json").string(), 0, "no such file (run weft fab first)");
  return info;
}

// ------------------------------------------------------------------------------------------
// PDF
// ------------------------------------------------------------------------------------------

constexpr double kPageW = 595.28, kPageH = 841.89, kMargin = 40;

void setFont(cairo_t* cr, double size, bool bold) {
  cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL,
                         bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, size);
}

// Word-wrapped paragraph; returns the y below it.
double paragraph(cairo_t* cr, const std::string& text, double x, double y, double maxW, double size,
                 bool bold = false) {
  setFont(cr, size, bold);
  std::string line, word;
  auto flush = [&]() {
    cairo_move_to(cr, x, y + size);
    cairo_show_text(cr, line.c_str());
    y += size * 1.35;
    line.clear();
  };
  for (size_t i = 0; i <= text.size(); ++i) {
    if (i == text.size() || text[i] == ' ') {
      std::string trial = line.empty() ? word : line + " " + word;
      cairo_text_extents_t e;
      cairo_text_extents(cr, trial.c_str(), &e);
      if (e.x_advance > maxW && !line.empty()) {
        flush();
        line = word;
      } else {
        line = trial;
      }
      word.clear();
    } else {
      word += text[i];
    }
  }
  if (!line.empty()) flush();
  return y;
}

// Draws an image scaled to width w at (x, y); returns its height on the page.
double placeImage(cairo_t* cr, const Image& img, double x, double y, double w) {
  cairo_surface_t* s = cairo_image_surface_create_for_data(
      reinterpret_cast<unsigned char*>(const_cast<uint32_t*>(img.pixels.data())), CAIRO_FORMAT_ARGB32,
      img.width, img.height, img.width * 4);
  double scale = w / img.width;
  cairo_save(cr);
  cairo_translate(cr, x, y);
  cairo_scale(cr, scale, scale);
  cairo_set_source_surface(cr, s, 0, 0);
  cairo_paint(cr);
  cairo_restore(cr);
  cairo_surface_destroy(s);
  cairo_rectangle(cr, x, y, w, img.height * scale);
  cairo_set_source_rgb(cr, 0.6, 0.6, 0.6);
  cairo_set_line_width(cr, 0.5);
  cairo_stroke(cr);
  return img.height * scale;
}

double ribbonLengthMm(const Design& d, int r) {
  const DesignRibbon& rb = d.ribbons[r];
  double len = 0;
  for (double l : rb.restLengths) len += l;
  if (len <= 0)
    for (size_t k = 0; k + 1 < rb.points.size() + (rb.closed ? 1 : 0); ++k)
      len += (rb.points[(k + 1) % rb.points.size()] - rb.points[k]).norm();
  return len * (d.mmPerUnit > 0 ? d.mmPerUnit : 1);
}

}  // namespace

// ------------------------------------------------------------------------------------------
// writeGuide
// ------------------------------------------------------------------------------------------

GuideResult writeGuide(Renderer& renderer, const Design& design, const GuideOptions& options) {
  auto t0 = std::chrono::steady_clock::now();
  GuideResult result;
  std::error_code ec;
  fs::create_directories(options.outDir, ec);
  if (!fs::is_directory(options.outDir, ec))
    throw InputError(options.outDir, 0, "cannot create the output folder");
  if (design.ribbons.empty()) throw InputError(options.designPath, 0, "the design has no ribbons");
  FabInfo fab = readFabReport(options.designPath, options.fabDir);
  result.fabReportFound = fab.found;

  result.plan = planGuide(design);
  const GuidePlan& plan = result.plan;
  DesignGeometry geom = buildDesignGeometry(design);
  const int nr = static_cast<int>(design.ribbons.size());
  const double aspect = double(options.width) / options.height;
  std::vector<Eigen::Vector3f> palette = ribbonPalette(design);

  std::vector<MeshBuffer> meshes(nr);
  for (int r = 0; r < nr; ++r)
    meshes[r] = ribbonMesh(geom, r, [](int, int, const Eigen::Vector3d&) { return Eigen::Vector4f(1, 1, 1, 1); });

  std::vector<CandidateView> views = candidateViews(geom, aspect);
  int current = 0;
  MeshBuffer placedIds, placedGrey;
  std::vector<Image> stepImages;
  for (size_t s = 0; s < plan.steps.size(); ++s) {
    const GuideStep& step = plan.steps[s];
    MeshBuffer freshId = recolored(meshes[step.ribbon], Eigen::Vector4f(2 / 255.0f, 0, 0, 1));
    // Keep the camera unless the new ribbon is poorly seen from it.
    std::vector<long> score(views.size());
    long best = 0;
    for (size_t v = 0; v < views.size(); ++v) {
      score[v] = visiblePixels(renderer, placedIds, freshId, views[v].camera);
      best = std::max(best, score[v]);
    }
    if (score[current] < 0.6 * best) {
      int pick = current;
      double closest = -2;
      for (size_t v = 0; v < views.size(); ++v) {
        if (score[v] < 0.85 * best) continue;
        double c = views[v].dir.towardEye.dot(views[current].dir.towardEye);
        if (c > closest) closest = c, pick = int(v);
      }
      if (pick != current && s > 0) ++result.cameraChanges;
      current = pick;
    }
    const Camera& cam = views[current].camera;
    Scene scene;
    if (!placedGrey.positions.empty()) scene.meshes.push_back(placedGrey);
    scene.meshes.push_back(recolored(meshes[step.ribbon], Eigen::Vector4f(kHighlight.x(), kHighlight.y(), kHighlight.z(), 1)));
    RenderSettings rs;
    rs.width = options.width;
    rs.height = options.height;
    Image img = renderer.render(scene, cam, rs);
    annotateStep(img, cam, design, geom, step, int(s) + 1, int(plan.steps.size()), plan.normalsPointOutside);
    char name[32];
    std::snprintf(name, sizeof name, "step-%03d.png", int(s) + 1);
    std::string path = (fs::path(options.outDir) / name).string();
    writePng(img, path);
    result.images.push_back(path);
    stepImages.push_back(std::move(img));
    placedIds.append(recolored(meshes[step.ribbon], Eigen::Vector4f(1 / 255.0f, 0, 0, 1)));
    placedGrey.append(recolored(meshes[step.ribbon], Eigen::Vector4f(kPlacedGrey.x(), kPlacedGrey.y(), kPlacedGrey.z(), 1)));
  }

  // Cover image: the finished model in ribbon colours with labels.
  DesignRenderOptions cover;
  cover.width = options.width;
  cover.height = options.height;
  cover.view = views[0].dir;
  cover.ribbonLabels = true;
  cover.legend = false;
  Image coverImg = renderDesign(renderer, design, cover);
  writePng(coverImg, (fs::path(options.outDir) / "cover.png").string());

  // guide.pdf
  std::string title = options.title;
  if (title.empty()) {
    fs::path p = fs::absolute(options.designPath.empty() ? fs::path("design") : fs::path(options.designPath));
    title = p.parent_path().filename().string();
    if (title.empty()) title = p.stem().string();
  }
  fs::path pdfPath = fs::path(options.outDir) / "guide.pdf";
  std::string tmp = pdfPath.string() + ".tmp-" + std::to_string(::getpid());
  cairo_surface_t* pdf = cairo_pdf_surface_create(tmp.c_str(), kPageW, kPageH);
  cairo_t* cr = cairo_create(pdf);
  const double contentW = kPageW - 2 * kMargin;
  const double mm = design.mmPerUnit > 0 ? design.mmPerUnit : 1;
  auto counts = crossingCounts(design);

  // Cover page.
  {
    cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
    double y = paragraph(cr, "Weaving guide: " + title, kMargin, kMargin, contentW, 20, true);
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
    for (const auto& r : geom.ribbons)
      for (const auto& p : r.points) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
    Eigen::Vector3d ext = (hi - lo) * mm;
    std::string stats = std::to_string(nr) + " ribbons, " + std::to_string(design.crossings.size()) +
                        " crossings; about " + fmt("%.0f", ext.x()) + " x " + fmt("%.0f", ext.y()) + " x " +
                        fmt("%.0f mm", ext.z()) + "; ribbon width " + fmt("%.1f mm", geom.meanWidth * mm) +
                        ", thickness " + fmt("%.2f mm", geom.thickness * mm) + ".";
    y = paragraph(cr, stats, kMargin, y + 4, contentW, 10);
    double imgH = std::min(contentW / aspect, 300.0);
    y += 6 + placeImage(cr, coverImg, kMargin + (contentW - imgH * aspect) / 2, y + 6, imgH * aspect);
    cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
    y = paragraph(cr,
                  "How to use this guide: one page per step. Each step adds one ribbon (highlighted) to "
                  "the ribbons already woven (grey). Crossing numbers are the numbers marked on the cut "
                  "parts. O = the new ribbon goes over (on the outside of the model), U = under "
                  "(on the inside): the same letters as beside the crossing holes on the parts. Pin or clip "
                  "each new crossing, then go on.",
                  kMargin, y + 10, contentW, 9);
    // Parts list, in as many columns as needed to fit the rest of the page.
    cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
    y = paragraph(cr, fab.found ? "Parts (cut pieces from " + fs::path(fab.path).filename().string() + ")"
                                : "Parts (for the cut pieces, see weft fab)",
                  kMargin, y + 6, contentW, 12, true);
    std::vector<std::string> rows;
    for (int r = 0; r < nr; ++r) {
      int ncross = static_cast<int>(design.ribbons[r].crossings.size());
      std::string row = design.ribbons[r].label + ": " + fmt("%.0f mm", ribbonLengthMm(design, r)) + ", " +
                        std::to_string(ncross) + " crossings" + (design.ribbons[r].closed ? ", closed loop" : "");
      auto it = fab.piecesByRibbon.find(design.ribbons[r].id);
      if (it != fab.piecesByRibbon.end())
        row += ", " + std::to_string(it->second.size()) + (it->second.size() == 1 ? " piece" : " pieces");
      rows.push_back(row);
    }
    double avail = kPageH - kMargin - y;
    double size = 9;
    int columns = 1, perColumn = 1;
    for (; size >= 4; size -= 0.5) {
      perColumn = std::max(1, static_cast<int>(avail / (size * 1.35)));
      columns = (nr + perColumn - 1) / perColumn;
      setFont(cr, size, false);
      double widest = 0;
      for (const auto& row : rows) {
        cairo_text_extents_t e;
        cairo_text_extents(cr, row.c_str(), &e);
        widest = std::max(widest, e.x_advance);
      }
      if (columns * (widest + 12) <= contentW) break;
    }
    setFont(cr, size, false);
    double colW = contentW / std::max(columns, 1);
    for (int i = 0; i < nr; ++i) {
      int col = i / perColumn, row = i % perColumn;
      cairo_move_to(cr, kMargin + col * colW, y + row * size * 1.35 + size);
      cairo_show_text(cr, rows[i].c_str());
    }
    cairo_show_page(cr);
    ++result.pdfPages;
  }

  // One page per step.
  std::vector<char> placedBefore(nr, 0);
  for (size_t s = 0; s < plan.steps.size(); ++s) {
    const GuideStep& step = plan.steps[s];
    const DesignRibbon& rb = design.ribbons[step.ribbon];
    cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
    std::string head = "Step " + std::to_string(s + 1) + " of " + std::to_string(plan.steps.size()) +
                       ": add ribbon " + rb.label;
    double y = paragraph(cr, head, kMargin, kMargin, contentW, 18, true);
    int withPlaced = step.newCrossings();
    std::vector<std::string> woven;
    for (int q = 0; q < nr; ++q)
      if (placedBefore[q] && counts[step.ribbon][q] > 0) woven.push_back(design.ribbons[q].label);
    std::string sub = fmt("%.0f mm long", ribbonLengthMm(design, step.ribbon)) + ", " +
                      std::to_string(step.crossings.size()) + " crossings; " +
                      (s == 0 ? std::string("the first ribbon: lay it out, nothing to cross yet.")
                              : std::to_string(withPlaced) + " of them with the ribbons already woven" +
                                    (woven.empty() ? std::string(".") : " (" + [&] {
                                      std::string t;
                                      for (size_t i = 0; i < woven.size(); ++i) t += (i ? ", " : "") + woven[i];
                                      return t;
                                    }() + ")."));
    y = paragraph(cr, sub, kMargin, y + 2, contentW, 10);
    double imgW = std::min(contentW, 400.0 * aspect);
    y += 6 + placeImage(cr, stepImages[s], kMargin + (contentW - imgW) / 2, y + 6, imgW);
    // Crossing sequence.
    cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
    y = paragraph(cr, "Crossings along " + rb.label + " from its start:", kMargin, y + 12, contentW, 11, true);
    std::vector<std::string> items;
    for (const GuideCrossing& c : step.crossings) {
      std::string other = c.other >= 0 ? design.ribbons[c.other].label : "?";
      if (c.withPlaced)
        items.push_back(std::to_string(c.id) + (c.outside ? " O over " : " U under ") +
                        (c.other == step.ribbon ? "itself" : other));
      else
        items.push_back(std::to_string(c.id) + "  (" + other + ", later: " + (c.outside ? "over" : "under") + ")");
    }
    if (items.empty()) items.push_back("none");
    const double itemSize = items.size() > 60 ? 7 : 8.5;
    const int cols = 4;
    const double colW = contentW / cols;
    setFont(cr, itemSize, false);
    int perCol = static_cast<int>((items.size() + cols - 1) / cols);
    for (size_t i = 0; i < items.size(); ++i) {
      int col = int(i) / perCol, row = int(i) % perCol;
      bool isNew = step.crossings.size() > i && step.crossings[i].withPlaced;
      setFont(cr, itemSize, isNew);
      cairo_set_source_rgb(cr, isNew ? 0.05 : 0.4, isNew ? 0.05 : 0.4, isNew ? 0.05 : 0.4);
      cairo_move_to(cr, kMargin + col * colW, y + row * itemSize * 1.4 + itemSize);
      cairo_show_text(cr, items[i].c_str());
    }
    y += perCol * itemSize * 1.4 + 10;
    // Cut pieces.
    cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
    std::string pieces;
    auto it = fab.piecesByRibbon.find(rb.id);
    if (it != fab.piecesByRibbon.end()) {
      for (size_t i = 0; i < it->second.size(); ++i) pieces += (i ? "; " : "") + it->second[i];
      auto jt = fab.joinsByRibbon.find(rb.id);
      if (jt != fab.joinsByRibbon.end())
        for (const auto& j : jt->second) pieces += "; " + j + " (overlap and glue the tab)";
    } else {
      pieces = fab.found ? "not listed in the fab report" : "see weft fab (no fab_report.json found)";
    }
    y = paragraph(cr, "Cut pieces: " + pieces, kMargin, y, contentW, 10);
    if (s > 0)
      paragraph(cr,
                "Weave " + rb.label + " in order from its start: at each O it goes over (outside), at "
                "each U under (inside), as the letters beside the holes on the parts say.",
                kMargin, y + 4, contentW, 9);
    cairo_show_page(cr);
    ++result.pdfPages;
    placedBefore[step.ribbon] = 1;
  }
  cairo_destroy(cr);
  cairo_surface_finish(pdf);
  cairo_status_t status = cairo_surface_status(pdf);
  cairo_surface_destroy(pdf);
  if (status != CAIRO_STATUS_SUCCESS) {
    std::remove(tmp.c_str());
    throw InputError(pdfPath.string(), 0, std::string("cannot write PDF: ") + cairo_status_to_string(status));
  }
  fs::rename(tmp, pdfPath, ec);
  if (ec) throw InputError(pdfPath.string(), 0, "cannot write PDF: " + ec.message());
  result.pdf = pdfPath.string();
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

}  // namespace weft::render
