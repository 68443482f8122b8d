// The step-by-step weaving guide.
//
// Order: one ribbon per step. The first two steps are the pair of ribbons that cross each other
// most often (ties: more crossings in total, then lower index); every later step adds the
// unplaced ribbon with the most crossings with the ribbons already placed (ties: more crossings
// with the ribbon placed last, i.e. stay where the hands are; then more crossings in total; then
// lower index). A disconnected part of the design restarts with its own best pair.
//
// "Over" in the guide is the side the crossing normals point to once they are oriented away from
// the model's centre (Design crossings carry consistent normals; over = +normal side), so the
// guide can say "over = on the outside".
//
// Images: the placed ribbons in grey, the new ribbon highlighted with its label; each of its
// crossings carries its Design crossing id (as printed on the cut parts); crossings with placed
// ribbons (new this step) show an over/under marker. The camera is fitted to the whole model
// once and turns only when the new ribbon is poorly seen from the current direction (measured
// with a low-resolution ID render over 27 candidate directions).
#pragma once
#include <string>
#include <vector>

#include "weft/design.hpp"
#include "weft/render/camera.hpp"
#include "weft/render/renderer.hpp"

namespace weft::render {

struct GuideCrossing {
  int crossing = -1;       // index into Design::crossings
  int id = -1;             // Design crossing id (the number on the cut parts)
  int other = -1;          // ribbon index of the other ribbon (== the step's ribbon: self-crossing)
  bool over = true;        // the step's ribbon is on the +normal side here
  bool outside = true;     // ... which is the outside of the model
  bool withPlaced = false; // the other ribbon is already in place (or this is a self-crossing)
};

struct GuideStep {
  int ribbon = -1;  // index into Design::ribbons
  std::vector<GuideCrossing> crossings;  // along the ribbon, from its start
  int newCrossings() const;
};

struct GuidePlan {
  std::vector<GuideStep> steps;  // one per ribbon
  bool normalsPointOutside = true;
};

GuidePlan planGuide(const Design& design);

struct GuideOptions {
  std::string outDir;                // step-NNN.png, cover.png and guide.pdf go here
  std::string designPath;            // for the title and to look for fab_report.json beside it
  std::string fabDir;                // a `weft fab` output folder; empty = look beside the design
  int width = 1600, height = 1200;   // step images
  std::string title;                 // defaults to the design's folder name
};

struct GuideResult {
  GuidePlan plan;
  std::vector<std::string> images;   // step images in order
  std::string pdf;
  int pdfPages = 0;
  int cameraChanges = 0;
  bool fabReportFound = false;
  double seconds = 0;
};

// Writes the guide. Throws InputError when the output folder cannot be written.
GuideResult writeGuide(Renderer& renderer, const Design& design, const GuideOptions& options);

}  // namespace weft::render
