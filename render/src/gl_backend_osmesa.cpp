// OSMesa (headless Mesa/llvmpipe) implementation of GlBackend, and the glad loader entry point.
// Mesa 22.3: a 3.3 core request returns a 4.5 core context. The window-system buffer is 16x16:
// all drawing goes to framebuffer objects owned by the renderer.
// glad first: it defines __gl_h_ so osmesa.h does not pull in the system gl.h.
#include <glad/gl.h>
#include <GL/osmesa.h>

#include <stdexcept>
#include <vector>

#include "weft/render/gl_backend.hpp"

namespace weft::render {
namespace {

class OsmesaBackend : public GlBackend {
 public:
  OsmesaBackend() {
    const int attribs[] = {OSMESA_FORMAT,
                           OSMESA_RGBA,
                           OSMESA_DEPTH_BITS,
                           24,
                           OSMESA_STENCIL_BITS,
                           0,
                           OSMESA_ACCUM_BITS,
                           0,
                           OSMESA_PROFILE,
                           OSMESA_CORE_PROFILE,
                           OSMESA_CONTEXT_MAJOR_VERSION,
                           3,
                           OSMESA_CONTEXT_MINOR_VERSION,
                           3,
                           0};
    m_context = OSMesaCreateContextAttribs(attribs, nullptr);
    if (!m_context) throw std::runtime_error("OSMesa: cannot create a GL 3.3 core context");
    m_buffer.assign(kSize * kSize * 4, 0);
    makeCurrent();
  }
  ~OsmesaBackend() override {
    if (m_context) OSMesaDestroyContext(m_context);
  }
  void makeCurrent() override {
    if (!OSMesaMakeCurrent(m_context, m_buffer.data(), GL_UNSIGNED_BYTE, kSize, kSize))
      throw std::runtime_error("OSMesa: OSMesaMakeCurrent failed");
  }
  GlProc getProcAddress(const char* name) override {
    return reinterpret_cast<GlProc>(OSMesaGetProcAddress(name));
  }
  std::string name() const override { return "osmesa"; }

 private:
  static constexpr int kSize = 16;
  OSMesaContext m_context = nullptr;
  std::vector<unsigned char> m_buffer;
};

GlBackend* g_loadingBackend = nullptr;
GLADapiproc loadThroughBackend(const char* name) {
  return reinterpret_cast<GLADapiproc>(g_loadingBackend->getProcAddress(name));
}

}  // namespace

std::unique_ptr<GlBackend> createHeadlessBackend() { return std::make_unique<OsmesaBackend>(); }

std::string loadGlFunctions(GlBackend& backend) {
  backend.makeCurrent();
  g_loadingBackend = &backend;
  int version = gladLoadGL(loadThroughBackend);
  g_loadingBackend = nullptr;
  if (version == 0) throw std::runtime_error(backend.name() + ": cannot load GL functions");
  if (GLAD_VERSION_MAJOR(version) * 10 + GLAD_VERSION_MINOR(version) < 33)
    throw std::runtime_error(backend.name() + ": GL 3.3 core or newer needed");
  const char* text = reinterpret_cast<const char*>(glGetString(GL_VERSION));
  return text ? text : "";
}

}  // namespace weft::render
