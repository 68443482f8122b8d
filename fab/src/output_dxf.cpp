// DXF cut files (sheet-NN.dxf, pieces.dxf): AutoCAD R2000 (AC1015), millimetres ($INSUNITS 4,
// $MEASUREMENT 1), every entity an LWPOLYLINE (no splines, no TEXT): layers CUT (ACI 1, red:
// outlines and pin holes), SCORE (ACI 5, blue: join, fold and direction lines, direction arrows)
// and ENGRAVE (ACI 7: labels and O/U letters as single-stroke polylines, dots as their
// outlines); with FabOptions::dxfSingleLayer everything on layer 0, colour 7. Circles are
// closed two-vertex polylines with bulge 1 (exact half-circle arcs). Entities come in the order
// the laser should run them: engrave, score, inner cuts, outlines.
//
// Written with dxflib (Debian libdxflib-dev) for the header, tables, blocks and entities. The
// OBJECTS section is written here: dxflib's writeObjects() gives no object its owner handle
// (group 330), which ezdxf's recover reports as 13 fixes; with the owners written, ezdxf's
// recover and audit find nothing to fix (tests/fab/dxf_check.py). dxflib's own ASCII writer
// ignores write errors (a full disk would leave a truncated file unnoticed), so the group
// values go through CheckedWriter, a DL_WriterA whose output stream is ours and checked.
#include <dxflib/dl_dxf.h>
#include <dxflib/dl_writer_ascii.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>

#include "output_internal.hpp"
#include "weft/errors.hpp"
#include "weft/fab/stroke_font.hpp"

namespace weft::fab::detail {

namespace {

struct Layer {
  const char* name;
  int aci;
  int rgb;
};
constexpr Layer kCut{"CUT", 1, 0xff0000}, kScore{"SCORE", 5, 0x0000ff}, kEngrave{"ENGRAVE", 7, 0xffffff};

// DL_WriterA with the values written to a stream of ours (DL_Dxf's write functions take a
// DL_WriterA&; the base's own file is /dev/null and stays empty). Reals with 17 significant
// digits: the file holds the very doubles that the exact verification checked.
class CheckedWriter : public DL_WriterA {
 public:
  explicit CheckedWriter(const std::filesystem::path& file)
      : DL_WriterA("/dev/null", DL_Codes::AC1015), m_out(file, std::ios::binary) {}
  bool ok() { return (bool)m_out; }
  void finish() { m_out.close(); }
  void dxfReal(int gc, double value) const override {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.17g", value);
    std::string v = buf;
    if (v.find_first_of(".eEn") == std::string::npos) v += ".0";
    code(gc);
    m_out << v << '\n';
  }
  void dxfInt(int gc, int value) const override {
    code(gc);
    m_out << value << '\n';
  }
  void dxfHex(int gc, int value) const override {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%X", (unsigned)value);
    code(gc);
    m_out << buf << '\n';
  }
  void dxfString(int gc, const char* value) const override {
    code(gc);
    m_out << value << '\n';
  }
  void dxfString(int gc, const std::string& value) const override {
    code(gc);
    m_out << value << '\n';
  }

 private:
  void code(int gc) const {
    char buf[16];
    std::snprintf(buf, sizeof buf, "%3d\n", gc);
    m_out << buf;
  }
  mutable std::ofstream m_out;
};

class DxfOut {
 public:
  DxfOut(const std::filesystem::path& file, const std::string& shown, bool singleLayer) : m_single(singleLayer) {
    delete m_dxf.out("/dev/null", DL_Codes::AC1015);  // sets the DL_Dxf's version
    m_w = std::make_unique<CheckedWriter>(file);
    if (!m_w->ok()) throw InputError(shown, 0, "cannot write");
    header();
    tables();
    blocks();
    m_w->sectionEntities();
  }
  // Returns false if anything could not be written.
  bool finish() {
    m_w->sectionEnd();
    objects();
    m_w->dxfEOF();
    const bool ok = m_w->ok();
    m_w->finish();
    return ok && m_w->ok();
  }

  void polyline(const std::vector<Vec2>& pts, bool closed, MarkKind k, const std::vector<double>* bulges = nullptr) {
    if (pts.size() < 2) return;
    const Layer& l = layerOf(k);
    DL_Attributes a(m_single ? "0" : l.name, 256, -1, "BYLAYER", 1.0);
    m_dxf.writePolyline(*m_w, DL_PolylineData((int)pts.size(), 0, 0, closed ? 1 : 0), a);
    for (size_t i = 0; i < pts.size(); ++i)
      m_dxf.writeVertex(*m_w, DL_VertexData(pts[i].x, pts[i].y, 0, bulges ? (*bulges)[i] : 0.0));
    m_dxf.writePolylineEnd(*m_w);
  }
  void circle(const Vec2& c, double r, MarkKind k) {
    const std::vector<double> bulge{1.0, 1.0};
    polyline({c - Vec2(r, 0), c + Vec2(r, 0)}, true, k, &bulge);
  }

 private:
  const Layer& layerOf(MarkKind k) const { return k == MarkKind::Cut ? kCut : k == MarkKind::Score ? kScore : kEngrave; }

  void header() {
    m_dxf.writeHeader(*m_w);  // $ACADVER AC1015, $HANDSEED
    m_w->dxfString(9, "$INSUNITS");
    m_w->dxfInt(70, 4);  // millimetres
    m_w->dxfString(9, "$MEASUREMENT");
    m_w->dxfInt(70, 1);  // metric
    m_w->sectionEnd();
  }
  void tables() {
    m_w->sectionTables();
    m_dxf.writeVPort(*m_w);
    m_w->tableLinetypes(3);
    m_dxf.writeLinetype(*m_w, DL_LinetypeData("BYBLOCK", "", 0, 0, 0.0));
    m_dxf.writeLinetype(*m_w, DL_LinetypeData("BYLAYER", "", 0, 0, 0.0));
    m_dxf.writeLinetype(*m_w, DL_LinetypeData("CONTINUOUS", "Solid line", 0, 0, 0.0));
    m_w->tableEnd();
    m_w->tableLayers(m_single ? 1 : 4);
    m_dxf.writeLayer(*m_w, DL_LayerData("0", 0), DL_Attributes("", 7, -1, 0, "CONTINUOUS"));
    if (!m_single)
      for (const Layer* l : {&kCut, &kScore, &kEngrave})
        m_dxf.writeLayer(*m_w, DL_LayerData(l->name, 0), DL_Attributes("", l->aci, -1, 0, "CONTINUOUS"));
    m_w->tableEnd();
    m_w->tableStyle(1);
    DL_StyleData style("Standard", 0, 0.0, 1.0, 0.0, 0, 2.5, "txt", "");
    style.bold = false;
    style.italic = false;
    m_dxf.writeStyle(*m_w, style);
    m_w->tableEnd();
    m_dxf.writeView(*m_w);
    m_dxf.writeUcs(*m_w);
    m_w->tableAppid(1);
    m_dxf.writeAppid(*m_w, "ACAD");
    m_w->tableEnd();
    m_dxf.writeDimStyle(*m_w, 1, 1, 1, 1, 1);
    m_dxf.writeBlockRecord(*m_w);  // *Model_Space, *Paper_Space, *Paper_Space0
    m_w->tableEnd();
    m_w->sectionEnd();
  }
  void blocks() {
    m_w->sectionBlocks();
    for (const char* b : {"*Model_Space", "*Paper_Space", "*Paper_Space0"}) {
      m_dxf.writeBlock(*m_w, DL_BlockData(b, 0, 0.0, 0.0, 0.0));
      m_dxf.writeEndBlock(*m_w, b);
    }
    m_w->sectionEnd();
  }
  // dxflib's object list (its fixed handles: the block records above point at the layouts 1E,
  // 22, 26) with the owner of every object.
  void objects() {
    DL_WriterA& w = *m_w;
    auto obj = [&](const char* type, int handle, int owner) {
      w.dxfString(0, type);
      w.dxfHex(5, handle);
      if (owner) w.dxfHex(330, owner);
      else w.dxfString(330, "0");
    };
    auto dict = [&](int handle, int owner, std::vector<std::pair<const char*, int>> entries) {
      obj("DICTIONARY", handle, owner);
      w.dxfString(100, "AcDbDictionary");
      w.dxfInt(280, 0);
      w.dxfInt(281, 1);
      for (const auto& [name, h] : entries) {
        w.dxfString(3, name);
        w.dxfHex(350, h);
      }
    };
    auto layout = [&](int handle, const char* name, int flags, int tab, int plotFlags, double w11, double w21,
                      int blockRecord) {
      obj("LAYOUT", handle, 0x1A);
      w.dxfString(100, "AcDbPlotSettings");
      w.dxfString(1, "");
      w.dxfString(2, "none_device");
      w.dxfString(4, "");
      w.dxfString(6, "");
      for (int g : {40, 41, 42, 43, 44, 45, 46, 47, 48, 49, 140, 141}) w.dxfReal(g, 0.0);
      w.dxfReal(142, 1.0);
      w.dxfReal(143, 1.0);
      w.dxfInt(70, plotFlags);
      w.dxfInt(72, 0);
      w.dxfInt(73, 0);
      w.dxfInt(74, tab ? 5 : 0);
      w.dxfString(7, "");
      w.dxfInt(75, tab ? 16 : 0);
      w.dxfReal(147, 1.0);
      w.dxfReal(148, 0.0);
      w.dxfReal(149, 0.0);
      w.dxfString(100, "AcDbLayout");
      w.dxfString(1, name);
      w.dxfInt(70, flags);
      w.dxfInt(71, tab);
      w.dxfReal(10, 0.0);
      w.dxfReal(20, 0.0);
      w.dxfReal(11, w11);
      w.dxfReal(21, w21);
      for (int g : {12, 22, 32}) w.dxfReal(g, 0.0);
      for (int g : {14, 24, 34}) w.dxfReal(g, tab == 1 ? 1e20 : 0.0);
      for (int g : {15, 25, 35}) w.dxfReal(g, tab == 1 ? -1e20 : 0.0);
      for (int g : {146, 13, 23, 33}) w.dxfReal(g, 0.0);
      w.dxfReal(16, 1.0);
      w.dxfReal(26, 0.0);
      w.dxfReal(36, 0.0);
      w.dxfReal(17, 0.0);
      w.dxfReal(27, 1.0);
      w.dxfReal(37, 0.0);
      w.dxfInt(76, 0);
      w.dxfHex(330, blockRecord);
    };
    // The variable dictionary is referenced only here: its handles follow the entities' ones.
    const int vars = (int)w.getNextHandle(), hideText = vars + 1, dimAssoc = vars + 2;
    w.sectionObjects();
    dict(0xC, 0, {{"ACAD_GROUP", 0xD}, {"ACAD_LAYOUT", 0x1A}, {"ACAD_MLINESTYLE", 0x17},
                  {"ACAD_PLOTSETTINGS", 0x19}, {"ACAD_PLOTSTYLENAME", 0xE}, {"AcDbVariableDictionary", vars}});
    dict(0xD, 0xC, {});
    obj("ACDBDICTIONARYWDFLT", 0xE, 0xC);
    w.dxfString(100, "AcDbDictionary");
    w.dxfInt(281, 1);
    w.dxfString(3, "Normal");
    w.dxfHex(350, 0xF);
    w.dxfString(100, "AcDbDictionaryWithDefault");
    w.dxfHex(340, 0xF);
    obj("ACDBPLACEHOLDER", 0xF, 0xE);
    dict(0x17, 0xC, {{"Standard", 0x18}});
    obj("MLINESTYLE", 0x18, 0x17);
    w.dxfString(100, "AcDbMlineStyle");
    w.dxfString(2, "STANDARD");
    w.dxfInt(70, 0);
    w.dxfString(3, "");
    w.dxfInt(62, 256);
    w.dxfReal(51, 90.0);
    w.dxfReal(52, 90.0);
    w.dxfInt(71, 2);
    w.dxfReal(49, 0.5);
    w.dxfInt(62, 256);
    w.dxfString(6, "BYLAYER");
    w.dxfReal(49, -0.5);
    w.dxfInt(62, 256);
    w.dxfString(6, "BYLAYER");
    dict(0x19, 0xC, {});
    dict(0x1A, 0xC, {{"Layout1", 0x1E}, {"Layout2", 0x26}, {"Model", 0x22}});
    layout(0x1E, "Layout1", 1, 1, 688, 420.0, 297.0, 0x1B);
    layout(0x22, "Model", 1, 0, 1712, 12.0, 9.0, 0x1F);
    layout(0x26, "Layout2", 1, 2, 688, 12.0, 9.0, 0x23);
    dict(vars, 0xC, {{"DIMASSOC", dimAssoc}, {"HIDETEXT", hideText}});
    obj("DICTIONARYVAR", hideText, vars);
    w.dxfString(100, "DictionaryVariables");
    w.dxfInt(280, 0);
    w.dxfString(1, "2");
    obj("DICTIONARYVAR", dimAssoc, vars);
    w.dxfString(100, "DictionaryVariables");
    w.dxfInt(280, 0);
    w.dxfString(1, "1");
    w.sectionEnd();
  }

  DL_Dxf m_dxf;
  std::unique_ptr<CheckedWriter> m_w;
  bool m_single;
};

void drawPiece(DxfOut& out, const Piece& p) {
  for (int pass = 0; pass < 3; ++pass)
    for (const Mark& m : p.marks) {
      const MarkKind want = pass == 0 ? MarkKind::Engrave : pass == 1 ? MarkKind::Score : MarkKind::Cut;
      if (m.kind != want) continue;
      if (m.shape == Mark::Shape::Text) {
        for (const Polyline& s : textMarkStrokes(m, p.place)) out.polyline(s, false, MarkKind::Engrave);
      } else if (m.shape == Mark::Shape::Circle) {
        out.circle(p.place.apply(m.center), m.radius, m.kind);
      } else {
        std::vector<Vec2> pts;
        for (const Vec2& v : m.points) pts.push_back(p.place.apply(v));
        out.polyline(pts, m.closed, m.kind);
      }
    }
  out.polyline(p.placedOutline, true, MarkKind::Cut);
}

}  // namespace

void writeDxf(const Drawing& d, const FabOptions& o, const std::filesystem::path& file, const std::string& shown) {
  DxfOut out(file, shown, o.dxfSingleLayer);
  if (!d.title.empty())
    for (const Polyline& s : centredTextStrokes(d.title, d.titleCenter, 0, d.titleSize))
      out.polyline(s, false, MarkKind::Engrave);
  for (const Piece* p : d.pieces) drawPiece(out, *p);
  if (!out.finish()) throw InputError(shown, 0, "cannot write");
}

}  // namespace weft::fab::detail
