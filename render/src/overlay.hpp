// Internal: 2D annotations drawn with cairo straight into a render::Image (labels, badges,
// legends) and depth-based visibility of 3D points for placing them.
#pragma once
#include <cairo.h>

#include <Eigen/Core>
#include <string>

#include "weft/render/camera.hpp"
#include "weft/render/image.hpp"

namespace weft::render::overlay {

// A cairo context drawing into `image` (destroy with cairo_destroy, then the surface is released).
struct Canvas {
  explicit Canvas(Image& image);
  ~Canvas();
  Canvas(const Canvas&) = delete;
  Canvas& operator=(const Canvas&) = delete;
  cairo_t* cr = nullptr;
  cairo_surface_t* surface = nullptr;
};

// True when world point p is not hidden by the rendered scene (depth test with `tolerance`
// model units, 3x3 pixel neighbourhood), and inside the image.
bool visible(const Image& image, const Camera& camera, const Eigen::Vector3d& p, double tolerance);

void setColor(cairo_t* cr, const Eigen::Vector3f& rgb, double alpha = 1);
// Text with its centre at (x, y); returns the text width.
double centeredText(cairo_t* cr, const std::string& text, double x, double y, double size,
                    bool bold);
// Rounded rectangle path.
void roundedRect(cairo_t* cr, double x, double y, double w, double h, double r);
// A pill with centred text; returns its width.
double badge(cairo_t* cr, const std::string& text, double cx, double cy, double size,
             const Eigen::Vector3f& fill, const Eigen::Vector3f& textColor,
             const Eigen::Vector3f& outline);
// Vertical colour bar with ticks: values [0, maxValue] (viridis), `title` above.
void colorBar(cairo_t* cr, double x, double y, double w, double h, double maxValue,
              const std::string& title, const std::string& unit, double fontSize);

}  // namespace weft::render::overlay
