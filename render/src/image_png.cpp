// PNG output for render::Image through cairo (cairo_image_surface + cairo_surface_write_to_png),
// written atomically: PATH.tmp-<pid> in the same folder, then rename.
#include <cairo.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>

#include "weft/errors.hpp"
#include "weft/render/image.hpp"

namespace weft::render {

void writePng(const Image& image, const std::string& path) {
  if (image.width <= 0 || image.height <= 0) throw InputError(path, 0, "empty image");
  std::string tmp = path + ".tmp-" + std::to_string(::getpid());
  cairo_surface_t* surface = cairo_image_surface_create_for_data(
      reinterpret_cast<unsigned char*>(const_cast<uint32_t*>(image.pixels.data())),
      CAIRO_FORMAT_ARGB32, image.width, image.height, image.width * 4);
  cairo_status_t status = cairo_surface_write_to_png(surface, tmp.c_str());
  cairo_surface_destroy(surface);
  if (status != CAIRO_STATUS_SUCCESS) {
    std::remove(tmp.c_str());
    throw InputError(path, 0, std::string("cannot write PNG: ") + cairo_status_to_string(status));
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::remove(tmp.c_str());
    throw InputError(path, 0, "cannot write PNG: " + ec.message());
  }
}

}  // namespace weft::render
