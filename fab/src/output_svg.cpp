// Structured SVG cut files (sheet-NN.svg, pieces.svg), written directly (cairo's SVG surface has
// neither groups with ids nor layers): document unit mm (width="1000mm", viewBox in mm, y down),
// three Inkscape layers in the order a laser runs them — engrave (black: labels, O/U letters, dots), score (blue #0000ff hairlines: join, fold and direction lines, direction arrows), cut
// (red #ff0000 hairlines, 0.0254 mm: pin holes, then the outlines) — and inside each layer one
// group per piece (id = the piece's label, e.g. "R3" or "R3-2" for part 2; ".score" and
// ".engrave" suffixes in the other layers; inkscape:label "R3 2/4"). Labels are the filled
// glyph outlines cairo draws (DejaVu Sans) or, with --labels stroke, single-stroke polylines.
// Sheet coordinates are y-up and are flipped here (y' = height - y), as in the PDF.
#include <cstdio>
#include <fstream>
#include <sstream>

#include "output_internal.hpp"
#include "weft/errors.hpp"
#include "weft/fab/stroke_font.hpp"

namespace weft::fab::detail {

namespace {

constexpr const char* kCutStyle = "fill:none;stroke:#ff0000;stroke-width:0.0254";
constexpr const char* kScoreStyle = "fill:none;stroke:#0000ff;stroke-width:0.0254";
constexpr const char* kEngraveFill = "fill:#000000;stroke:none";
constexpr const char* kEngraveStroke = "fill:none;stroke:#000000;stroke-width:0.0254;stroke-linecap:round";

std::string num(double v) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.6f", v);
  std::string s = buf;
  while (!s.empty() && s.back() == '0') s.pop_back();
  if (!s.empty() && s.back() == '.') s.pop_back();
  if (s == "-0") s = "0";
  return s;
}

std::string escape(const std::string& t) {
  std::string o;
  for (char c : t) {
    if (c == '&') o += "&amp;";
    else if (c == '<') o += "&lt;";
    else if (c == '>') o += "&gt;";
    else if (c == '"') o += "&quot;";
    else o += c;
  }
  return o;
}

std::string pieceId(const Piece& p) {
  std::string id = p.label + (p.parts > 1 ? "-" + std::to_string(p.part) : "");
  for (char& c : id)
    if (!(std::isalnum((unsigned char)c) || c == '-' || c == '_' || c == '.')) c = '_';
  if (id.empty() || !std::isalpha((unsigned char)id[0])) id = "p" + id;
  return id;
}

std::string pieceName(const Piece& p) {
  return p.label + (p.parts > 1 ? " " + std::to_string(p.part) + "/" + std::to_string(p.parts) : "");
}

struct SvgOut {
  double H;
  std::string pathData(const std::vector<Vec2>& pts, bool closed) const {
    std::string d;
    for (size_t i = 0; i < pts.size(); ++i) d += (i ? "L" : "M") + num(pts[i].x) + " " + num(H - pts[i].y);
    if (closed) d += "Z";
    return d;
  }
  std::string path(const std::vector<Vec2>& pts, bool closed, const char* style, const char* cls = nullptr) const {
    return std::string("<path") + (cls ? std::string(" class=\"") + cls + "\"" : "") + " style=\"" + style +
           "\" d=\"" + pathData(pts, closed) + "\"/>\n";
  }
  std::string circle(const Vec2& c, double r, const char* style) const {
    return "<circle style=\"" + std::string(style) + "\" cx=\"" + num(c.x) + "\" cy=\"" + num(H - c.y) + "\" r=\"" +
           num(r) + "\"/>\n";
  }
  std::string strokes(const std::vector<Polyline>& lines) const {
    std::string d;
    for (const Polyline& l : lines) d += pathData(l, false);
    return d.empty() ? "" : "<path style=\"" + std::string(kEngraveStroke) + "\" d=\"" + d + "\"/>\n";
  }
};

}  // namespace

void writeSvg(const Drawing& dr, const FabOptions& o, const std::filesystem::path& file, const std::string& shown) {
  const SvgOut S{dr.height};
  const bool strokeLabels = o.labels == LabelStyle::Stroke;
  std::ostringstream engrave, score, cut;
  if (!dr.title.empty()) {
    engrave << "<g id=\"title\">\n";
    if (strokeLabels) engrave << S.strokes(centredTextStrokes(dr.title, dr.titleCenter, 0, dr.titleSize));
    else
      engrave << "<path style=\"" << kEngraveFill << "\" d=\""
              << filledTextPath(dr.title, dr.titleCenter, 0, dr.titleSize, dr.height) << "\"/>\n";
    engrave << "</g>\n";
  }
  for (const Piece* pp : dr.pieces) {
    const Piece& p = *pp;
    std::ostringstream e, s, c;
    for (const Mark& m : p.marks) {
      std::ostringstream& out = m.kind == MarkKind::Cut ? c : m.kind == MarkKind::Score ? s : e;
      const char* style = m.kind == MarkKind::Cut ? kCutStyle : m.kind == MarkKind::Score ? kScoreStyle : kEngraveFill;
      if (m.shape == Mark::Shape::Text) {
        if (strokeLabels) out << S.strokes(textMarkStrokes(m, p.place));
        else out << "<path style=\"" << kEngraveFill << "\" d=\"" << filledTextPath(m, p.place, dr.height) << "\"/>\n";
      } else if (m.shape == Mark::Shape::Circle) {
        const bool fill = m.filled && m.kind == MarkKind::Engrave;
        out << S.circle(p.place.apply(m.center), m.radius, fill ? kEngraveFill : style);
      } else {
        std::vector<Vec2> pts;
        for (const Vec2& v : m.points) pts.push_back(p.place.apply(v));
        const bool fill = m.filled && m.closed && m.kind == MarkKind::Engrave;
        out << S.path(pts, m.closed, fill ? kEngraveFill : m.kind == MarkKind::Engrave ? kEngraveStroke : style);
      }
    }
    c << S.path(p.placedOutline, true, kCutStyle, "outline");
    const std::string id = pieceId(p), name = escape(pieceName(p));
    if (!e.str().empty()) engrave << "<g id=\"" << id << ".engrave\" inkscape:label=\"" << name << "\">\n" << e.str() << "</g>\n";
    if (!s.str().empty()) score << "<g id=\"" << id << ".score\" inkscape:label=\"" << name << "\">\n" << s.str() << "</g>\n";
    cut << "<g id=\"" << id << "\" class=\"piece\" inkscape:label=\"" << name << "\">\n" << c.str() << "</g>\n";
  }
  std::ofstream out(file, std::ios::binary);
  out << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      << "<svg xmlns=\"http://www.w3.org/2000/svg\" xmlns:inkscape=\"http://www.inkscape.org/namespaces/inkscape\" "
      << "width=\"" << num(dr.width) << "mm\" height=\"" << num(dr.height) << "mm\" viewBox=\"0 0 " << num(dr.width)
      << " " << num(dr.height) << "\" version=\"1.1\">\n";
  auto layer = [&](const char* name, const std::string& body) {
    out << "<g id=\"" << name << "\" inkscape:groupmode=\"layer\" inkscape:label=\"" << name << "\">\n"
        << body << "</g>\n";
  };
  layer("engrave", engrave.str());
  layer("score", score.str());
  layer("cut", cut.str());
  out << "</svg>\n";
  out.close();
  if (!out) throw InputError(shown, 0, "cannot write");
}

}  // namespace weft::fab::detail
