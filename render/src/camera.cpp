// Camera maths (look-at, perspective), named views and the tight perspective fit.
// The fit: in the camera basis (right r, up u, back b) each point needs an eye distance
// d >= z + |x| / tan(fovX/2) and d >= z + |y| / tan(fovY/2) measured from the framing centre.
#include "weft/render/camera.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "weft/errors.hpp"

namespace weft::render {

namespace {
constexpr double kPi = 3.14159265358979323846;
}

Eigen::Matrix4d Camera::view() const {
  Eigen::Vector3d f = (target - eye).normalized();
  Eigen::Vector3d s = f.cross(up).normalized();
  Eigen::Vector3d u = s.cross(f);
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.block<1, 3>(0, 0) = s.transpose();
  m.block<1, 3>(1, 0) = u.transpose();
  m.block<1, 3>(2, 0) = -f.transpose();
  m(0, 3) = -s.dot(eye);
  m(1, 3) = -u.dot(eye);
  m(2, 3) = f.dot(eye);
  return m;
}

Eigen::Matrix4d Camera::projection(double aspect) const {
  double t = 1.0 / std::tan(fovYDegrees * kPi / 360.0);
  Eigen::Matrix4d m = Eigen::Matrix4d::Zero();
  m(0, 0) = t / aspect;
  m(1, 1) = t;
  m(2, 2) = -(farPlane + nearPlane) / (farPlane - nearPlane);
  m(2, 3) = -2 * farPlane * nearPlane / (farPlane - nearPlane);
  m(3, 2) = -1;
  m(0, 2) = -shiftX;  // x_ndc += shiftX
  m(1, 2) = -shiftY;
  return m;
}

bool Camera::project(const Eigen::Vector3d& p, int width, int height, Eigen::Vector2d& pixel,
                     double& windowDepth) const {
  Eigen::Vector4d c = projection(double(width) / height) * view() * p.homogeneous();
  if (c.w() <= 1e-12) return false;
  Eigen::Vector3d ndc = c.head<3>() / c.w();
  pixel = Eigen::Vector2d((ndc.x() * 0.5 + 0.5) * width, (0.5 - ndc.y() * 0.5) * height);
  windowDepth = ndc.z() * 0.5 + 0.5;
  return true;
}

double Camera::linearDepth(double windowDepth) const {
  double z = windowDepth * 2 - 1;
  return 2 * nearPlane * farPlane / (farPlane + nearPlane - z * (farPlane - nearPlane));
}

ViewDirection orbitView(double az, double el) {
  double a = az * kPi / 180, e = el * kPi / 180;
  ViewDirection v;
  v.towardEye = Eigen::Vector3d(std::sin(a) * std::cos(e), std::sin(e), std::cos(a) * std::cos(e));
  v.up = Eigen::Vector3d::UnitY();
  if (std::abs(std::cos(e)) < 1e-6)  // straight above or below: screen-up is -Z or +Z
    v.up = Eigen::Vector3d(-std::sin(a), 0, -std::cos(a)) * (el > 0 ? 1 : -1);
  return v;
}

std::vector<std::string> viewNames() {
  return {"front", "back", "side", "left", "top", "bottom", "iso"};
}

ViewDirection namedView(const std::string& name) {
  if (name == "front") return orbitView(0, 0);
  if (name == "back") return orbitView(180, 0);
  if (name == "side" || name == "right") return orbitView(90, 0);
  if (name == "left") return orbitView(-90, 0);
  if (name == "top") return orbitView(0, 90);
  if (name == "bottom") return orbitView(0, -90);
  if (name == "iso") return orbitView(45, 35.264);
  auto comma = name.find(',');
  if (comma != std::string::npos) {
    try {
      size_t p1 = 0, p2 = 0;
      std::string a = name.substr(0, comma), b = name.substr(comma + 1);
      double az = std::stod(a, &p1), el = std::stod(b, &p2);
      if (p1 == a.size() && p2 == b.size() && std::isfinite(az) && std::isfinite(el) &&
          std::abs(el) <= 90)
        return orbitView(az, el);
    } catch (const std::exception&) {
    }
  }
  throw InputError("--view: unknown view '" + name +
                   "' (front, back, side, left, top, bottom, iso, or AZ,EL in degrees)");
}

Camera fitCamera(const std::vector<Eigen::Vector3d>& points, const ViewDirection& dir, double aspect,
                 double margin, double fovYDegrees) {
  Camera cam;
  cam.fovYDegrees = fovYDegrees;
  Eigen::Vector3d b = dir.towardEye.normalized();
  Eigen::Vector3d r = dir.up.cross(b).normalized();
  Eigen::Vector3d u = b.cross(r);
  if (points.empty()) {
    cam.eye = b * 5;
    cam.up = u;
    return cam;
  }
  // Centre the framing on the screen-space bounding box of the points.
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (const auto& p : points) {
    Eigen::Vector3d q(p.dot(r), p.dot(u), p.dot(b));
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
  }
  Eigen::Vector3d mid = 0.5 * (lo + hi);
  Eigen::Vector3d centre = r * mid.x() + u * mid.y() + b * mid.z();
  double ty = std::tan(fovYDegrees * kPi / 360.0) / margin;
  double tx = ty * aspect;
  double dist = 0;
  for (const auto& p : points) {
    Eigen::Vector3d d = p - centre;
    double x = std::abs(d.dot(r)), y = std::abs(d.dot(u)), z = d.dot(b);
    dist = std::max({dist, z + x / tx, z + y / ty});
  }
  double extent = (hi - lo).norm();
  dist = std::max(dist, 1e-3 * std::max(extent, 1e-9));
  cam.target = centre;
  cam.eye = centre + b * dist;
  cam.up = u;
  cam.nearPlane = std::max(dist - extent * 1.5, dist * 0.02);
  cam.farPlane = dist + extent * 3 + 1e-6;
  return cam;
}

Camera fitCameraLeaving(const std::vector<Eigen::Vector3d>& points, const ViewDirection& dir,
                        double aspect, double reserveRight, double reserveTop, double margin) {
  const double fov = 30;
  double fx = std::clamp(reserveRight, 0.0, 0.5), fy = std::clamp(reserveTop, 0.0, 0.5);
  // Fit into the free region: a narrower field (tan scaled by 1 - fy) at its own aspect, then
  // restore the real field and shift the framing into the free corner.
  double fovFree = 2 * std::atan(std::tan(fov * kPi / 360.0) * (1 - fy)) * 180 / kPi;
  Camera cam = fitCamera(points, dir, aspect * (1 - fx) / (1 - fy), margin, fovFree);
  cam.fovYDegrees = fov;
  cam.shiftX = -fx;
  cam.shiftY = -fy;
  return cam;
}

}  // namespace weft::render
