// The desktop UI's 3D viewport: rendering the design through weft::render::Renderer into a
// texture (UI thread, the UI's GL context), orbit/zoom, colour modes, crossing picking on the
// depth image and the over/under flip on click. Angles in degrees.
#include "gui/gui_app.hpp"

#include <imgui.h>
#include <imgui_internal.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include "weft/auto_graph.hpp"
#include "weft/builtin_targets.hpp"
#include "weft/design_edit.hpp"
#include "weft/errors.hpp"
#include "weft/file_util.hpp"
#include "weft/mesh_io.hpp"
#include "weft/render/camera.hpp"
#include "weft/render/render_design.hpp"
#include "weft/resolution.hpp"

#include "gui/gui_widgets.hpp"

namespace weft::gui {

void GuiApp::renderViewport(int width, int height) {
  const double aspect = double(width) / height;
  render::Image img;
  const double t0 = nowSeconds();
  static const render::ColorMode modes[] = {render::ColorMode::Ribbon, render::ColorMode::Distance,
                                            render::ColorMode::Force};
  auto zoomCamera = [&](render::Camera c, double diag) {
    Eigen::Vector3d d = c.eye - c.target;
    double dist = d.norm() / std::max(0.05f, m_zoom);
    c.eye = c.target + d.normalized() * dist;
    c.nearPlane = std::max(dist - diag * 1.5, dist * 0.02);
    c.farPlane = dist + diag * 3;
    return c;
  };
  render::ViewDirection dir = render::orbitView(m_azimuth, m_elevation);
  if (m_design && m_geometry) {
    render::DesignRenderOptions o;
    o.width = width;
    o.height = height;
    o.samples = m_dragging ? 1 : 4;
    o.color = modes[m_colorMode];
    if (o.color == render::ColorMode::Distance && !m_target) o.color = render::ColorMode::Ribbon;
    o.target = m_target.get();
    o.showTarget = m_showTarget && m_target;
    o.ribbonLabels = m_labels;
    o.legend = true;
    o.readDepth = !m_dragging;  // for picking crossings (hidden ones are not pickable)
    std::vector<Eigen::Vector3d> pts = m_geometry->allPoints();
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
    for (auto& p : pts) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
    o.camera = zoomCamera(render::designCamera(*m_geometry, dir, aspect, o.color, o.legend), (hi - lo).norm());
    img = render::renderDesign(*m_renderer, *m_design, o, &m_viewStats);
    m_viewCamera = *o.camera;
    m_viewHasCamera = true;
    m_viewDepth = img.depth;
    m_viewDepthW = img.width;
    m_viewDepthH = img.height;
  } else if (m_target) {
    m_viewHasCamera = false;
    render::Scene scene;
    render::MeshBuffer mesh = render::targetMesh(*m_target, Eigen::Vector4f(0.78f, 0.80f, 0.84f, 1.0f));
    mesh.translucent = false;
    mesh.castsShadow = true;
    scene.meshes.push_back(std::move(mesh));
    std::vector<Eigen::Vector3d> pts;
    for (int i = 0; i < m_target->V.rows(); ++i) pts.push_back(m_target->V.row(i).transpose());
    double diag = boundingBoxDiagonal(m_target->V);
    render::RenderSettings rs;
    rs.width = width;
    rs.height = height;
    rs.samples = m_dragging ? 1 : 4;
    rs.readDepth = false;
    img = m_renderer->render(scene, zoomCamera(render::fitCamera(pts, dir, aspect), diag), rs);
  } else {
    return;
  }
  m_viewTexture.upload(img.pixels.data(), img.width, img.height);
  m_viewMs = 1000 * (nowSeconds() - t0);
  m_viewDirty = false;
}

namespace {
constexpr float kPickRadius = 10.0f;  // pixels
}

int GuiApp::pickCrossing(float vx, float vy, float vw, float vh) const {
  if (!m_design || !m_viewHasCamera || vw < 1 || vh < 1) return -1;
  const int w = (int)vw, h = (int)vh;
  const double tol = m_geometry ? std::max(2 * m_geometry->thickness, 0.3 * m_geometry->meanWidth) : 0.0;
  int best = -1;
  double bestD2 = double(kPickRadius) * kPickRadius;
  for (size_t c = 0; c < m_design->crossings.size(); ++c) {
    Eigen::Vector2d px;
    double depth;
    if (!m_viewCamera.project(m_design->crossings[c].position, w, h, px, depth)) continue;
    double d2 = (px - Eigen::Vector2d(vx, vy)).squaredNorm();
    if (d2 > bestD2) continue;
    // visible: the rendered surface around it is not much nearer than the crossing itself
    if (!m_viewDepth.empty() && m_viewDepthW > 2 && m_viewDepthH > 2) {
      int x = (int)std::floor(px.x() * m_viewDepthW / vw), y = (int)std::floor(px.y() * m_viewDepthH / vh);
      if (x < 1 || y < 1 || x >= m_viewDepthW - 1 || y >= m_viewDepthH - 1) continue;
      double pointDist = m_viewCamera.linearDepth(depth), farthest = 0;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          float d = m_viewDepth[size_t(y + dy) * m_viewDepthW + (x + dx)];
          farthest = std::max(farthest, d >= 1.0f ? 1e300 : m_viewCamera.linearDepth(d));
        }
      if (farthest < pointDist - tol) continue;
    }
    best = (int)c;
    bestD2 = d2;
  }
  return best;
}

void GuiApp::drawViewPanel(const ImVec2& size) {
  ImGui::BeginChild("##view", size, true, ImGuiWindowFlags_NoScrollbar | ImGuiWindowFlags_NoScrollWithMouse);
  // toolbar
  ImGui::AlignTextToFramePadding();
  if (g_boldFont) ImGui::PushFont(g_boldFont);
  ImGui::TextUnformatted("View");
  if (g_boldFont) ImGui::PopFont();
  ImGui::SameLine(0, 16);
  static const std::vector<std::string> colorModes = {"Ribbon", "Distance", "Force"};
  ImGui::SetNextItemWidth(120);
  if (m_widgets.combo("Colour", &m_colorMode, colorModes)) m_viewDirty = true;
  ImGui::SameLine();
  if (m_widgets.checkbox("Show target", &m_showTarget)) m_viewDirty = true;
  ImGui::SameLine();
  if (m_widgets.checkbox("Labels", &m_labels)) m_viewDirty = true;
  ImGui::SameLine(0, 16);
  struct Named {
    const char* name;
    float az, el;
  };
  for (const Named& v : {Named{"Front", 0, 0}, Named{"Side", 90, 0}, Named{"Top", 0, 89}, Named{"Iso", 45, 30}}) {
    if (m_widgets.button(v.name)) {
      m_azimuth = v.az;
      m_elevation = v.el;
      m_zoom = 1;
      m_viewDirty = true;
    }
    ImGui::SameLine();
  }
  // the orbit sliders wrap to a second row when the view is narrow
  if (ImGui::GetContentRegionAvail().x > 470) ImGui::SameLine(0, 16);
  else ImGui::NewLine();
  ImGui::SetNextItemWidth(110);
  if (m_widgets.sliderFloat("Azimuth", &m_azimuth, -180, 180, "%.0f deg")) m_viewDirty = true;
  ImGui::SameLine();
  ImGui::SetNextItemWidth(100);
  if (m_widgets.sliderFloat("Elevation", &m_elevation, -89, 89, "%.0f deg")) m_viewDirty = true;
  ImGui::SameLine();
  ImGui::SetNextItemWidth(90);
  if (m_widgets.sliderFloat("Zoom", &m_zoom, 0.3f, 6.0f, "%.2fx")) m_viewDirty = true;
  // over/under: flips of the current design
  const bool editable = m_design && designIsEditable(*m_design);
  if (m_widgets.button("Flip separating crossings", !busy() && editable)) startFlipSeparating();
  helpMarker("Greedy flipping (the design's flip stage): flip the most separating crossing, re-solve, keep the flip "
             "only if the total separation force drops; repeat.");
  ImGui::SameLine();
  if (m_widgets.button("Undo flip", !busy() && m_undoDesign != nullptr)) undoFlip();
  helpMarker("Restore the design from before the last flip.");
  ImGui::SameLine(0, 14);
  {
    std::string line;
    if (!m_design) line = "";
    else if (!editable) line = "Run stage I to flip crossings by clicking them.";
    else if (m_hasLastFlip) {
      std::string ids;
      for (int c : m_lastFlip.crossings) ids += (ids.empty() ? "#" : ", #") + std::to_string(c);
      if (ids.empty()) ids = "nothing flipped";
      line = "Last flip " + ids + ": " + (m_lastFlip.converged ? "converged" : "NOT converged") + ", sim_fit " +
             fmt("%.4f", m_lastFlip.simFitBefore) + " -> " + fmt("%.4f", m_lastFlip.simFitAfter) + ", separating " +
             std::to_string(m_lastFlip.separatingBefore) + " -> " + std::to_string(m_lastFlip.separatingAfter);
    } else
      line = "Click a crossing to flip its over/under (Colour: Force shows the separating ones).";
    ImGui::AlignTextToFramePadding();
    ImGui::TextColored(m_hasLastFlip && !m_lastFlip.converged ? kWarn : kMuted, "%s", line.c_str());
  }

  ImVec2 avail = ImGui::GetContentRegionAvail();
  avail.x = std::max(avail.x, 64.0f);
  avail.y = std::max(avail.y, 64.0f);
  ImVec2 p0 = ImGui::GetCursorScreenPos();
  m_viewPos = p0;
  m_viewSize = avail;
  const bool released = ImGui::InvisibleButton("##viewport", avail);
  const bool hovered = ImGui::IsItemHovered(), active = ImGui::IsItemActive();
  if (ImGui::IsItemActivated()) m_pressDragged = false;
  ImGuiIO& io = ImGui::GetIO();
  bool wasDragging = m_dragging;
  m_dragging = active && (io.MouseDelta.x != 0 || io.MouseDelta.y != 0 || m_dragging) && ImGui::IsMouseDragging(0);
  if (m_dragging) m_pressDragged = true;
  // crossing under the mouse (not while orbiting); a click (press and release without orbiting) flips it
  m_hoverCrossing = -1;
  if (hovered && !m_dragging && m_design && m_viewTexture.valid())
    m_hoverCrossing = pickCrossing(io.MousePos.x - p0.x, io.MousePos.y - p0.y, avail.x, avail.y);
  if (released && !m_pressDragged && m_hoverCrossing >= 0) {
    m_selectedCrossing = m_hoverCrossing;
    if (busy()) log(1, "busy: wait for " + busyTitle() + " to finish before flipping");
    else if (!designIsEditable(*m_design)) log(1, "run stage I first: a topology design has no equilibrium to re-solve");
    else startFlip({m_design->crossings[m_hoverCrossing].id});
  }
  if (m_dragging) {
    m_azimuth = std::fmod(m_azimuth - io.MouseDelta.x * 0.4f + 540.0f, 360.0f) - 180.0f;
    m_elevation = std::clamp(m_elevation + io.MouseDelta.y * 0.4f, -89.0f, 89.0f);
    m_viewDirty = true;
  }
  if (wasDragging && !m_dragging) m_viewDirty = true;  // full quality after the drag
  if (hovered && io.MouseWheel != 0) {
    m_zoom = std::clamp(m_zoom * std::pow(1.12f, io.MouseWheel), 0.3f, 6.0f);
    m_viewDirty = true;
  }
  if (hovered && m_hoverCrossing < 0 && ImGui::IsMouseDoubleClicked(0)) {
    m_zoom = 1;
    m_viewDirty = true;
  }
  const float scale = m_dragging ? 0.5f : 1.0f;
  int w = std::max(16, int(avail.x * scale)), h = std::max(16, int(avail.y * scale));
  if ((m_design || m_target) && (m_viewDirty || w != m_viewTexture.width() || h != m_viewTexture.height()))
    renderViewport(w, h);
  ImDrawList* dl = ImGui::GetWindowDrawList();
  ImVec2 p1(p0.x + avail.x, p0.y + avail.y);
  if ((m_design || m_target) && m_viewTexture.valid()) {
    dl->AddImage(m_viewTexture.id(), p0, p1);
  } else {
    dl->AddRectFilledMultiColor(p0, p1, IM_COL32(52, 56, 64, 255), IM_COL32(52, 56, 64, 255),
                                IM_COL32(30, 32, 37, 255), IM_COL32(30, 32, 37, 255));
    const char* msg = "No model yet: load a target and a graph, or use the built-in target.";
    ImVec2 ts = ImGui::CalcTextSize(msg);
    dl->AddText(ImVec2(p0.x + (avail.x - ts.x) * 0.5f, p0.y + (avail.y - ts.y) * 0.5f),
                ImGui::GetColorU32(kMuted), msg);
  }
  // hovered / selected crossing rings, and what the hovered one is
  if (m_design && m_viewHasCamera && !m_dragging) {
    auto ring = [&](int c, ImU32 col, float r) {
      Eigen::Vector2d px;
      double depth;
      if (c < 0 || c >= (int)m_design->crossings.size()) return;
      if (!m_viewCamera.project(m_design->crossings[c].position, (int)avail.x, (int)avail.y, px, depth)) return;
      ImVec2 at(p0.x + float(px.x()), p0.y + float(px.y()));
      dl->AddCircle(at, r + 1.5f, IM_COL32(0, 0, 0, 200), 24, 4.0f);
      dl->AddCircle(at, r, col, 24, 2.0f);
    };
    ring(m_selectedCrossing, ImGui::GetColorU32(kAccent), 9);
    ring(m_hoverCrossing, IM_COL32(255, 255, 255, 255), 12);
    if (m_hoverCrossing >= 0) {
      const DesignCrossing& c = m_design->crossings[m_hoverCrossing];
      ImGui::BeginTooltip();
      ImGui::Text("Crossing %d: %s", c.id, overUnderText(*m_design, m_hoverCrossing).c_str());
      if (c.separationForce != 0)
        ImGui::TextColored(c.separationForce > 0 ? kWarn : kMuted, "separation force f_n %.3g (%s)", c.separationForce,
                           c.separationForce > 0 ? "pulling apart" : "pressed together");
      else
        ImGui::TextColored(kMuted, "separation force: not computed (boundary crossing or topology design)");
      ImGui::TextColored(kMuted, "%s", designIsEditable(*m_design) ? "click: flip over/under and re-solve"
                                                                  : "run stage I to flip crossings");
      ImGui::EndTooltip();
    }
  }
  if (m_design || m_target) {
    char info[160];
    std::snprintf(info, sizeof info, "drag: orbit   wheel: zoom   click a crossing: flip   double-click: reset   |   %.0f ms",
                  m_viewMs);
    ImVec2 ts = ImGui::CalcTextSize(info);
    dl->AddText(ImVec2(p1.x - ts.x - 10, p0.y + 8), IM_COL32(70, 74, 82, 255), info);
  }
  ImGui::EndChild();
}

}  // namespace weft::gui
