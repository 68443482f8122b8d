// GL 3.3 core implementation of Renderer (see renderer.hpp). Passes per frame:
//   1. shadow map: depth of shadow-casting meshes from the key light (orthographic, 2048^2),
//   2. background gradient (full-screen triangle), ground plane (alpha-faded disc, shadow only),
//   3. opaque meshes (Blinn-Phong key light with 5x5 PCF shadows, hemisphere ambient, camera fill),
//   4. translucent meshes (depth test, no depth write, both faces),
//   5. MSAA resolve (colour and depth blits) and read-back into an Image (ARGB32, top row first).
// Lighting is done in linear space and written back as sRGB (gamma 2.2 approximation).
#include <glad/gl.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "weft/render/renderer.hpp"

namespace weft::render {

void MeshBuffer::append(const MeshBuffer& other) {
  uint32_t base = static_cast<uint32_t>(positions.size());
  positions.insert(positions.end(), other.positions.begin(), other.positions.end());
  normals.insert(normals.end(), other.normals.begin(), other.normals.end());
  colors.insert(colors.end(), other.colors.begin(), other.colors.end());
  indices.reserve(indices.size() + other.indices.size());
  for (uint32_t i : other.indices) indices.push_back(i + base);
}

namespace {

const char* kMainVs = R"(#version 330 core
layout(location = 0) in vec3 aPos;
layout(location = 1) in vec3 aNormal;
layout(location = 2) in vec4 aColor;
uniform mat4 uViewProj;
uniform mat4 uLightViewProj;
out vec3 vPos;
out vec3 vNormal;
out vec4 vColor;
out vec4 vLightPos;
void main() {
  vPos = aPos;
  vNormal = aNormal;
  vColor = aColor;
  vLightPos = uLightViewProj * vec4(aPos, 1.0);
  gl_Position = uViewProj * vec4(aPos, 1.0);
}
)";

const char* kMainFs = R"(#version 330 core
in vec3 vPos;
in vec3 vNormal;
in vec4 vColor;
in vec4 vLightPos;
uniform int uMode;            // 0 lit, 1 flat, 2 ground
uniform vec3 uEye;
uniform vec3 uLightDir;       // towards the light
uniform vec3 uUp;
uniform sampler2DShadow uShadowMap;
uniform float uShadowTexel;
uniform int uUseShadow;
uniform vec3 uGroundCentre;
uniform float uGroundRadius;
uniform vec3 uGroundColor;
out vec4 fragColor;

float shadowFactor() {
  if (uUseShadow == 0) return 1.0;
  vec3 p = vLightPos.xyz / vLightPos.w * 0.5 + 0.5;
  if (p.x < 0.0 || p.x > 1.0 || p.y < 0.0 || p.y > 1.0 || p.z > 1.0) return 1.0;
  // 3x3 taps of hardware 2x2 PCF (bilinear comparison), 2 texels apart: a soft penumbra.
  float sum = 0.0;
  for (int i = -1; i <= 1; ++i)
    for (int j = -1; j <= 1; ++j)
      sum += texture(uShadowMap, vec3(p.xy + vec2(i, j) * uShadowTexel * 2.0, p.z));
  return sum / 9.0;
}

// Gamma 2 instead of 2.2: pow() is costly on llvmpipe and the difference is invisible here.
vec3 toLinear(vec3 c) { return c * c; }
vec3 toSrgb(vec3 c) { return sqrt(clamp(c, 0.0, 1.0)); }

void main() {
  if (uMode == 1) { fragColor = vColor; return; }
  float sh = shadowFactor();
  if (uMode == 2) {
    float r = length(vPos - uGroundCentre) / uGroundRadius;
    float fade = 1.0 - smoothstep(0.35, 1.0, r);
    float dark = (1.0 - sh) * 0.45;
    fragColor = vec4(uGroundColor * (1.0 - dark), fade * (0.55 + 0.45 * dark / 0.45));
    return;
  }
  vec3 n = normalize(vNormal);
  vec3 v = normalize(uEye - vPos);
  if (dot(n, v) < 0.0) n = -n;
  vec3 base = toLinear(vColor.rgb);
  vec3 l = normalize(uLightDir);
  float key = max(dot(n, l), 0.0) * sh;
  float hemi = 0.5 + 0.5 * dot(n, normalize(uUp));
  vec3 ambient = mix(vec3(0.30, 0.29, 0.28), vec3(0.55, 0.57, 0.62), hemi);
  float fill = max(dot(n, v), 0.0);
  vec3 h = normalize(l + v);
  float spec = pow(max(dot(n, h), 0.0), 40.0) * 0.18 * sh;
  vec3 lit = base * (ambient * 0.9 + vec3(1.0, 0.98, 0.94) * key * 0.85 + 0.18 * fill) + spec;
  fragColor = vec4(toSrgb(lit), vColor.a);
}
)";

const char* kDepthVs = R"(#version 330 core
layout(location = 0) in vec3 aPos;
uniform mat4 uLightViewProj;
void main() { gl_Position = uLightViewProj * vec4(aPos, 1.0); }
)";
const char* kDepthFs = R"(#version 330 core
void main() {}
)";

const char* kBackgroundVs = R"(#version 330 core
out float vT;
void main() {
  vec2 p = vec2((gl_VertexID == 1) ? 3.0 : -1.0, (gl_VertexID == 2) ? 3.0 : -1.0);
  vT = p.y * 0.5 + 0.5;
  gl_Position = vec4(p, 1.0, 1.0);
}
)";
const char* kBackgroundFs = R"(#version 330 core
in float vT;
uniform vec3 uTop;
uniform vec3 uBottom;
out vec4 fragColor;
void main() { fragColor = vec4(mix(uBottom, uTop, clamp(vT, 0.0, 1.0)), 1.0); }
)";

GLuint compileShader(GLenum type, const char* source) {
  GLuint s = glCreateShader(type);
  glShaderSource(s, 1, &source, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[2048];
    glGetShaderInfoLog(s, sizeof log, nullptr, log);
    throw std::runtime_error(std::string("GL shader: ") + log);
  }
  return s;
}

GLuint linkProgram(const char* vs, const char* fs) {
  GLuint v = compileShader(GL_VERTEX_SHADER, vs), f = compileShader(GL_FRAGMENT_SHADER, fs);
  GLuint p = glCreateProgram();
  glAttachShader(p, v);
  glAttachShader(p, f);
  glLinkProgram(p);
  glDeleteShader(v);
  glDeleteShader(f);
  GLint ok = 0;
  glGetProgramiv(p, GL_LINK_STATUS, &ok);
  if (!ok) {
    char log[2048];
    glGetProgramInfoLog(p, sizeof log, nullptr, log);
    throw std::runtime_error(std::string("GL program: ") + log);
  }
  return p;
}

void setMatrix(GLuint program, const char* name, const Eigen::Matrix4d& m) {
  Eigen::Matrix4f f = m.cast<float>();
  glUniformMatrix4fv(glGetUniformLocation(program, name), 1, GL_FALSE, f.data());
}
void setVec3(GLuint program, const char* name, const Eigen::Vector3d& v) {
  glUniform3f(glGetUniformLocation(program, name), float(v.x()), float(v.y()), float(v.z()));
}

Eigen::Matrix4d lookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
                       const Eigen::Vector3d& upHint) {
  Camera c;
  c.eye = eye;
  c.target = target;
  c.up = upHint;
  return c.view();
}

Eigen::Matrix4d ortho(double halfW, double halfH, double n, double f) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m(0, 0) = 1 / halfW;
  m(1, 1) = 1 / halfH;
  m(2, 2) = -2 / (f - n);
  m(2, 3) = -(f + n) / (f - n);
  return m;
}

struct GpuMesh {
  GLuint vao = 0, vbo[3] = {0, 0, 0}, ebo = 0;
  GLsizei count = 0;
  void upload(const MeshBuffer& m) {
    glGenVertexArrays(1, &vao);
    glBindVertexArray(vao);
    glGenBuffers(3, vbo);
    glGenBuffers(1, &ebo);
    glBindBuffer(GL_ARRAY_BUFFER, vbo[0]);
    glBufferData(GL_ARRAY_BUFFER, m.positions.size() * sizeof(Eigen::Vector3f), m.positions.data(),
                 GL_STATIC_DRAW);
    glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, sizeof(Eigen::Vector3f), nullptr);
    glEnableVertexAttribArray(0);
    glBindBuffer(GL_ARRAY_BUFFER, vbo[1]);
    glBufferData(GL_ARRAY_BUFFER, m.normals.size() * sizeof(Eigen::Vector3f), m.normals.data(),
                 GL_STATIC_DRAW);
    glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, sizeof(Eigen::Vector3f), nullptr);
    glEnableVertexAttribArray(1);
    glBindBuffer(GL_ARRAY_BUFFER, vbo[2]);
    glBufferData(GL_ARRAY_BUFFER, m.colors.size() * sizeof(Eigen::Vector4f), m.colors.data(),
                 GL_STATIC_DRAW);
    glVertexAttribPointer(2, 4, GL_FLOAT, GL_FALSE, sizeof(Eigen::Vector4f), nullptr);
    glEnableVertexAttribArray(2);
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, ebo);
    glBufferData(GL_ELEMENT_ARRAY_BUFFER, m.indices.size() * sizeof(uint32_t), m.indices.data(),
                 GL_STATIC_DRAW);
    count = static_cast<GLsizei>(m.indices.size());
    glBindVertexArray(0);
  }
  void draw() const {
    glBindVertexArray(vao);
    glDrawElements(GL_TRIANGLES, count, GL_UNSIGNED_INT, nullptr);
  }
  void release() {
    if (vao) glDeleteVertexArrays(1, &vao);
    glDeleteBuffers(3, vbo);
    if (ebo) glDeleteBuffers(1, &ebo);
    vao = ebo = 0;
  }
};

}  // namespace

// A multisampled framebuffer and its single-sample resolve target. Allocating renderbuffers is
// expensive on llvmpipe (about 0.5 s at 1080p), so targets are kept for reuse between frames.
struct RenderTarget {
  int width = 0, height = 0, samples = 0;
  GLuint fbo[2] = {0, 0}, color[2] = {0, 0}, depth[2] = {0, 0};
  long lastUse = 0;
  void create(int w, int h, int s) {
    width = w, height = h, samples = s;
    glGenFramebuffers(2, fbo);
    glGenRenderbuffers(2, color);
    glGenRenderbuffers(2, depth);
    for (int k = 0; k < 2; ++k) {
      int n = k == 0 ? s : 0;
      glBindRenderbuffer(GL_RENDERBUFFER, color[k]);
      glRenderbufferStorageMultisample(GL_RENDERBUFFER, n, GL_RGBA8, w, h);
      glBindRenderbuffer(GL_RENDERBUFFER, depth[k]);
      glRenderbufferStorageMultisample(GL_RENDERBUFFER, n, GL_DEPTH_COMPONENT24, w, h);
      glBindFramebuffer(GL_FRAMEBUFFER, fbo[k]);
      glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, color[k]);
      glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth[k]);
      if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
        throw std::runtime_error("GL: incomplete framebuffer (" + std::to_string(w) + "x" +
                                 std::to_string(h) + ")");
    }
  }
  void release() {
    glDeleteFramebuffers(2, fbo);
    glDeleteRenderbuffers(2, color);
    glDeleteRenderbuffers(2, depth);
  }
};

struct Renderer::Impl {
  std::vector<RenderTarget> targets;  // at most 3, least recently used replaced
  long frame = 0;
  RenderTarget& target(int w, int h, int s) {
    ++frame;
    for (auto& t : targets)
      if (t.width == w && t.height == h && t.samples == s) {
        t.lastUse = frame;
        return t;
      }
    if (targets.size() >= 3) {
      auto oldest = std::min_element(targets.begin(), targets.end(),
                                     [](const RenderTarget& a, const RenderTarget& b) { return a.lastUse < b.lastUse; });
      oldest->release();
      targets.erase(oldest);
    }
    targets.emplace_back();
    targets.back().create(w, h, s);
    targets.back().lastUse = frame;
    return targets.back();
  }
  GlBackend* backend = nullptr;
  std::string version;
  GLuint mainProgram = 0, depthProgram = 0, backgroundProgram = 0;
  GLuint emptyVao = 0;
  GLuint shadowFbo = 0, shadowTex = 0;
  int shadowSize = 2048;
  GLint maxSamples = 1;
};

Renderer::Renderer(GlBackend& backend) : m_impl(std::make_unique<Impl>()) {
  m_impl->backend = &backend;
  m_impl->version = loadGlFunctions(backend);
  m_impl->mainProgram = linkProgram(kMainVs, kMainFs);
  m_impl->depthProgram = linkProgram(kDepthVs, kDepthFs);
  m_impl->backgroundProgram = linkProgram(kBackgroundVs, kBackgroundFs);
  glGenVertexArrays(1, &m_impl->emptyVao);
  glGetIntegerv(GL_MAX_SAMPLES, &m_impl->maxSamples);
  // Shadow map: depth texture with hardware comparison (sampler2DShadow, bilinear PCF).
  glGenTextures(1, &m_impl->shadowTex);
  glBindTexture(GL_TEXTURE_2D, m_impl->shadowTex);
  glTexImage2D(GL_TEXTURE_2D, 0, GL_DEPTH_COMPONENT24, m_impl->shadowSize, m_impl->shadowSize, 0,
               GL_DEPTH_COMPONENT, GL_FLOAT, nullptr);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_COMPARE_MODE, GL_COMPARE_REF_TO_TEXTURE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_COMPARE_FUNC, GL_LEQUAL);
  glGenFramebuffers(1, &m_impl->shadowFbo);
  glBindFramebuffer(GL_FRAMEBUFFER, m_impl->shadowFbo);
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_TEXTURE_2D, m_impl->shadowTex, 0);
  glDrawBuffer(GL_NONE);
  glReadBuffer(GL_NONE);
  if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
    throw std::runtime_error("GL: incomplete shadow framebuffer");
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
}

Renderer::~Renderer() {
  if (!m_impl) return;
  m_impl->backend->makeCurrent();
  glDeleteProgram(m_impl->mainProgram);
  glDeleteProgram(m_impl->depthProgram);
  glDeleteProgram(m_impl->backgroundProgram);
  glDeleteVertexArrays(1, &m_impl->emptyVao);
  glDeleteFramebuffers(1, &m_impl->shadowFbo);
  glDeleteTextures(1, &m_impl->shadowTex);
  for (auto& t : m_impl->targets) t.release();
}

const std::string& Renderer::glVersion() const { return m_impl->version; }

Image Renderer::render(const Scene& scene, const Camera& camera, const RenderSettings& settings) {
  Impl& r = *m_impl;
  r.backend->makeCurrent();
  const int w = settings.width, h = settings.height;
  if (w <= 0 || h <= 0) throw std::invalid_argument("render: image size must be positive");
  int samples = settings.flat ? 1 : std::clamp(settings.samples, 1, std::max(1, int(r.maxSamples)));

  // Scene bounds (for the light frustum and the ground plane).
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  bool any = false;
  for (const auto& m : scene.meshes)
    for (const auto& p : m.positions) {
      lo = lo.cwiseMin(p.cast<double>());
      hi = hi.cwiseMax(p.cast<double>());
      any = true;
    }
  if (!any) lo = hi = camera.target;
  Eigen::Vector3d centre = 0.5 * (lo + hi);
  double radius = std::max(0.5 * (hi - lo).norm(), 1e-6);
  Eigen::Vector3d up = scene.up.normalized();
  double groundHeight = 1e300;
  for (const auto& m : scene.meshes)
    if (!m.translucent)
      for (const auto& p : m.positions) groundHeight = std::min(groundHeight, p.cast<double>().dot(up));
  if (groundHeight > 1e299) groundHeight = centre.dot(up) - radius;
  groundHeight -= 0.03 * radius;
  Eigen::Vector3d groundCentre = centre + up * (groundHeight - centre.dot(up));
  double groundRadius = 2.2 * radius;

  // Key light: above, to the left of and behind the camera.
  Eigen::Vector3d back = camera.eye - camera.target;
  Eigen::Vector3d backFlat = back - up * back.dot(up);
  if (backFlat.norm() < 1e-9 * std::max(1.0, back.norm())) backFlat = -camera.up;  // top view
  backFlat.normalize();
  Eigen::Vector3d right = up.cross(backFlat).normalized();
  Eigen::Vector3d lightDir = (1.8 * up - 0.55 * right + 0.7 * backFlat).normalized();
  double lightRadius = std::max(radius, groundRadius * 0.9);
  Eigen::Matrix4d lightView = lookAt(centre + lightDir * 3 * lightRadius, centre,
                                     std::abs(lightDir.dot(up)) > 0.99 ? backFlat : up);
  Eigen::Matrix4d lightProj = ortho(lightRadius, lightRadius, lightRadius * 0.5, lightRadius * 5.5);
  Eigen::Matrix4d lightViewProj = lightProj * lightView;

  std::vector<GpuMesh> gpu(scene.meshes.size());
  for (size_t i = 0; i < scene.meshes.size(); ++i) gpu[i].upload(scene.meshes[i]);
  MeshBuffer groundMesh;
  // No ground when looking from below it (it would hide the model).
  if (scene.ground && !settings.flat && camera.eye.dot(up) > groundHeight + 0.05 * radius) {
    // A 32-gon disc (the fragment shader fades it out towards the rim).
    Eigen::Vector3d a = backFlat.cross(up).normalized(), b = up.cross(a);
    groundMesh.positions.push_back(groundCentre.cast<float>());
    groundMesh.normals.push_back(up.cast<float>());
    groundMesh.colors.emplace_back(1, 1, 1, 1);
    const int kSides = 32;
    for (int k = 0; k < kSides; ++k) {
      double t = 2 * 3.14159265358979323846 * k / kSides;
      double rr = groundRadius / std::cos(3.14159265358979323846 / kSides);
      groundMesh.positions.push_back((groundCentre + rr * (std::cos(t) * a + std::sin(t) * b)).cast<float>());
      groundMesh.normals.push_back(up.cast<float>());
      groundMesh.colors.emplace_back(1, 1, 1, 1);
      groundMesh.indices.insert(groundMesh.indices.end(),
                                {0u, uint32_t(1 + k), uint32_t(1 + (k + 1) % kSides)});
    }
  }
  GpuMesh groundGpu;
  if (!groundMesh.positions.empty()) groundGpu.upload(groundMesh);

  bool useShadow = settings.shadows && !settings.flat;
  if (useShadow) {
    glBindFramebuffer(GL_FRAMEBUFFER, r.shadowFbo);
    glViewport(0, 0, r.shadowSize, r.shadowSize);
    glEnable(GL_DEPTH_TEST);
    glDepthMask(GL_TRUE);
    glClear(GL_DEPTH_BUFFER_BIT);
    glEnable(GL_POLYGON_OFFSET_FILL);
    glPolygonOffset(2.0f, 4.0f);
    glUseProgram(r.depthProgram);
    setMatrix(r.depthProgram, "uLightViewProj", lightViewProj);
    for (size_t i = 0; i < gpu.size(); ++i)
      if (scene.meshes[i].castsShadow && !scene.meshes[i].translucent) gpu[i].draw();
    glDisable(GL_POLYGON_OFFSET_FILL);
  }

  RenderTarget& target = r.target(w, h, samples);
  const GLuint* fbo = target.fbo;
  glBindFramebuffer(GL_FRAMEBUFFER, fbo[0]);
  glViewport(0, 0, w, h);
  glDepthMask(GL_TRUE);
  glClearColor(0, 0, 0, settings.flat ? 0.0f : 1.0f);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  if (!settings.flat) {
    glDisable(GL_DEPTH_TEST);
    glUseProgram(r.backgroundProgram);
    setVec3(r.backgroundProgram, "uTop", settings.backgroundTop.cast<double>());
    setVec3(r.backgroundProgram, "uBottom", settings.backgroundBottom.cast<double>());
    glBindVertexArray(r.emptyVao);
    glDrawArrays(GL_TRIANGLES, 0, 3);
  }

  Eigen::Matrix4d viewProj = camera.projection(double(w) / h) * camera.view();
  GLuint p = r.mainProgram;
  glUseProgram(p);
  setMatrix(p, "uViewProj", viewProj);
  setMatrix(p, "uLightViewProj", lightViewProj);
  setVec3(p, "uEye", camera.eye);
  setVec3(p, "uLightDir", lightDir);
  setVec3(p, "uUp", up);
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_2D, r.shadowTex);
  glUniform1i(glGetUniformLocation(p, "uShadowMap"), 0);
  glUniform1f(glGetUniformLocation(p, "uShadowTexel"), 1.0f / r.shadowSize);
  glUniform1i(glGetUniformLocation(p, "uUseShadow"), useShadow ? 1 : 0);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);

  glUniform1i(glGetUniformLocation(p, "uMode"), settings.flat ? 1 : 0);
  glEnable(GL_CULL_FACE);
  glCullFace(GL_BACK);
  for (size_t i = 0; i < gpu.size(); ++i)
    if (!scene.meshes[i].translucent) gpu[i].draw();
  glDisable(GL_CULL_FACE);
  if (!groundMesh.positions.empty()) {
    glUniform1i(glGetUniformLocation(p, "uMode"), 2);
    setVec3(p, "uGroundCentre", groundCentre);
    glUniform1f(glGetUniformLocation(p, "uGroundRadius"), float(groundRadius));
    setVec3(p, "uGroundColor", settings.backgroundBottom.cast<double>() * 0.98);
    glEnable(GL_BLEND);
    glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
    glDepthMask(GL_FALSE);  // drawn after the model, so the depth test skips what it hides
    groundGpu.draw();
    glDepthMask(GL_TRUE);
    glDisable(GL_BLEND);
    glUniform1i(glGetUniformLocation(p, "uMode"), 0);
  }
  glEnable(GL_BLEND);
  glBlendFuncSeparate(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA, GL_ZERO, GL_ONE);
  glDepthMask(GL_FALSE);
  for (size_t i = 0; i < gpu.size(); ++i)
    if (scene.meshes[i].translucent) gpu[i].draw();
  glDepthMask(GL_TRUE);
  glDisable(GL_BLEND);

  // Resolve and read back.
  glBindFramebuffer(GL_READ_FRAMEBUFFER, fbo[0]);
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, fbo[1]);
  glBlitFramebuffer(0, 0, w, h, 0, 0, w, h, GL_COLOR_BUFFER_BIT, GL_NEAREST);
  if (settings.readDepth) glBlitFramebuffer(0, 0, w, h, 0, 0, w, h, GL_DEPTH_BUFFER_BIT, GL_NEAREST);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, fbo[1]);
  Image img;
  img.width = w;
  img.height = h;
  // RGBA bytes (the renderbuffer's own layout: llvmpipe's fast path), swizzled and flipped here.
  std::vector<uint8_t> raw(size_t(w) * h * 4);
  glPixelStorei(GL_PACK_ALIGNMENT, 4);
  glReadPixels(0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, raw.data());
  img.pixels.resize(size_t(w) * h);
  const uint32_t opaque = settings.flat ? 0u : 0xff000000u;
  for (int y = 0; y < h; ++y) {
    const uint8_t* src = raw.data() + size_t(h - 1 - y) * w * 4;
    uint32_t* dst = img.pixels.data() + size_t(y) * w;
    for (int x = 0; x < w; ++x, src += 4)
      dst[x] = (uint32_t(src[3]) << 24 | uint32_t(src[0]) << 16 | uint32_t(src[1]) << 8 | src[2]) | opaque;
  }
  if (settings.readDepth) {
    std::vector<uint32_t> d(size_t(w) * h);
    glReadPixels(0, 0, w, h, GL_DEPTH_COMPONENT, GL_UNSIGNED_INT, d.data());
    img.depth.resize(d.size());
    const double scale = 1.0 / 4294967295.0;
    for (int y = 0; y < h; ++y) {
      const uint32_t* src = d.data() + size_t(h - 1 - y) * w;
      float* dst = img.depth.data() + size_t(y) * w;
      for (int x = 0; x < w; ++x) dst[x] = static_cast<float>(src[x] * scale);
    }
  }
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  for (auto& g : gpu) g.release();
  groundGpu.release();
  return img;
}

}  // namespace weft::render
