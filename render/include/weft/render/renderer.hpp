// The GL scene renderer: triangle meshes with per-vertex colours, soft key-light shadows (shadow
// map with PCF), hemisphere ambient light, a fading ground plane that catches the shadow, a
// background gradient, up to 4x MSAA, drawn into framebuffer objects and read back as an Image
// (colour + depth). Translucent meshes are drawn last, without depth writes.
//
// A flat mode (no lighting, no ground, no MSAA, black background) turns per-vertex colours into
// exact ID buffers; the guide uses it to measure how much of a ribbon a camera sees.
// All positions are in world (model) units; the renderer never changes them.
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <vector>

#include "weft/render/camera.hpp"
#include "weft/render/gl_backend.hpp"
#include "weft/render/image.hpp"

namespace weft::render {

struct MeshBuffer {
  std::vector<Eigen::Vector3f> positions;  // #V
  std::vector<Eigen::Vector3f> normals;    // #V, unit
  std::vector<Eigen::Vector4f> colors;     // #V, RGBA in [0, 1] (sRGB)
  std::vector<uint32_t> indices;           // 3 * #T, counter-clockwise seen from outside
  bool translucent = false;                // drawn after the opaque meshes, no depth writes
  bool castsShadow = true;

  size_t triangleCount() const { return indices.size() / 3; }
  // Appends `other` (indices shifted).
  void append(const MeshBuffer& other);
};

struct Scene {
  std::vector<MeshBuffer> meshes;
  bool ground = true;                       // ground plane with the shadow, below the model
  Eigen::Vector3d up = Eigen::Vector3d::UnitY();
};

struct RenderSettings {
  int width = 1920, height = 1080;
  int samples = 4;       // MSAA samples, clamped to what the context offers (Mesa: 4)
  bool shadows = true;
  bool flat = false;     // unlit colours, no ground/background: for ID buffers
  bool readDepth = true; // fill Image::depth
  Eigen::Vector3f backgroundTop{0.97f, 0.97f, 0.98f};
  Eigen::Vector3f backgroundBottom{0.80f, 0.82f, 0.86f};
};

class Renderer {
 public:
  // Loads GL functions through `backend` (which must outlive the renderer) and compiles shaders.
  explicit Renderer(GlBackend& backend);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  Image render(const Scene& scene, const Camera& camera, const RenderSettings& settings);
  const std::string& glVersion() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> m_impl;
};

}  // namespace weft::render
