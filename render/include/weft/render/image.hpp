// Images produced by the renderer and annotated with cairo.
//
// Pixels are stored exactly as cairo's CAIRO_FORMAT_ARGB32 wants them (one native-endian uint32
// per pixel, 0xAARRGGBB, premultiplied alpha, top row first, stride = 4 * width), so overlays can
// draw straight into an Image. Rendered images are opaque (alpha = 255). `depth` (optional, same
// size) holds the window-space depth in [0, 1] of the rendered scene, 1 = background.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace weft::render {

struct Image {
  int width = 0, height = 0;
  std::vector<uint32_t> pixels;  // width * height, ARGB32 premultiplied, top row first
  std::vector<float> depth;      // width * height or empty

  uint32_t at(int x, int y) const { return pixels[static_cast<size_t>(y) * width + x]; }
  static int red(uint32_t p) { return (p >> 16) & 255; }
  static int green(uint32_t p) { return (p >> 8) & 255; }
  static int blue(uint32_t p) { return p & 255; }
};

// Writes a PNG through cairo, atomically (temporary file in the same folder, then rename).
// Throws InputError naming the path when it cannot be written.
void writePng(const Image& image, const std::string& path);

}  // namespace weft::render
