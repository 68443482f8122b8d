// Cut plans and paper templates with cairo, at 1:1 in millimetres.
//
// Sheets: sheet-NN.svg (SVG document unit mm: width="1000mm", viewBox in mm) and cutplan.pdf (one
// page per sheet, points = mm * 72/25.4). Cut lines pure red #ff0000, 0.0254 mm, unfilled;
// scored marks blue #0000ff hairlines; engraved marks black fills. Sheet coordinates are y-up
// (the planar rest shape as seen from the ribbon normal d2); they are flipped to cairo's y-down
// when drawn, so pieces are not mirrored and the printed face is the +d2 face.
// Templates: templates-<paper>.pdf, the sheets tiled over A4/letter pages with an overlap, page
// labels, alignment crosses shared by neighbouring pages, and a 5 cm test square.
#include <cairo-pdf.h>
#include <cairo-svg.h>
#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "fab_internal.hpp"
#include "output_internal.hpp"
#include "weft/fab/stroke_font.hpp"
#include "weft/errors.hpp"

namespace weft::fab {

namespace {

constexpr double kPtPerMm = 72.0 / 25.4;
constexpr double kHairline = 0.0254;

enum class Medium { Laser, Paper };

struct Painter {
  cairo_t* cr;
  double sheetH;  // for the y flip
  Medium medium;
  Vec2 toC(const Vec2& p) const { return {p.x, sheetH - p.y}; }

  void strokeStyle(MarkKind k) {
    if (medium == Medium::Laser) {
      cairo_set_line_width(cr, kHairline);
      cairo_set_dash(cr, nullptr, 0, 0);
      if (k == MarkKind::Cut) cairo_set_source_rgb(cr, 1, 0, 0);
      else if (k == MarkKind::Score) cairo_set_source_rgb(cr, 0, 0, 1);
      else cairo_set_source_rgb(cr, 0, 0, 0);
    } else {
      if (k == MarkKind::Cut) {
        cairo_set_line_width(cr, 0.3);
        cairo_set_dash(cr, nullptr, 0, 0);
        cairo_set_source_rgb(cr, 0, 0, 0);
      } else {
        const double dash[2] = {1.5, 1.0};
        cairo_set_line_width(cr, 0.2);
        cairo_set_dash(cr, dash, 2, 0);
        cairo_set_source_rgb(cr, 0, 0, 0.8);
      }
    }
  }
  void polyline(const std::vector<Vec2>& pts, bool closed, MarkKind k, bool filled = false) {
    if (pts.size() < 2) return;
    cairo_new_path(cr);
    Vec2 p = toC(pts[0]);
    cairo_move_to(cr, p.x, p.y);
    for (size_t i = 1; i < pts.size(); ++i) {
      p = toC(pts[i]);
      cairo_line_to(cr, p.x, p.y);
    }
    if (closed) cairo_close_path(cr);
    if (filled && closed) {  // engraved area (over/under symbols)
      if (medium == Medium::Laser) cairo_set_source_rgb(cr, 0, 0, 0);
      else cairo_set_source_rgb(cr, 0.3, 0.3, 0.3);
      cairo_fill(cr);
      return;
    }
    strokeStyle(k);
    cairo_stroke(cr);
  }
  void circle(const Vec2& c, double r, MarkKind k, bool filled) {
    Vec2 p = toC(c);
    cairo_new_path(cr);
    cairo_arc(cr, p.x, p.y, r, 0, 2 * M_PI);
    cairo_close_path(cr);
    if (filled) {
      if (medium == Medium::Laser) cairo_set_source_rgb(cr, 0, 0, 0);
      else cairo_set_source_rgb(cr, 0.3, 0.3, 0.3);
      cairo_fill(cr);
    } else {
      strokeStyle(k);
      cairo_stroke(cr);
    }
  }
  // Text centred at c (sheet frame), baseline along `angle`, kept upright for reading: adds the
  // glyph outlines to the current path.
  void textPath(const std::string& s, const Vec2& c, double angle, double size) {
    double a = -angle;  // y flip
    while (a > M_PI) a -= 2 * M_PI;
    while (a < -M_PI) a += 2 * M_PI;
    if (a > M_PI / 2 || a < -M_PI / 2) a += M_PI;
    Vec2 p = toC(c);
    cairo_save(cr);
    cairo_translate(cr, p.x, p.y);
    cairo_rotate(cr, a);
    cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
    cairo_set_font_size(cr, size);
    cairo_text_extents_t e;
    cairo_text_extents(cr, s.c_str(), &e);
    cairo_move_to(cr, -0.5 * e.width - e.x_bearing, -0.5 * e.height - e.y_bearing);
    cairo_text_path(cr, s.c_str());
    cairo_restore(cr);
  }

  // Text along the centreline: one glyph per cell (sheet-frame centres and baseline angles),
  // read left to right: if the baseline runs leftward on the page, the characters go into the
  // cells in reverse order, turned over. Adds the glyph outlines to the current path.
  void curvedTextPath(const std::string& s, const std::vector<Vec2>& centers, const std::vector<double>& angles,
                      double size) {
    if (s.empty() || centers.size() != s.size() || angles.size() != s.size()) return;
    Vec2 a0 = toC(centers.front()), a1 = toC(centers.back());
    double mean = 0;
    for (double a : angles) mean += std::cos(a);  // page x component of the baseline
    const bool flip = s.size() > 1 ? (a1.x < a0.x) : (mean < 0);
    cairo_save(cr);
    cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
    cairo_set_font_size(cr, size);
    cairo_text_extents_t all;
    cairo_text_extents(cr, s.c_str(), &all);
    for (size_t k = 0; k < s.size(); ++k) {
      const size_t cell = flip ? s.size() - 1 - k : k;
      const char ch[2] = {s[k], 0};
      if (ch[0] == ' ') continue;
      cairo_text_extents_t e;
      cairo_text_extents(cr, ch, &e);
      Vec2 c = toC(centers[cell]);
      cairo_save(cr);
      cairo_translate(cr, c.x, c.y);
      cairo_rotate(cr, -angles[cell] + (flip ? M_PI : 0.0));  // y flip
      cairo_move_to(cr, -0.5 * e.width - e.x_bearing, -0.5 * all.height - all.y_bearing);
      cairo_text_path(cr, ch);
      cairo_restore(cr);
    }
    cairo_restore(cr);
  }

  // Ink boxes of the glyphs markTextPath draws (page frame of cairo, y down), one quad each.
  std::vector<Polygon> markGlyphBoxes(const Mark& m, const Rigid2& place) {
    std::vector<Polygon> out;
    cairo_save(cr);
    cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
    cairo_set_font_size(cr, m.height);
    auto quad = [&](double x0, double y0, double w, double h) {
      Polygon q;
      for (Vec2 v : {Vec2(x0, y0), Vec2(x0 + w, y0), Vec2(x0 + w, y0 + h), Vec2(x0, y0 + h)}) {
        double x = v.x, y = v.y;
        cairo_user_to_device(cr, &x, &y);
        q.push_back({x, y});
      }
      out.push_back(q);
    };
    cairo_text_extents_t all;
    cairo_text_extents(cr, m.text.c_str(), &all);
    const size_t n = m.text.size();
    if (!m.glyphCenters.empty() && m.glyphCenters.size() == n && m.glyphAngles.size() == n) {
      std::vector<Vec2> cs;
      std::vector<double> as;
      for (size_t k = 0; k < n; ++k) {
        cs.push_back(place.apply(m.glyphCenters[k]));
        as.push_back(place.applyAngle(m.glyphAngles[k]));
      }
      Vec2 a0 = toC(cs.front()), a1 = toC(cs.back());
      double mean = 0;
      for (double a : as) mean += std::cos(a);
      const bool flip = n > 1 ? (a1.x < a0.x) : (mean < 0);
      for (size_t k = 0; k < n; ++k) {
        const size_t cell = flip ? n - 1 - k : k;
        const char ch[2] = {m.text[k], 0};
        if (ch[0] == ' ') continue;
        cairo_text_extents_t e;
        cairo_text_extents(cr, ch, &e);
        Vec2 c = toC(cs[cell]);
        cairo_save(cr);
        cairo_translate(cr, c.x, c.y);
        cairo_rotate(cr, -as[cell] + (flip ? M_PI : 0.0));
        // the glyph's origin is where curvedTextPath moves to; its ink box follows its bearings
        const double ox = -0.5 * e.width - e.x_bearing, oy = -0.5 * all.height - all.y_bearing;
        quad(ox + e.x_bearing, oy + e.y_bearing, e.width, e.height);
        cairo_restore(cr);
      }
    } else {
      double a = -place.applyAngle(m.angle);
      while (a > M_PI) a -= 2 * M_PI;
      while (a < -M_PI) a += 2 * M_PI;
      if (a > M_PI / 2 || a < -M_PI / 2) a += M_PI;
      Vec2 p = toC(place.apply(m.center));
      cairo_translate(cr, p.x, p.y);
      cairo_rotate(cr, a);
      quad(-0.5 * all.width, -0.5 * all.height, all.width, all.height);
    }
    cairo_restore(cr);
    return out;
  }

  // The glyph outlines of a text mark of a placed piece added to the current path.
  void markTextPath(const Mark& m, const Rigid2& place) {
    if (!m.glyphCenters.empty()) {
      std::vector<Vec2> cs;
      std::vector<double> as;
      for (size_t k = 0; k < m.glyphCenters.size(); ++k) {
        cs.push_back(place.apply(m.glyphCenters[k]));
        as.push_back(place.applyAngle(m.glyphAngles[k]));
      }
      curvedTextPath(m.text, cs, as, m.height);
    } else {
      textPath(m.text, place.apply(m.center), place.applyAngle(m.angle), m.height);
    }
  }

  void fillText() {
    if (medium == Medium::Laser) cairo_set_source_rgb(cr, 0, 0, 0);
    else cairo_set_source_rgb(cr, 0.25, 0.25, 0.25);
    cairo_fill(cr);
  }
  void text(const std::string& s, const Vec2& c, double angle, double size) {
    cairo_new_path(cr);
    textPath(s, c, angle, size);
    fillText();
  }
  // Single-stroke text (sheet-frame polylines), stroked as engraving lines.
  void strokes(const std::vector<Polyline>& lines) {
    cairo_new_path(cr);
    for (const Polyline& l : lines) {
      if (l.empty()) continue;
      Vec2 p = toC(l[0]);
      cairo_move_to(cr, p.x, p.y);
      for (size_t i = 1; i < l.size(); ++i) {
        p = toC(l[i]);
        cairo_line_to(cr, p.x, p.y);
      }
    }
    cairo_set_dash(cr, nullptr, 0, 0);
    cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
    if (medium == Medium::Laser) {
      cairo_set_line_width(cr, kHairline);
      cairo_set_source_rgb(cr, 0, 0, 0);
    } else {
      cairo_set_line_width(cr, 0.2);
      cairo_set_source_rgb(cr, 0.25, 0.25, 0.25);
    }
    cairo_stroke(cr);
    cairo_set_line_cap(cr, CAIRO_LINE_CAP_BUTT);
  }
  bool strokeLabels = false;
};

void drawPiece(Painter& P, const Piece& p) {
  // Engraved first, then scored, then cut (inner cuts before outer ones, as cutters expect).
  for (int pass = 0; pass < 3; ++pass)
    for (const Mark& m : p.marks) {
      MarkKind want = pass == 0 ? MarkKind::Engrave : pass == 1 ? MarkKind::Score : MarkKind::Cut;
      if (m.kind != want) continue;
      if (m.shape == Mark::Shape::Text) {
        if (P.strokeLabels) {
          P.strokes(textMarkStrokes(m, p.place));
        } else {
          cairo_new_path(P.cr);
          P.markTextPath(m, p.place);
          P.fillText();
        }
      } else if (m.shape == Mark::Shape::Circle) {
        P.circle(p.place.apply(m.center), m.radius, m.kind, m.filled);
      } else {
        std::vector<Vec2> pts;
        for (const Vec2& v : m.points) pts.push_back(p.place.apply(v));
        P.polyline(pts, m.closed, m.kind, m.filled);
      }
    }
  P.polyline(p.placedOutline, true, MarkKind::Cut);
}

void drawDrawing(Painter& P, const detail::Drawing& d) {
  for (const Piece* p : d.pieces) drawPiece(P, *p);
  if (d.title.empty()) return;
  if (P.strokeLabels) P.strokes(centredTextStrokes(d.title, d.titleCenter, 0, d.titleSize));
  else P.text(d.title, d.titleCenter, 0, d.titleSize);
}

void checkSurface(cairo_surface_t* s, const std::filesystem::path& f) {
  if (cairo_surface_status(s) != CAIRO_STATUS_SUCCESS)
    throw InputError(f.string(), 0, std::string("cannot write: ") + cairo_status_to_string(cairo_surface_status(s)));
}

// All of one writeFabOutputs call's files are staged: each is written to a temporary, and only
// when every one succeeded are they renamed into place (a full disk leaves the previous outputs
// as they were, and no temporaries).
struct Staging {
  std::vector<std::filesystem::path> temporaries;
  std::vector<std::pair<std::filesystem::path, std::filesystem::path>> ready;  // tmp -> final
  ~Staging() {
    std::error_code ec;
    for (const auto& t : temporaries) std::filesystem::remove(t, ec);
  }
};
thread_local Staging* t_staging = nullptr;

// A cairo context that only builds paths (for the glyph outlines of the SVG writer): unhinted
// metrics, as on the SVG and PDF surfaces.
struct Scratch {
  cairo_surface_t* surf = cairo_recording_surface_create(CAIRO_CONTENT_COLOR_ALPHA, nullptr);
  cairo_t* cr = cairo_create(surf);
  Scratch() {
    cairo_font_options_t* fo = cairo_font_options_create();
    cairo_font_options_set_hint_metrics(fo, CAIRO_HINT_METRICS_OFF);
    cairo_font_options_set_hint_style(fo, CAIRO_HINT_STYLE_NONE);
    cairo_set_font_options(cr, fo);
    cairo_font_options_destroy(fo);
  }
  ~Scratch() {
    cairo_destroy(cr);
    cairo_surface_destroy(surf);
  }
  // The current path as SVG path data (y already flipped by the painter), then cleared.
  std::string takePath() {
    cairo_path_t* path = cairo_copy_path(cr);
    std::string d;
    char buf[160];
    for (int i = 0; i < path->num_data; i += path->data[i].header.length) {
      const cairo_path_data_t* e = &path->data[i];
      switch (e->header.type) {
        case CAIRO_PATH_MOVE_TO:
          std::snprintf(buf, sizeof buf, "M%.4f %.4f", e[1].point.x, e[1].point.y);
          break;
        case CAIRO_PATH_LINE_TO:
          std::snprintf(buf, sizeof buf, "L%.4f %.4f", e[1].point.x, e[1].point.y);
          break;
        case CAIRO_PATH_CURVE_TO:
          std::snprintf(buf, sizeof buf, "C%.4f %.4f %.4f %.4f %.4f %.4f", e[1].point.x, e[1].point.y, e[2].point.x,
                        e[2].point.y, e[3].point.x, e[3].point.y);
          break;
        case CAIRO_PATH_CLOSE_PATH:
          std::snprintf(buf, sizeof buf, "Z");
          break;
      }
      d += buf;
    }
    cairo_path_destroy(path);
    cairo_new_path(cr);
    return d;
  }
};

}  // namespace

namespace detail {

std::filesystem::path tmpPath(const std::filesystem::path& final) {
  auto tmp = final.parent_path() / ("." + final.filename().string() + ".tmp");
  if (t_staging) t_staging->temporaries.push_back(tmp);
  return tmp;
}

void commit(const std::filesystem::path& tmp, const std::filesystem::path& final) {
  if (t_staging) {
    t_staging->ready.push_back({tmp, final});
    return;
  }
  std::error_code ec;
  std::filesystem::rename(tmp, final, ec);
  if (ec) throw InputError(final.string(), 0, "cannot write: " + ec.message());
}

std::string filledTextPath(const Mark& m, const Rigid2& place, double pageHeight) {
  thread_local Scratch scratch;
  Painter P{scratch.cr, pageHeight, Medium::Laser};
  cairo_new_path(scratch.cr);
  P.markTextPath(m, place);
  return scratch.takePath();
}

std::string filledTextPath(const std::string& text, const Vec2& center, double angle, double size,
                           double pageHeight) {
  thread_local Scratch scratch;
  Painter P{scratch.cr, pageHeight, Medium::Laser};
  cairo_new_path(scratch.cr);
  P.textPath(text, center, angle, size);
  return scratch.takePath();
}

}  // namespace detail

std::vector<Polygon> textMarkGlyphBoxes(const Mark& m, const Rigid2& place) {
  thread_local Scratch scratch;
  constexpr double kH = 1e4;  // any page height: the boxes are flipped back below
  Painter P{scratch.cr, kH, Medium::Laser};
  std::vector<Polygon> boxes = P.markGlyphBoxes(m, place);
  for (Polygon& q : boxes) {
    for (Vec2& v : q) v.y = kH - v.y;
    if (signedArea(q) < 0) std::reverse(q.begin(), q.end());
  }
  return boxes;
}

namespace detail {

Drawing sheetDrawing(const FabResult& r, int s) {
  Drawing d;
  for (int pi : r.sheets[s].pieces) d.pieces.push_back(&r.pieces[pi]);
  d.width = r.bedWidth;
  d.height = r.bedHeight;
  // Sheet label, engraved in the margin band along the bottom edge.
  d.titleSize = std::clamp(0.5 * r.margin, 1.5, 4.0);
  char buf[256];
  std::snprintf(buf, sizeof buf, "weft  sheet %d/%zu  %gx%g mm  %zu pieces", s + 1, r.sheets.size(), r.bedWidth,
                r.bedHeight, r.sheets[s].pieces.size());
  std::string t = buf;
  // legend of the over/under symbols, when it fits the band
  const std::string legend = "   " + std::string(kOverUnderLegend);
  if (textWidth(t + legend, d.titleSize) < r.bedWidth - 2 * r.margin) t += legend;
  d.title = t;
  d.titleCenter = {r.margin + 0.5 * textWidth(t, d.titleSize), std::max(0.5 * r.margin, 0.6 * d.titleSize)};
  return d;
}

}  // namespace detail

namespace {

using detail::commit;
using detail::tmpPath;

void writeCutplanPdf(const FabResult& r, const FabOptions& o, const std::filesystem::path& file) {
  auto tmp = detail::tmpPath(file);
  cairo_surface_t* surf = cairo_pdf_surface_create(tmp.c_str(), r.bedWidth * kPtPerMm, r.bedHeight * kPtPerMm);
  checkSurface(surf, file);
  cairo_t* cr = cairo_create(surf);
  for (size_t s = 0; s < r.sheets.size(); ++s) {
    cairo_save(cr);
    cairo_scale(cr, kPtPerMm, kPtPerMm);
    Painter P{cr, r.bedHeight, Medium::Laser};
    P.strokeLabels = o.labels == LabelStyle::Stroke;
    drawDrawing(P, detail::sheetDrawing(r, (int)s));
    cairo_restore(cr);
    cairo_show_page(cr);
  }
  cairo_destroy(cr);
  cairo_surface_finish(surf);
  checkSurface(surf, file);
  cairo_surface_destroy(surf);
  commit(tmp, file);
}

void pageText(cairo_t* cr, const std::string& s, double x, double y, double size) {
  cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, size);
  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_move_to(cr, x, y);
  cairo_show_text(cr, s.c_str());
}

void testSquare(cairo_t* cr, double x, double y) {
  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_set_line_width(cr, 0.3);
  cairo_set_dash(cr, nullptr, 0, 0);
  cairo_rectangle(cr, x, y, 50, 50);
  cairo_stroke(cr);
  pageText(cr, "5 cm test square: must measure 50 mm", x, y + 55, 3.5);
}

void cross(cairo_t* cr, double x, double y) {
  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_set_line_width(cr, 0.15);
  cairo_set_dash(cr, nullptr, 0, 0);
  cairo_move_to(cr, x - 4, y);
  cairo_line_to(cr, x + 4, y);
  cairo_move_to(cr, x, y - 4);
  cairo_line_to(cr, x, y + 4);
  cairo_stroke(cr);
  cairo_arc(cr, x, y, 2, 0, 2 * M_PI);
  cairo_stroke(cr);
}

// Nested templates: the paper layout's sheets are the pages' printable areas, one page each,
// after the instruction page; each page says which pieces it holds and has a 10 mm scale bar.
void writeNestedTemplates(const FabResult& r, const FabOptions& o, const std::filesystem::path& file) {
  const FabResult& p = *r.paper;
  const bool letter = o.paper == "letter";
  const double PW = letter ? 215.9 : 210.0, PH = letter ? 279.4 : 297.0;
  const double pm = 8, band = 10;
  auto tmp = tmpPath(file);
  cairo_surface_t* surf = cairo_pdf_surface_create(tmp.c_str(), PW * kPtPerMm, PH * kPtPerMm);
  checkSurface(surf, file);
  cairo_t* cr = cairo_create(surf);
  cairo_scale(cr, kPtPerMm, kPtPerMm);
  const int total = (int)p.sheets.size() + 1;
  pageText(cr, "weft paper templates (print at 100% / actual size, no scaling)", pm, pm + 6, 5);
  pageText(cr, "Check the square below first. Each page holds whole pieces: cut along the solid lines.", pm,
           pm + 14, 3);
  pageText(cr, "Pieces longer than a page are split: overlap the two J<k> labels and glue the tab.", pm, pm + 19.5,
           3);
  pageText(cr, "Dashed blue: fold/score and join lines. Labels R<n> = ribbon, J<k> = join, numbers = crossings.",
           pm, pm + 25, 3);
  pageText(cr, "Beside each crossing hole: O = this ribbon goes over (outside of the model) there, U = under.",
           pm, pm + 30.5, 3);
  testSquare(cr, pm, pm + 36);
  char buf[256];
  std::snprintf(buf, sizeof buf, "page 1/%d   %zu pieces on %zu pages (the laser sheets' pieces are split for "
                "the bed; these for the page)", total, p.pieces.size(), p.sheets.size());
  pageText(cr, buf, pm, PH - pm, 3);
  cairo_show_page(cr);
  for (size_t s = 0; s < p.sheets.size(); ++s) {
    cairo_save(cr);
    cairo_translate(cr, pm, pm + band);
    Painter P{cr, p.bedHeight, Medium::Paper};
    for (int pi : p.sheets[s].pieces) drawPiece(P, p.pieces[pi]);
    cairo_restore(cr);
    std::string names;
    for (int pi : p.sheets[s].pieces) {
      const Piece& q = p.pieces[pi];
      names += (names.empty() ? "" : ", ") + q.label +
               (q.parts > 1 ? " " + std::to_string(q.part) + "/" + std::to_string(q.parts) : "");
    }
    std::snprintf(buf, sizeof buf, "page %zu/%d   ", s + 2, total);
    std::string head = buf + names;
    if (head.size() > 95) head = head.substr(0, 92) + "...";
    pageText(cr, head, pm, pm + 6, 3.2);
    cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_set_line_width(cr, 0.3);
    cairo_move_to(cr, PW - pm - 10, PH - pm + 2);
    cairo_line_to(cr, PW - pm, PH - pm + 2);
    cairo_stroke(cr);
    pageText(cr, "10 mm", PW - pm - 10, PH - pm + 0.8, 2.5);
    cairo_show_page(cr);
  }
  cairo_destroy(cr);
  cairo_surface_finish(surf);
  checkSurface(surf, file);
  cairo_surface_destroy(surf);
  commit(tmp, file);
}

void writeTemplates(const FabResult& r, const FabOptions& o, const std::filesystem::path& file) {
  if (r.paper && r.paper->status == "ok" && !r.paper->sheets.empty()) {
    writeNestedTemplates(r, o, file);
    return;
  }
  const bool letter = o.paper == "letter";
  const double PW = letter ? 215.9 : 210.0, PH = letter ? 279.4 : 297.0;
  const double pm = 8, band = 10, ov = std::max(2.0, o.paperOverlap);
  const double cw = PW - 2 * pm, ch = PH - 2 * pm - band;  // content area per page
  const double sx = cw - ov, sy = ch - ov;
  auto tmp = tmpPath(file);
  cairo_surface_t* surf = cairo_pdf_surface_create(tmp.c_str(), PW * kPtPerMm, PH * kPtPerMm);
  checkSurface(surf, file);
  cairo_t* cr = cairo_create(surf);
  cairo_scale(cr, kPtPerMm, kPtPerMm);

  // Page 1: how to use, and the scale check.
  pageText(cr, "weft paper templates (print at 100% / actual size, no scaling)", pm, pm + 6, 5);
  pageText(cr, "Check the square below first. Pages overlap by " + std::to_string((int)ov) +
                   " mm: align the crosses of neighbouring pages, tape, cut along the solid lines.",
           pm, pm + 14, 3);
  pageText(cr, "Dashed blue: fold/score and join lines. Labels R<n> = ribbon, J<k> = join, numbers = crossings.",
           pm, pm + 20, 3);
  pageText(cr, "Beside each crossing hole: O = this ribbon goes over (outside of the model) there, U = under.",
           pm, pm + 25, 3);
  testSquare(cr, pm, pm + 30);
  int total = 0;
  struct Tile {
    int sheet, row, col, rows, cols;
  };
  std::vector<Tile> tiles;
  for (size_t s = 0; s < r.sheets.size(); ++s) {
    int cols = std::max(1, (int)std::ceil((r.bedWidth - ov) / sx));
    int rows = std::max(1, (int)std::ceil((r.bedHeight - ov) / sy));
    for (int row = 0; row < rows; ++row)
      for (int col = 0; col < cols; ++col) {
        // Tile in sheet coordinates (y-down from the sheet's top edge, as drawn).
        double x0 = col * sx, y0 = row * sy;
        bool used = false;
        for (int pi : r.sheets[s].pieces) {
          Box b = boundingBox(r.pieces[pi].placedOutline);
          double top = r.bedHeight - b.ymax, bottom = r.bedHeight - b.ymin;
          if (b.xmax >= x0 && b.xmin <= x0 + cw && bottom >= y0 && top <= y0 + ch) used = true;
        }
        if (used) tiles.push_back({(int)s, row, col, rows, cols});
      }
  }
  total = (int)tiles.size() + 1;
  char buf[256];
  std::snprintf(buf, sizeof buf, "page 1/%d   %zu sheets, %zu pieces", total, r.sheets.size(), r.pieces.size());
  pageText(cr, buf, pm, PH - pm, 3);
  cairo_show_page(cr);

  int page = 1;
  for (const Tile& t : tiles) {
    ++page;
    const double x0 = t.col * sx, y0 = t.row * sy;
    cairo_save(cr);
    cairo_rectangle(cr, pm, pm + band, cw, ch);
    cairo_clip(cr);
    cairo_translate(cr, pm - x0, pm + band - y0);
    Painter P{cr, r.bedHeight, Medium::Paper};
    for (int pi : r.sheets[t.sheet].pieces) drawPiece(P, r.pieces[pi]);
    // Alignment crosses on a global grid that falls in the overlap strips of both neighbours.
    for (int i = t.col; i <= t.col + 1; ++i)
      for (int j = t.row; j <= t.row + 1; ++j) cross(cr, i * sx + 0.5 * ov, j * sy + 0.5 * ov);
    cairo_restore(cr);
    // Overlap boundary (light) and labels.
    cairo_set_source_rgb(cr, 0.6, 0.6, 0.6);
    cairo_set_line_width(cr, 0.1);
    cairo_rectangle(cr, pm, pm + band, cw, ch);
    cairo_stroke(cr);
    std::snprintf(buf, sizeof buf, "sheet %d  row %d/%d  column %d/%d   page %d/%d", t.sheet + 1, t.row + 1, t.rows,
                  t.col + 1, t.cols, page, total);
    pageText(cr, buf, pm, pm + 6, 4);
    // A 10 mm scale bar on every page.
    cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_set_line_width(cr, 0.3);
    cairo_move_to(cr, PW - pm - 10, pm + 5);
    cairo_line_to(cr, PW - pm, pm + 5);
    cairo_stroke(cr);
    pageText(cr, "10 mm", PW - pm - 10, pm + 3.5, 2.5);
    cairo_show_page(cr);
  }
  cairo_destroy(cr);
  cairo_surface_finish(surf);
  checkSurface(surf, file);
  cairo_surface_destroy(surf);
  commit(tmp, file);
}

}  // namespace

std::vector<std::string> writeFabOutputs(const FabResult& r, const Design& d, const FabOptions& o,
                                         const std::string& dirName) {
  namespace fs = std::filesystem;
  fs::path dir(dirName);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw InputError(dirName, 0, "cannot create output folder: " + ec.message());
  Staging staging;
  struct Scope {
    Staging* prev;
    explicit Scope(Staging* s) : prev(t_staging) { t_staging = s; }
    ~Scope() { t_staging = prev; }
  } scope(&staging);
  std::vector<std::string> written;
  auto both = [&](const detail::Drawing& drawing, const std::string& stem) {
    for (const char* ext : {".svg", ".dxf"}) {
      const fs::path f = dir / (stem + ext), tmp = tmpPath(f);
      if (ext[1] == 's') detail::writeSvg(drawing, o, tmp, f.string());
      else detail::writeDxf(drawing, o, tmp, f.string());
      commit(tmp, f);
      written.push_back(f.string());
    }
  };
  char name[64];
  for (size_t s = 0; s < r.sheets.size(); ++s) {
    std::snprintf(name, sizeof name, "sheet-%02zu", s + 1);
    both(detail::sheetDrawing(r, (int)s), name);
  }
  {  // every piece once, un-nested, for users who nest in their own tool
    detail::Drawing un;
    const std::vector<Piece> pieces = detail::unnestedPieces(r, std::max(r.spacing, 3.0), r.margin, un.width, un.height);
    for (const Piece& p : pieces) un.pieces.push_back(&p);
    un.title = "weft  " + std::to_string(pieces.size()) + " pieces, un-nested   " + detail::kOverUnderLegend;
    un.titleSize = std::clamp(0.5 * r.margin, 1.5, 4.0);
    un.titleCenter = {r.margin + 0.5 * detail::textWidth(un.title, un.titleSize),
                      std::max(0.5 * r.margin, 0.6 * un.titleSize)};
    un.width = std::max(un.width, 2 * r.margin + detail::textWidth(un.title, un.titleSize));
    both(un, "pieces");
  }
  writeCutplanPdf(r, o, dir / "cutplan.pdf");
  written.push_back((dir / "cutplan.pdf").string());
  const std::string tpl = std::string("templates-") + (o.paper == "letter" ? "letter" : "a4") + ".pdf";
  writeTemplates(r, o, dir / tpl);
  written.push_back((dir / tpl).string());
  {
    fs::path f = dir / "fab_report.json", tmp = tmpPath(f);
    std::ofstream out(tmp);
    out << fabReportJson(r, d, o) << "\n";
    out.close();
    if (!out) throw InputError(f.string(), 0, "cannot write");
    commit(tmp, f);
    written.push_back(f.string());
  }
  // Everything is written: sheets of an earlier run into the same folder would mix with these
  // (remove them), then move the new files into place.
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string n = e.path().filename().string();
    if (n.size() == 12 && n.rfind("sheet-", 0) == 0 && (n.substr(8) == ".svg" || n.substr(8) == ".dxf"))
      fs::remove(e.path(), ec);
  }
  t_staging = scope.prev;
  for (const auto& [tmp, final] : staging.ready) commit(tmp, final);
  staging.temporaries.clear();
  return written;
}

}  // namespace weft::fab
