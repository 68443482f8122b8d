// Pinhole camera, named views and automatic fit.
//
// World units are the design's model units. Named views assume +Y is up (the convention of the
// reference models): front looks from +Z, side from +X, top from +Y (screen-up = -Z), iso from
// (+X, +Y, +Z). Projection is OpenGL's (right-handed view space, depth in [0, 1] after mapping).
#pragma once
#include <Eigen/Core>
#include <string>
#include <vector>

namespace weft::render {

struct Camera {
  Eigen::Vector3d eye{0, 0, 5}, target{0, 0, 0}, up{0, 1, 0};
  double fovYDegrees = 30;
  double nearPlane = 0.01, farPlane = 100;
  double shiftX = 0, shiftY = 0;  // lens shift in NDC units (frames the model off-centre)

  Eigen::Matrix4d view() const;
  Eigen::Matrix4d projection(double aspect) const;
  // Pixel position (x right, y down, pixel centres at +0.5) and window depth in [0, 1] of a world
  // point; false when the point is behind the eye.
  bool project(const Eigen::Vector3d& p, int width, int height, Eigen::Vector2d& pixel,
               double& windowDepth) const;
  // Distance along the viewing axis from the eye (view-space -z) of a window depth value.
  double linearDepth(double windowDepth) const;
};

struct ViewDirection {
  Eigen::Vector3d towardEye;  // unit, from the model centre towards the eye
  Eigen::Vector3d up;         // screen-up hint
};

// "front", "back", "side" (= "right"), "left", "top", "bottom", "iso", or "AZ,EL" in degrees
// (azimuth about +Y from the front, elevation above the horizon). Throws InputError otherwise.
ViewDirection namedView(const std::string& name);
ViewDirection orbitView(double azimuthDegrees, double elevationDegrees);
std::vector<std::string> viewNames();

// Camera looking along -dir.towardEye that frames all `points` (#P positions) tightly for the
// given aspect (width / height), with `margin` >= 1 extra room around them.
Camera fitCamera(const std::vector<Eigen::Vector3d>& points, const ViewDirection& dir, double aspect,
                 double margin = 1.08, double fovYDegrees = 30);
// As fitCamera, but leaves the right `reserveRight` fraction (0..0.5) of the width and the top
// `reserveTop` fraction of the height free (for legends).
Camera fitCameraLeaving(const std::vector<Eigen::Vector3d>& points, const ViewDirection& dir,
                        double aspect, double reserveRight, double reserveTop, double margin = 1.08);

}  // namespace weft::render
