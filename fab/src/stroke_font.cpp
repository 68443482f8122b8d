// Single-stroke label text (see weft/fab/stroke_font.hpp): parses the Hershey .jhf data embedded
// at configure time and lays glyphs out like the filled cairo text of output_cairo.cpp.
//
// .jhf format (one glyph per record, ASCII 32..126 in order in futural.jhf): columns 0-4 the
// glyph number, 5-7 the number of coordinate pairs including the first, then pairs of
// characters, each coordinate = char - 'R'; the first pair is the left and right side bearing,
// " R" lifts the pen. Hershey y grows downward; capitals span y = -12 (top) .. 9 (baseline).
#include "weft/fab/stroke_font.hpp"

#include <cmath>
#include <cstring>
#include <mutex>
#include <sstream>

#include "fab_internal.hpp"

namespace weft::fab {

namespace detail {
extern const char* const kFuturalJhf;
}

namespace {

constexpr double kCapUnits = 21;     // Hershey cap height (y -12 .. 9)
constexpr double kBaseline = 9;      // Hershey y of the baseline
constexpr double kCapPerSize = 0.65; // cap height per font size: a 20-unit digit advances 0.62 size

struct Glyph {
  int left = 0, right = 0;
  std::vector<std::vector<std::pair<int, int>>> strokes;  // Hershey units, y down
};

struct Font {
  Glyph glyphs[96];  // ASCII 32..127
};

Font parse(const char* text) {
  Font f;
  std::istringstream in(text);
  std::string line, record;
  int index = 0;
  auto take = [&](const std::string& r) {
    if (r.size() < 10 || index >= 95) return;
    Glyph& g = f.glyphs[index++];
    const int pairs = std::atoi(r.substr(5, 3).c_str());
    g.left = r[8] - 'R';
    g.right = r[9] - 'R';
    std::vector<std::pair<int, int>> cur;
    for (int k = 1; k < pairs && 8 + 2 * k + 1 < (int)r.size(); ++k) {
      const char a = r[8 + 2 * k], b = r[9 + 2 * k];
      if (a == ' ' && b == 'R') {
        if (!cur.empty()) g.strokes.push_back(cur);
        cur.clear();
        continue;
      }
      cur.push_back({a - 'R', b - 'R'});
    }
    if (!cur.empty()) g.strokes.push_back(cur);
  };
  // A record may continue over several lines: it is complete when it holds 2 x count characters
  // past the 8-character header.
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (record.empty()) record = line;
    else record += line;
    if (record.size() < 8) continue;
    const int pairs = std::atoi(record.substr(5, 3).c_str());
    if ((int)record.size() >= 8 + 2 * pairs) {
      take(record);
      record.clear();
    }
  }
  return f;
}

const Font& font() {
  static const Font f = parse(detail::kFuturalJhf);
  return f;
}

const Glyph& glyph(char c) {
  unsigned char u = (unsigned char)c;
  if (u < 32 || u > 126) u = '?';
  return font().glyphs[u - 32];
}

double unit(double size) { return kCapPerSize * size / kCapUnits; }

// Strokes of one glyph with its left bearing at x0 on the baseline (y up), in mm.
void glyphStrokes(const Glyph& g, double x0, double u, std::vector<Polyline>& out) {
  for (const auto& s : g.strokes) {
    Polyline pl;
    for (const auto& [x, y] : s) pl.push_back({x0 + (x - g.left) * u, (kBaseline - y) * u});
    if (pl.size() == 1) pl.push_back(pl.front());  // a dot
    out.push_back(std::move(pl));
  }
}

Box inkBox(const std::vector<Polyline>& strokes) {
  Box b;
  for (const auto& s : strokes)
    for (const Vec2& p : s) b.add(p);
  return b;
}

// Maps local strokes (baseline frame) to the sheet: rotate by `angle`, then translate so that
// the local point `anchor` lands on `at`.
void place(std::vector<Polyline>& strokes, const Vec2& anchor, double angle, const Vec2& at,
           std::vector<Polyline>& out) {
  const double c = std::cos(angle), s = std::sin(angle);
  for (auto& pl : strokes) {
    for (Vec2& p : pl) {
      const Vec2 q = p - anchor;
      p = Vec2(c * q.x - s * q.y, s * q.x + c * q.y) + at;
    }
    out.push_back(std::move(pl));
  }
}

double upright(double a) {
  while (a > M_PI) a -= 2 * M_PI;
  while (a < -M_PI) a += 2 * M_PI;
  if (a > M_PI / 2 || a < -M_PI / 2) a += M_PI;
  return a;
}

}  // namespace

double strokeAdvance(char c, double size) {
  const Glyph& g = glyph(c);
  return (g.right - g.left) * unit(size);
}

StrokeText strokeText(const std::string& text, double size) {
  StrokeText t;
  const double u = unit(size);
  for (char c : text) {
    const Glyph& g = glyph(c);
    glyphStrokes(g, t.advance, u, t.strokes);
    t.advance += (g.right - g.left) * u;
  }
  return t;
}

std::vector<Polyline> centredTextStrokes(const std::string& text, const Vec2& center, double angle, double size) {
  std::vector<Polyline> out;
  StrokeText t = strokeText(text, size);
  if (t.strokes.empty()) return out;
  const Box b = inkBox(t.strokes);
  // Centred on the ink box across, on the cap height up (descenders do not move the line).
  const Vec2 anchor(0.5 * (b.xmin + b.xmax), 0.5 * kCapPerSize * size);
  place(t.strokes, anchor, upright(angle), center, out);
  return out;
}

std::vector<Polyline> textMarkStrokes(const Mark& m, const Rigid2& pl) {
  if (m.glyphCenters.empty() || m.glyphCenters.size() != m.text.size() || m.glyphAngles.size() != m.text.size())
    return centredTextStrokes(m.text, pl.apply(m.center), pl.applyAngle(m.angle), m.height);
  const size_t n = m.text.size();
  std::vector<Vec2> centers(n);
  std::vector<double> angles(n);
  for (size_t k = 0; k < n; ++k) {
    centers[k] = pl.apply(m.glyphCenters[k]);
    angles[k] = pl.applyAngle(m.glyphAngles[k]);
  }
  double mean = 0;
  for (double a : angles) mean += std::cos(a);
  const bool flip = n > 1 ? centers.back().x < centers.front().x : mean < 0;
  std::vector<Polyline> out;
  const double u = unit(m.height);
  for (size_t k = 0; k < n; ++k) {
    if (m.text[k] == ' ') continue;
    const size_t cell = flip ? n - 1 - k : k;
    std::vector<Polyline> g;
    glyphStrokes(glyph(m.text[k]), 0, u, g);
    if (g.empty()) continue;
    const Box b = inkBox(g);
    place(g, Vec2(0.5 * (b.xmin + b.xmax), 0.5 * kCapPerSize * m.height), angles[cell] + (flip ? M_PI : 0.0),
          centers[cell], out);
  }
  return out;
}

}  // namespace weft::fab
