// `weft gui`: the frame loops and the script runner.
//
// Windowed: GLFW window with a GL 3.3 core context; input through Debian's prebuilt
// imgui_impl_glfw (it makes no GL calls); drawing through ImGuiGlRenderer (glad, loaded from
// glfwGetProcAddress). Headless: an OSMesa context, the UI drawn into a framebuffer object of
// --size pixels; ImGui is fed directly (io.DisplaySize, io.DeltaTime, no mouse, no keys; ImGui
// 1.86 input fields), so scripts drive the widgets through ScriptedWidgets, never through
// synthetic mouse events. While a job runs the headless loop sleeps between frames so the worker
// gets the cores.
#include <glad/gl.h>
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>
#include <backends/imgui_impl_glfw.h>
#include <imgui.h>

#include <cfloat>
#include <chrono>
#include <thread>

#include "gui/gui_app.hpp"
#include "weft/errors.hpp"
#include "weft/file_util.hpp"
#include "weft/render/image.hpp"

namespace weft::gui {
namespace {

// Reads the bound framebuffer (RGBA, bottom row first) into a top-row-first ARGB32 image.
render::Image readFramebuffer(int width, int height) {
  std::vector<unsigned char> raw(size_t(width) * height * 4);
  glPixelStorei(GL_PACK_ALIGNMENT, 4);
  glReadPixels(0, 0, width, height, GL_RGBA, GL_UNSIGNED_BYTE, raw.data());
  render::Image img;
  img.width = width;
  img.height = height;
  img.pixels.resize(size_t(width) * height);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const unsigned char* p = &raw[(size_t(height - 1 - y) * width + x) * 4];
      img.pixels[size_t(y) * width + x] = 0xFF000000u | (uint32_t(p[0]) << 16) | (uint32_t(p[1]) << 8) | p[2];
    }
  return img;
}

// Executes UI.json one action at a time, between frames.
class ScriptRunner {
 public:
  ScriptRunner(std::vector<ScriptAction> actions, std::string file)
      : m_actions(std::move(actions)), m_file(std::move(file)) {}
  bool finished() const { return m_next >= m_actions.size(); }
  // PNG to write after the coming frame ("" = none).
  const std::string& captureAfterFrame() const { return m_capture; }
  // Scripted mouse for the coming frame (click_view): overrides the real/absent mouse when active.
  struct Mouse {
    bool active = false;
    float x = 0, y = 0;
    bool down = false;
  };
  const Mouse& mouse() const { return m_mouse; }

  void beforeFrame(GuiApp& app) {
    m_capture.clear();
    if (finished()) return;
    const ScriptAction& a = m_actions[m_next];
    if (!m_started) {
      m_started = true;
      m_t0 = nowSeconds();
      m_frames = 0;
    }
    ++m_frames;
    m_mouse.active = false;
    if (a.action == "flip_crossing") {
      if (app.busy()) return waitCheck(a, app, 3600);
      try {
        app.flipCrossing(a.fields["id"].get<int>());
      } catch (const InputError& e) {
        throw InputError(m_file, 0, where() + ": " + e.what());
      }
      return advance();
    }
    if (a.action == "click_view") {
      // frame 1 hover, frame 2 press, frame 3 release (once nothing runs: the click flips)
      if (app.busy() && m_frames == 1) {
        m_frames = 0;
        return waitCheck(a, app, 3600);
      }
      m_mouse.active = true;
      m_mouse.x = a.fields["x"].get<float>();
      m_mouse.y = a.fields["y"].get<float>();
      m_mouse.down = m_frames == 2;
      return;
    }
    if (a.action == "dump_state") {
      if (m_frames < 2) return;
      writeFileAtomically(a.str("path"), app.stateJson().dump(1) + "\n");
      return advance();
    }
    if (a.action == "load" || a.action == "load_design" || a.action == "output") {
      if (app.busy()) return waitCheck(a, app, 3600);
      if (a.action == "load") app.loadInputs(a.str("target"), a.str("graph"));
      else if (a.action == "load_design") app.loadDesignFile(a.str("path"));
      else app.setOutputDir(a.str("path"));
      return advance();
    }
    if (a.action == "wait") {
      if (!app.busy() && m_frames > 1) return advance();
      return waitCheck(a, app, a.fields.value("timeout_s", 600.0));
    }
    if (a.action == "screenshot") {
      if (m_frames < 3) return;  // let the layout and the viewport settle
      m_capture = a.str("path");
      return;
    }
    ScriptedWidgets& w = app.widgets();
    if (w.requestLabel().empty() || w.requestLabel() != a.str("label")) {
      if (a.action == "set") w.requestSet(a.str("label"), a.fields["value"]);
      else w.requestClick(a.str("label"));
    }
  }

  void afterFrame(GuiApp& app) {
    std::string failure = app.takeFailure();
    if (!failure.empty()) throw InputError(m_file, 0, where() + ": " + failure);
    if (finished()) return;
    const ScriptAction& a = m_actions[m_next];
    if (a.action == "screenshot") {
      if (!m_capture.empty()) advance();
      return;
    }
    if (a.action == "click_view") {
      if (m_frames == 1) m_clickHit = app.hoveredCrossing();
      if (m_frames < 3) return;
      if (m_clickHit < 0)
        throw InputError(m_file, 0,
                         where() + ": no crossing under pixel (" + a.fields["x"].dump() + ", " + a.fields["y"].dump() +
                             ") (none visible within 10 px in the 3D view)");
      return advance();
    }
    if (a.action != "set" && a.action != "click") return;
    ScriptedWidgets& w = app.widgets();
    switch (w.outcome()) {
      case ScriptedWidgets::Outcome::Done:
        w.clearRequest();
        return advance();
      case ScriptedWidgets::Outcome::Invalid:
        throw InputError(m_file, 0, where() + ": " + w.invalidReason());
      case ScriptedWidgets::Outcome::Unseen:
        if (m_frames >= 3)
          throw InputError(m_file, 0,
                           where() + ": unknown label '" + a.str("label") + "' (no " +
                               (a.action == "click" ? "button" : "widget") + " shows this label)");
        return;
      case ScriptedWidgets::Outcome::Disabled:
        // greyed out while a job runs: wait for it (within the timeout); greyed out when idle
        // (Cancel with nothing running, Run design with nothing loaded): it stays so, fail
        if (app.busy()) return waitCheck(a, app, a.fields.value("timeout_s", 600.0));
        if (m_frames >= 3)
          throw InputError(m_file, 0,
                           where() + ": '" + a.str("label") + "' is disabled (greyed out) in the UI's current " +
                               "state, with no job running; the script cannot " + (a.action == "click" ? "click" : "set") + " it");
        return;
      case ScriptedWidgets::Outcome::Pending:
        return;
    }
  }

 private:
  std::string where() const {
    if (finished()) return "after the last action";
    return "action " + std::to_string(m_actions[m_next].index) + " (" + m_actions[m_next].action + ")";
  }
  void waitCheck(const ScriptAction&, GuiApp& app, double timeout) {
    if (nowSeconds() - m_t0 > timeout)
      throw InputError(m_file, 0,
                       where() + ": still waiting after " + std::to_string((int)timeout) + " s" +
                           (app.busy() ? " (busy: " + app.busyTitle() + ")" : " (widget disabled)"));
  }
  void advance() {
    ++m_next;
    m_started = false;
  }

  std::vector<ScriptAction> m_actions;
  std::string m_file;
  size_t m_next = 0;
  bool m_started = false;
  double m_t0 = 0;
  int m_frames = 0;
  std::string m_capture;
  Mouse m_mouse;
  int m_clickHit = -1;
};

void writeScreenshot(int width, int height, const std::string& path) {
  render::writePng(readFramebuffer(width, height), path);
}

int runHeadless(const GuiArgs& args, std::unique_ptr<ScriptRunner> script) {
  auto backend = render::createHeadlessBackend();
  render::loadGlFunctions(*backend);
  const int W = args.width, H = args.height;
  GLuint fbo = 0, color = 0;
  glGenFramebuffers(1, &fbo);
  glGenRenderbuffers(1, &color);
  glBindRenderbuffer(GL_RENDERBUFFER, color);
  glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, W, H);
  glBindFramebuffer(GL_FRAMEBUFFER, fbo);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, color);
  if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
    throw std::runtime_error("headless GUI: framebuffer incomplete");

  IMGUI_CHECKVERSION();
  ImGui::CreateContext();
  ImGuiIO& io = ImGui::GetIO();
  io.IniFilename = nullptr;
  io.LogFilename = nullptr;
  applyWeftStyle();
  int result = 0;
  {
    ImGuiGlRenderer guiRenderer;
    GuiApp app(*backend);
    double last = nowSeconds();
    int framesAfterScript = 0;
    for (;;) {
      if (script) script->beforeFrame(app);
      double now = nowSeconds();
      io.DisplaySize = ImVec2(float(W), float(H));
      io.DisplayFramebufferScale = ImVec2(1, 1);
      io.DeltaTime = float(std::clamp(now - last, 1e-4, 0.5));
      last = now;
      io.MousePos = ImVec2(-FLT_MAX, -FLT_MAX);
      for (bool& b : io.MouseDown) b = false;
      if (script && script->mouse().active) {
        io.MousePos = ImVec2(script->mouse().x, script->mouse().y);
        io.MouseDown[0] = script->mouse().down;
      }
      io.MouseWheel = 0;
      app.poll();
      ImGui::NewFrame();
      app.widgets().beginFrame();
      app.draw();
      ImGui::Render();
      glBindFramebuffer(GL_FRAMEBUFFER, fbo);
      glViewport(0, 0, W, H);
      glClearColor(0.105f, 0.112f, 0.128f, 1);
      glClear(GL_COLOR_BUFFER_BIT);
      guiRenderer.render(ImGui::GetDrawData(), W, H);
      if (script && !script->captureAfterFrame().empty()) writeScreenshot(W, H, script->captureAfterFrame());
      if (script) script->afterFrame(app);
      bool scriptDone = !script || script->finished();
      if (scriptDone && ++framesAfterScript >= 3) {
        if (!args.screenshot.empty()) writeScreenshot(W, H, args.screenshot);
        break;
      }
      if (app.busy()) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  }
  ImGui::DestroyContext();
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  glDeleteRenderbuffers(1, &color);
  glDeleteFramebuffers(1, &fbo);
  return result;
}

int runWindowed(const GuiArgs& args, std::unique_ptr<ScriptRunner> script) {
  if (!glfwInit())
    throw InputError("weft gui: cannot open a window (no display?); use `weft gui --headless`");
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
  GLFWwindow* window = glfwCreateWindow(args.width, args.height, "weft", nullptr, nullptr);
  if (!window) {
    glfwTerminate();
    throw InputError("weft gui: cannot create an OpenGL 3.3 window; use `weft gui --headless`");
  }
  glfwMakeContextCurrent(window);
  glfwSwapInterval(1);
  render::ExternalBackend backend("glfw", reinterpret_cast<render::GlProcLoader>(glfwGetProcAddress),
                                  [window] { glfwMakeContextCurrent(window); });
  render::loadGlFunctions(backend);

  IMGUI_CHECKVERSION();
  ImGui::CreateContext();
  ImGui::GetIO().IniFilename = nullptr;
  applyWeftStyle();
  ImGui_ImplGlfw_InitForOpenGL(window, true);
  {
    ImGuiGlRenderer guiRenderer;
    GuiApp app(backend);
    int framesAfterScript = 0;
    while (!glfwWindowShouldClose(window)) {
      if (app.busy() || script) glfwWaitEventsTimeout(0.05);
      else glfwWaitEventsTimeout(0.25);
      if (script) script->beforeFrame(app);
      app.poll();
      ImGui_ImplGlfw_NewFrame();
      if (script && script->mouse().active) {
        ImGuiIO& io = ImGui::GetIO();
        io.MousePos = ImVec2(script->mouse().x, script->mouse().y);
        io.MouseDown[0] = script->mouse().down;
      }
      ImGui::NewFrame();
      app.widgets().beginFrame();
      app.draw();
      ImGui::Render();
      int fw = 0, fh = 0;
      glfwGetFramebufferSize(window, &fw, &fh);
      glBindFramebuffer(GL_FRAMEBUFFER, 0);
      glViewport(0, 0, fw, fh);
      glClearColor(0.105f, 0.112f, 0.128f, 1);
      glClear(GL_COLOR_BUFFER_BIT);
      guiRenderer.render(ImGui::GetDrawData(), fw, fh);
      if (script && !script->captureAfterFrame().empty()) writeScreenshot(fw, fh, script->captureAfterFrame());
      if (script) script->afterFrame(app);
      if (script && script->finished() && !args.screenshot.empty() && ++framesAfterScript >= 3) {
        writeScreenshot(fw, fh, args.screenshot);
        break;
      }
      glfwSwapBuffers(window);
    }
  }
  ImGui_ImplGlfw_Shutdown();
  ImGui::DestroyContext();
  glfwDestroyWindow(window);
  glfwTerminate();
  return 0;
}

}  // namespace

int runGui(const GuiArgs& args) {
  std::unique_ptr<ScriptRunner> script;
  if (!args.script.empty()) script = std::make_unique<ScriptRunner>(loadScript(args.script), args.script);
  if (args.headless) return runHeadless(args, std::move(script));
  return runWindowed(args, std::move(script));
}

}  // namespace weft::gui
