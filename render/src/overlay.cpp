// Cairo annotations for rendered images (see overlay.hpp). Fonts: "DejaVu Sans" via fontconfig.
#include "overlay.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "weft/render/design_scene.hpp"

namespace weft::render::overlay {

Canvas::Canvas(Image& image) {
  surface = cairo_image_surface_create_for_data(reinterpret_cast<unsigned char*>(image.pixels.data()),
                                                CAIRO_FORMAT_ARGB32, image.width, image.height,
                                                image.width * 4);
  cr = cairo_create(surface);
}

Canvas::~Canvas() {
  cairo_surface_flush(surface);
  cairo_destroy(cr);
  cairo_surface_destroy(surface);
}

bool visible(const Image& image, const Camera& camera, const Eigen::Vector3d& p, double tolerance) {
  Eigen::Vector2d px;
  double depth;
  if (!camera.project(p, image.width, image.height, px, depth)) return false;
  int x = static_cast<int>(std::floor(px.x())), y = static_cast<int>(std::floor(px.y()));
  if (x < 1 || y < 1 || x >= image.width - 1 || y >= image.height - 1) return false;
  if (image.depth.empty()) return true;
  double pointDist = camera.linearDepth(depth);
  double farthest = 0;
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) {
      float d = image.depth[size_t(y + dy) * image.width + (x + dx)];
      farthest = std::max(farthest, d >= 1.0f ? 1e300 : camera.linearDepth(d));
    }
  return farthest >= pointDist - tolerance;
}

void setColor(cairo_t* cr, const Eigen::Vector3f& rgb, double alpha) {
  cairo_set_source_rgba(cr, rgb.x(), rgb.y(), rgb.z(), alpha);
}

double centeredText(cairo_t* cr, const std::string& text, double x, double y, double size, bool bold) {
  cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL,
                         bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, size);
  cairo_text_extents_t e;
  cairo_text_extents(cr, text.c_str(), &e);
  cairo_move_to(cr, x - e.width / 2 - e.x_bearing, y - e.height / 2 - e.y_bearing);
  cairo_show_text(cr, text.c_str());
  return e.width;
}

void roundedRect(cairo_t* cr, double x, double y, double w, double h, double r) {
  r = std::min({r, w / 2, h / 2});
  const double pi = 3.14159265358979323846;
  cairo_new_sub_path(cr);
  cairo_arc(cr, x + w - r, y + r, r, -pi / 2, 0);
  cairo_arc(cr, x + w - r, y + h - r, r, 0, pi / 2);
  cairo_arc(cr, x + r, y + h - r, r, pi / 2, pi);
  cairo_arc(cr, x + r, y + r, r, pi, 3 * pi / 2);
  cairo_close_path(cr);
}

double badge(cairo_t* cr, const std::string& text, double cx, double cy, double size,
             const Eigen::Vector3f& fill, const Eigen::Vector3f& textColor,
             const Eigen::Vector3f& outline) {
  cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_BOLD);
  cairo_set_font_size(cr, size);
  cairo_text_extents_t e;
  cairo_text_extents(cr, text.c_str(), &e);
  double h = size * 1.45, w = std::max(h, e.width + size * 0.8);
  roundedRect(cr, cx - w / 2, cy - h / 2, w, h, h / 2);
  setColor(cr, fill);
  cairo_fill_preserve(cr);
  setColor(cr, outline);
  cairo_set_line_width(cr, std::max(1.0, size * 0.1));
  cairo_stroke(cr);
  setColor(cr, textColor);
  centeredText(cr, text, cx, cy, size, true);
  return w;
}

void colorBar(cairo_t* cr, double x, double y, double w, double h, double maxValue,
              const std::string& title, const std::string& unit, double fontSize) {
  // Panel behind the bar for legibility on any background.
  cairo_save(cr);
  std::string t = title + " (" + unit + ")";
  cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_BOLD);
  cairo_set_font_size(cr, fontSize);
  cairo_text_extents_t te;
  cairo_text_extents(cr, t.c_str(), &te);
  double panelW = std::max(w + fontSize * 6.5, te.x_advance + fontSize * 1.2);
  double panelX = std::min(x - fontSize * 0.8, x + w + fontSize * 5.7 - panelW);
  roundedRect(cr, panelX, y - fontSize * 2.6, panelW, h + fontSize * 3.6, fontSize * 0.5);
  cairo_set_source_rgba(cr, 1, 1, 1, 0.85);
  cairo_fill(cr);
  cairo_pattern_t* pat = cairo_pattern_create_linear(0, y + h, 0, y);
  for (int i = 0; i <= 20; ++i) {
    Eigen::Vector3f c = viridis(i / 20.0);
    cairo_pattern_add_color_stop_rgb(pat, i / 20.0, c.x(), c.y(), c.z());
  }
  cairo_rectangle(cr, x, y, w, h);
  cairo_set_source(cr, pat);
  cairo_fill_preserve(cr);
  cairo_pattern_destroy(pat);
  cairo_set_source_rgb(cr, 0.2, 0.2, 0.2);
  cairo_set_line_width(cr, 1);
  cairo_stroke(cr);
  cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, fontSize);
  // Ticks at a "nice" step.
  double step = maxValue > 0 ? std::pow(10.0, std::floor(std::log10(maxValue / 4))) : 1;
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0})
    if (maxValue / (step * m) <= 5.5) {
      step *= m;
      break;
    }
  int decimals = step >= 1 ? 0 : std::min(3, static_cast<int>(std::ceil(-std::log10(step))));
  for (double v = 0; maxValue > 0 && v <= maxValue * 1.0001; v += step) {
    double ty = y + h - h * v / maxValue;
    cairo_move_to(cr, x + w, ty);
    cairo_line_to(cr, x + w + fontSize * 0.4, ty);
    cairo_stroke(cr);
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
    cairo_text_extents_t e;
    cairo_text_extents(cr, buf, &e);
    cairo_move_to(cr, x + w + fontSize * 0.6, ty - e.height / 2 - e.y_bearing);
    cairo_show_text(cr, buf);
  }
  cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_BOLD);
  cairo_move_to(cr, panelX + fontSize * 0.6, y - fontSize * 1.0);
  cairo_show_text(cr, t.c_str());
  cairo_restore(cr);
}

}  // namespace weft::render::overlay
