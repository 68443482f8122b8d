// One picture of a woven design: ribbon boxes coloured by ribbon, by distance to the target
// (viridis, legend in mm) or by crossing force (separating crossings marked), optional
// translucent target, camera fitted automatically to a named view.
#pragma once
#include <optional>
#include <string>

#include "weft/design.hpp"
#include "weft/mesh_io.hpp"
#include "weft/render/camera.hpp"
#include "weft/render/design_scene.hpp"
#include "weft/render/renderer.hpp"

namespace weft::render {

enum class ColorMode { Ribbon, Distance, Force };
// "ribbon", "distance", "force"; throws InputError naming --color otherwise.
ColorMode parseColorMode(const std::string& text);

struct DesignRenderOptions {
  int width = 1920, height = 1080;
  int samples = 4;
  ColorMode color = ColorMode::Ribbon;
  ViewDirection view = namedView("iso");
  std::optional<Camera> camera;          // overrides the automatic fit of `view`
  double zoom = 1;                       // > 1 moves the fitted camera closer (crops the model)
  const TriangleMesh* target = nullptr;  // needed for Distance and showTarget
  bool showTarget = false;               // translucent target surface
  bool legend = true;                    // colour bar / force legend / title line
  bool ribbonLabels = false;             // "R<n>" on each ribbon (visible ones)
  std::string title;                     // optional caption, top left
  bool readDepth = false;                // return Image::depth (e.g. for picking); off = faster
};

struct DesignRenderStats {
  double maxDistanceMm = 0, meanDistanceMm = 0;  // Distance mode, over all box corners
  int separatingCrossings = 0;
  double maxSeparationForce = 0;
  double milliseconds = 0;  // GL rendering and read-back only
};

Image renderDesign(Renderer& renderer, const Design& design, const DesignRenderOptions& options,
                   DesignRenderStats* stats = nullptr);

// The camera renderDesign would use: a fit of all ribbon points for `view` and the aspect,
// leaving room on the right for the colour bar in distance mode.
Camera designCamera(const DesignGeometry& geometry, const ViewDirection& view, double aspect,
                    ColorMode color = ColorMode::Ribbon, bool legend = false);

}  // namespace weft::render
