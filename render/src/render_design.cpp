// renderDesign: design -> scene (colour mode) -> GL image -> cairo overlays (legend, labels).
#include "weft/render/render_design.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "overlay.hpp"
#include "weft/errors.hpp"
#include "weft/surface_query.hpp"

namespace weft::render {

ColorMode parseColorMode(const std::string& text) {
  if (text == "ribbon") return ColorMode::Ribbon;
  if (text == "distance") return ColorMode::Distance;
  if (text == "force") return ColorMode::Force;
  throw InputError("--color: unknown colour mode '" + text + "' (ribbon, distance, force)");
}

Camera designCamera(const DesignGeometry& geometry, const ViewDirection& view, double aspect,
                    ColorMode color, bool legend) {
  std::vector<Eigen::Vector3d> pts = geometry.allPoints();
  double reserve = (legend && color == ColorMode::Distance) ? 0.16 : 0.0;
  return fitCameraLeaving(pts, view, aspect, reserve, 0.0, 1.08);
}

namespace {

std::string formatNumber(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

// 3 significant digits (forces span many orders of magnitude: 0.0000 said nothing)
std::string formatSignificant(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

}  // namespace

Image renderDesign(Renderer& renderer, const Design& design, const DesignRenderOptions& options,
                   DesignRenderStats* stats) {
  DesignGeometry geom = buildDesignGeometry(design);
  const int nr = static_cast<int>(design.ribbons.size());
  const double mm = design.mmPerUnit > 0 ? design.mmPerUnit : 1.0;
  DesignRenderStats st;

  Scene scene;
  RibbonColorFn colorFn;
  std::vector<Eigen::Vector3f> palette;
  std::unique_ptr<SurfaceQuery> distance;  // core CGAL AABB tree (the sim_fit metric uses the same)
  double maxDist = 0;
  std::vector<std::vector<double>> forceTint;  // per ribbon vertex: signed force weight

  if (options.color == ColorMode::Distance) {
    if (!options.target) throw InputError("--color distance: the design has no readable target surface");
    distance = std::make_unique<SurfaceQuery>(*options.target);
    // First pass: all corner distances (the same corners the meshes use), for the range.
    double sum = 0;
    long count = 0;
    for (int r = 0; r < nr; ++r)
      ribbonMesh(geom, r, [&](int, int, const Eigen::Vector3d& p) {
        double d = std::sqrt(distance->squaredDistance(p));
        maxDist = std::max(maxDist, d);
        sum += d;
        ++count;
        return Eigen::Vector4f(0, 0, 0, 1);
      });
    st.maxDistanceMm = maxDist * mm;
    st.meanDistanceMm = count ? sum / count * mm : 0;
    double range = maxDist > 0 ? maxDist : 1;
    colorFn = [range, &distance](int, int, const Eigen::Vector3d& p) {
      Eigen::Vector3f c = viridis(std::sqrt(distance->squaredDistance(p)) / range);
      return Eigen::Vector4f(c.x(), c.y(), c.z(), 1);
    };
  } else if (options.color == ColorMode::Force) {
    double maxAbs = 0;
    for (const auto& c : design.crossings) {
      maxAbs = std::max(maxAbs, std::abs(c.separationForce));
      if (c.separationForce > 0) {
        ++st.separatingCrossings;
        st.maxSeparationForce = std::max(st.maxSeparationForce, c.separationForce);
      }
    }
    forceTint.resize(nr);
    for (int r = 0; r < nr; ++r) forceTint[r].assign(geom.ribbons[r].points.size(), 0.0);
    if (maxAbs > 0) {
      // Tint each ribbon around its crossings: red = pulling apart, blue = pressed together.
      const double radius = 1.2 * geom.meanWidth;
      for (int r = 0; r < nr; ++r) {
        const auto& rg = geom.ribbons[r];
        for (const auto& ref : design.ribbons[r].crossings) {
          auto it = std::find_if(design.crossings.begin(), design.crossings.end(),
                                 [&](const DesignCrossing& c) { return c.id == ref.crossing; });
          if (it == design.crossings.end()) continue;
          double f = it->separationForce / maxAbs;
          const Eigen::Vector3d& cp = geom.crossings[it - design.crossings.begin()].centre;
          for (size_t k = 0; k < rg.points.size(); ++k) {
            double q = (rg.points[k] - cp).norm() / radius;
            if (q < 1) forceTint[r][k] += f * (1 - q * q);
          }
        }
      }
    }
    colorFn = [&](int r, int v, const Eigen::Vector3d&) {
      Eigen::Vector3f base(0.80f, 0.78f, 0.74f);
      double t = std::clamp(forceTint[r][v], -1.0, 1.0);
      Eigen::Vector3f hot = t > 0 ? Eigen::Vector3f(0.86f, 0.10f, 0.08f) : Eigen::Vector3f(0.20f, 0.40f, 0.85f);
      float a = static_cast<float>(std::sqrt(std::abs(t)));
      Eigen::Vector3f c = base * (1 - a) + hot * a;
      return Eigen::Vector4f(c.x(), c.y(), c.z(), 1);
    };
  } else {
    palette = ribbonPalette(design);
    colorFn = [&](int r, int, const Eigen::Vector3d&) {
      return Eigen::Vector4f(palette[r].x(), palette[r].y(), palette[r].z(), 1);
    };
  }
  MeshBuffer ribbons;
  for (int r = 0; r < nr; ++r) ribbons.append(ribbonMesh(geom, r, colorFn));
  scene.meshes.push_back(std::move(ribbons));
  if (options.showTarget && options.target)
    scene.meshes.push_back(targetMesh(*options.target, Eigen::Vector4f(0.55f, 0.65f, 0.80f, 0.22f)));

  RenderSettings settings;
  settings.width = options.width;
  settings.height = options.height;
  settings.samples = options.samples;
  Camera cam = options.camera ? *options.camera
                              : designCamera(geom, options.view, double(options.width) / options.height,
                                             options.color, options.legend);
  if (!options.camera && options.zoom > 0 && options.zoom != 1) {
    cam.eye = cam.target + (cam.eye - cam.target) / options.zoom;
    cam.nearPlane /= options.zoom;
  }
  settings.readDepth = options.readDepth || options.ribbonLabels || (options.legend && options.color == ColorMode::Force);
  auto t0 = std::chrono::steady_clock::now();
  Image img = renderer.render(scene, cam, settings);
  st.milliseconds =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();

  // Overlays.
  overlay::Canvas canvas(img);
  cairo_t* cr = canvas.cr;
  const double font = std::max(11.0, options.height / 60.0);
  const double tol = std::max(2 * geom.thickness, 0.3 * geom.meanWidth);
  if (options.ribbonLabels) {
    if (palette.empty()) palette = ribbonPalette(design);
    for (int r = 0; r < nr; ++r) {
      const auto& pts = geom.ribbons[r].points;
      // The visible point nearest the middle of the ribbon's visible run.
      std::vector<int> vis;
      for (size_t k = 0; k < pts.size(); k += 2)
        if (overlay::visible(img, cam, pts[k], tol)) vis.push_back(int(k));
      if (vis.empty()) continue;
      Eigen::Vector2d px;
      double depth;
      cam.project(pts[vis[vis.size() / 2]], img.width, img.height, px, depth);
      overlay::badge(cr, design.ribbons[r].label, px.x(), px.y(), font, Eigen::Vector3f(1, 1, 1),
                     Eigen::Vector3f(0.1f, 0.1f, 0.1f), palette[r] * 0.7f);
    }
  }
  if (options.legend) {
    if (options.color == ColorMode::Distance) {
      double barH = options.height * 0.45, barW = font * 1.4;
      overlay::colorBar(cr, options.width - barW - font * 7.5, (options.height - barH) / 2, barW, barH,
                        maxDist * mm, "distance to target", "mm", font);
      std::string line = "max " + formatNumber(st.maxDistanceMm, 2) + " mm, mean " +
                         formatNumber(st.meanDistanceMm, 2) + " mm";
      cairo_set_source_rgb(cr, 0.15, 0.15, 0.15);
      cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
      cairo_set_font_size(cr, font);
      cairo_move_to(cr, font, options.height - font);
      cairo_show_text(cr, line.c_str());
    } else if (options.color == ColorMode::Force) {
      // Rings on visible separating crossings, sized by force.
      for (size_t c = 0; c < design.crossings.size(); ++c) {
        double f = design.crossings[c].separationForce;
        if (!(f > 0)) continue;
        const Eigen::Vector3d& p = geom.crossings[c].centre;
        if (!overlay::visible(img, cam, p, tol)) continue;
        Eigen::Vector2d px;
        double depth;
        cam.project(p, img.width, img.height, px, depth);
        double rad = font * (0.6 + 0.9 * std::sqrt(f / st.maxSeparationForce));
        cairo_arc(cr, px.x(), px.y(), rad, 0, 6.2831853);
        cairo_set_source_rgba(cr, 0.86, 0.10, 0.08, 0.9);
        cairo_set_line_width(cr, std::max(2.0, font * 0.22));
        cairo_stroke(cr);
      }
      std::string line;
      bool anyForce = std::any_of(design.crossings.begin(), design.crossings.end(),
                                  [](const DesignCrossing& c) { return c.separationForce != 0; });
      if (!anyForce)
        line = "no crossing forces in this design (computed by the later design stages)";
      else
        line = std::to_string(st.separatingCrossings) + " separating crossing" +
               (st.separatingCrossings == 1 ? "" : "s") + " (red rings; red = pulling apart, blue = pressed together)" +
               (st.separatingCrossings ? ", max f_n " + formatSignificant(st.maxSeparationForce) : "");
      cairo_set_source_rgb(cr, 0.15, 0.15, 0.15);
      cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
      cairo_set_font_size(cr, font);
      cairo_move_to(cr, font, options.height - font);
      cairo_show_text(cr, line.c_str());
    }
  }
  if (!options.title.empty()) {
    cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
    cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_BOLD);
    cairo_set_font_size(cr, font * 1.2);
    cairo_move_to(cr, font, font * 2);
    cairo_show_text(cr, options.title.c_str());
  }
  if (stats) *stats = st;
  return img;
}

}  // namespace weft::render
