// Draws Dear ImGui (1.86) draw lists with OpenGL 3.3 core through weft's glad loader.
//
// Why not the opengl3 backend in Debian's libimgui.a: its built-in loader (imgl3w) resolves GL
// entry points from libGL.so, which is wrong inside an OSMesa context. This renderer calls GL only
// through the glad pointers that weft::render::loadGlFunctions fills from the current backend
// (OSMesa headless, or GLFW's glfwGetProcAddress in a window), so one binary serves both.
// Vertex layout is ImDrawVert (pos, uv, packed RGBA); textures are ImTextureID = GL texture names.
// Invariant: construct and use with the same GL context current; glad already loaded.
#pragma once
#include <imgui.h>

namespace weft::gui {

class ImGuiGlRenderer {
 public:
  ImGuiGlRenderer();  // compiles the shader and uploads the font atlas of the current ImGui context
  ~ImGuiGlRenderer();
  ImGuiGlRenderer(const ImGuiGlRenderer&) = delete;
  ImGuiGlRenderer& operator=(const ImGuiGlRenderer&) = delete;

  // Renders `data` into the currently bound framebuffer of fbWidth x fbHeight pixels.
  void render(const ImDrawData* data, int fbWidth, int fbHeight);

 private:
  unsigned m_program = 0, m_vao = 0, m_vbo = 0, m_ebo = 0, m_fontTexture = 0;
  int m_locTexture = -1, m_locProjection = -1;
};

// A GL texture holding an RGBA image for ImGui::Image (re-uploaded when the size changes).
class GlTexture {
 public:
  GlTexture() = default;
  ~GlTexture();
  GlTexture(const GlTexture&) = delete;
  GlTexture& operator=(const GlTexture&) = delete;
  // `bgra`: width * height pixels, 4 bytes each in B, G, R, A order (cairo ARGB32 on little endian),
  // top row first.
  void upload(const void* bgra, int width, int height);
  ImTextureID id() const { return reinterpret_cast<ImTextureID>(static_cast<intptr_t>(m_texture)); }
  int width() const { return m_width; }
  int height() const { return m_height; }
  bool valid() const { return m_texture != 0 && m_width > 0; }

 private:
  unsigned m_texture = 0;
  int m_width = 0, m_height = 0;
};

}  // namespace weft::gui
