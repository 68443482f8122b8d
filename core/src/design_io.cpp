// design.json reading and writing (schema "weft.design/1"), with validation that names the file
// and the offending field. See weft/design.hpp for the conventions.
#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "weft/design.hpp"
#include "weft/errors.hpp"
#include "weft/file_util.hpp"

namespace weft {
namespace {
using nlohmann::json;

json vec3(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

json finiteArray(const std::vector<double>& v) { return json(v); }

class Reader {
 public:
  Reader(const std::string& file) : m_file(file) {}
  [[noreturn]] void fail(const std::string& field, const std::string& what) const {
    throw InputError(m_file, 0, "field '" + field + "': " + what);
  }
  const json& get(const json& obj, const char* key, const std::string& path) const {
    if (!obj.is_object()) fail(path, "expected an object");
    auto it = obj.find(key);
    if (it == obj.end()) fail(path.empty() ? std::string(key) : path + "." + key, "missing");
    return *it;
  }
  double number(const json& v, const std::string& path) const {
    if (!v.is_number()) fail(path, "expected a number");
    double d = v.get<double>();
    if (!std::isfinite(d)) fail(path, "not finite");
    return d;
  }
  long long integer(const json& v, const std::string& path, long long lo, long long hi) const {
    if (!v.is_number_integer()) fail(path, "expected an integer");
    if (v.is_number_unsigned() && v.get<unsigned long long>() > (unsigned long long)hi)
      fail(path, "out of range [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    long long i = v.get<long long>();
    if (i < lo || i > hi) fail(path, "out of range [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    return i;
  }
  std::vector<double> numbers(const json& v, const std::string& path) const {
    if (!v.is_array()) fail(path, "expected an array of numbers");
    std::vector<double> out;
    out.reserve(v.size());
    for (size_t k = 0; k < v.size(); ++k) out.push_back(number(v[k], path + "[" + std::to_string(k) + "]"));
    return out;
  }
  Eigen::Vector3d point(const json& v, const std::string& path) const {
    if (!v.is_array() || v.size() != 3) fail(path, "expected [x, y, z]");
    return {number(v[0], path), number(v[1], path), number(v[2], path)};
  }
  std::vector<Eigen::Vector3d> points(const json& v, const std::string& path) const {
    if (!v.is_array()) fail(path, "expected an array of [x, y, z]");
    std::vector<Eigen::Vector3d> out;
    for (size_t k = 0; k < v.size(); ++k) out.push_back(point(v[k], path + "[" + std::to_string(k) + "]"));
    return out;
  }
  std::string string(const json& v, const std::string& path) const {
    if (!v.is_string()) fail(path, "expected a string");
    return v.get<std::string>();
  }

 private:
  std::string m_file;
};

}  // namespace

double DesignRibbon::totalRestLength() const {
  double s = 0;
  for (double l : restLengths) s += l;
  return s;
}

std::string hashFile(const std::string& path) {
  std::string bytes;
  try {
    bytes = readFileBytes(path);
  } catch (const InputError&) {
    return "";
  }
  unsigned long long h = 1469598103934665603ULL;
  for (unsigned char c : bytes) { h ^= c; h *= 1099511628211ULL; }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", h);
  return buf;
}

namespace {
void stripTimingKeys(json& j) {
  if (j.is_array()) {
    for (auto& v : j) stripTimingKeys(v);
    return;
  }
  if (!j.is_object()) return;
  for (auto it = j.begin(); it != j.end();) {
    const std::string& k = it.key();
    const bool timing = k == "threads" || (k.size() >= 7 && k.compare(k.size() - 7, 7, "seconds") == 0);
    if (timing) {
      it = j.erase(it);
    } else {
      stripTimingKeys(it.value());
      ++it;
    }
  }
}
}  // namespace

void stripRunTimings(Design& d) { stripTimingKeys(d.parameters); }

namespace {
// The first non-finite number (or null, which is how nlohmann writes one) in j, as a field path.
bool findNonFinite(const json& j, const std::string& path, std::string& where) {
  if (j.is_null()) {
    where = path;
    return true;
  }
  if (j.is_number_float()) {
    if (std::isfinite(j.get<double>())) return false;
    where = path;
    return true;
  }
  if (j.is_array()) {
    for (size_t k = 0; k < j.size(); ++k)
      if (findNonFinite(j[k], path + "[" + std::to_string(k) + "]", where)) return true;
  } else if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it)
      if (findNonFinite(it.value(), path.empty() ? it.key() : path + "." + it.key(), where)) return true;
  }
  return false;
}
}  // namespace

void requireFiniteJson(const nlohmann::json& j, const std::string& what) {
  std::string where;
  if (findNonFinite(j, "", where))
    throw InputError(what, 0, "not written: field '" + where + "' is not a finite number (the run diverged or its input "
                              "holds absurd values)");
}

std::string designContentHash(const Design& d) {
  // What the cut parts depend on: the rest shapes, widths, crossing marks and over/under, the
  // thickness and scale, at 9 significant digits (a design saved and read back, or held in the
  // GUI, hashes alike although its normals are renormalised on reading).
  std::string text;
  char buf[64];
  auto num = [&](double v) {
    std::snprintf(buf, sizeof buf, "%.9g,", v);
    text += buf;
  };
  text += std::to_string(d.resolution) + ";";
  num(d.thickness);
  num(d.mmPerUnit);
  for (const auto& c : d.crossings) text += std::to_string(c.type) + ",";
  for (const auto& r : d.ribbons) {
    text += ";" + r.label + (r.closed ? "c" : "o") + ":";
    for (double v : r.restLengths) num(v);
    text += "|";
    for (double v : r.turningAngles) num(v);
    text += "|";
    for (double v : r.widths) num(v);
    text += "|";
    for (const auto& c : r.crossings) {
      text += std::to_string(c.crossing) + (c.over ? "+" : "-") + std::to_string(c.edge) + "@";
      num(c.arclength);
    }
  }
  unsigned long long h = 1469598103934665603ULL;
  for (unsigned char c : text) { h ^= c; h *= 1099511628211ULL; }
  std::snprintf(buf, sizeof buf, "%016llx", h);
  return buf;
}

void saveDesign(const Design& d, const std::string& path) { writeFileAtomically(path, designJsonText(d)); }

std::string designJsonText(const Design& d) {
  json j;
  j["schema"] = d.schema;
  j["stage"] = d.stage;
  j["inputs"] = {{"target", d.inputs.target}, {"target_hash", d.inputs.targetHash},
                 {"graph", d.inputs.graph}, {"graph_hash", d.inputs.graphHash}};
  j["resolution"] = d.resolution;
  j["thickness"] = d.thickness;
  j["mm_per_unit"] = d.mmPerUnit;
  j["young_modulus"] = d.youngModulus;
  j["poisson"] = d.poisson;
  j["bbox_diagonal"] = d.bboxDiagonal;
  j["parameters"] = d.parameters;
  j["metrics"] = d.metrics;
  json cs = json::array();
  for (auto& c : d.crossings)
    cs.push_back({{"id", c.id}, {"node", c.node}, {"position", vec3(c.position)}, {"normal", vec3(c.normal)},
                  {"ribbon_a", c.ribbonA}, {"ribbon_b", c.ribbonB}, {"type", c.type},
                  {"separation_force", c.separationForce}, {"feature", c.feature}});
  j["crossings"] = cs;
  json rs = json::array();
  for (auto& r : d.ribbons) {
    json refs = json::array();
    for (auto& c : r.crossings)
      refs.push_back({{"crossing", c.crossing}, {"arclength", c.arclength}, {"edge", c.edge}, {"over", c.over}});
    json pts = json::array(), nrm = json::array();
    for (auto& p : r.points) pts.push_back(vec3(p));
    for (auto& n : r.normals) nrm.push_back(vec3(n));
    rs.push_back({{"id", r.id}, {"label", r.label}, {"closed", r.closed}, {"segments", r.segments},
                  {"rest_lengths", finiteArray(r.restLengths)}, {"turning_angles", finiteArray(r.turningAngles)},
                  {"widths", finiteArray(r.widths)}, {"crossings", refs}, {"points", pts}, {"normals", nrm}});
  }
  j["ribbons"] = rs;
  j["p"] = d.p;
  j["x"] = d.x;
  j["source_frames"] = d.sourceFrames;
  requireFiniteJson(j, "design.json");  // JSON has no inf or NaN: nlohmann would write null
  std::string text;
  try {
    text = j.dump(1);
  } catch (const json::exception& e) {
    throw std::runtime_error(std::string("cannot serialise design: ") + e.what());
  }
  return text + "\n";
}

Design loadDesign(const std::string& path) { return parseDesign(readFileBytes(path, size_t(1) << 30), path); }

Design parseDesign(const std::string& bytes, const std::string& path) {
  if (bytes.empty()) throw InputError(path, 0, "empty file (expected a weft design.json)");
  json j;
  try {
    j = json::parse(bytes);
  } catch (const json::parse_error& e) {
    throw InputError(path, 0, "not valid JSON (truncated or corrupt?) at byte " + std::to_string(e.byte));
  } catch (const json::exception&) {
    // e.g. out_of_range.406: a number such as 1e999 that no double holds
    throw InputError(path, 0, "not valid JSON: a number is too large");
  }
  Reader r(path);
  if (!j.is_object()) r.fail("(top level)", "expected a JSON object");
  Design d;
  d.schema = r.string(r.get(j, "schema", ""), "schema");
  if (d.schema != "weft.design/1") r.fail("schema", "unsupported '" + d.schema + "' (expected weft.design/1)");
  if (j.contains("stage")) d.stage = r.string(j["stage"], "stage");
  const json& in = r.get(j, "inputs", "");
  d.inputs.target = r.string(r.get(in, "target", "inputs"), "inputs.target");
  d.inputs.targetHash = r.string(r.get(in, "target_hash", "inputs"), "inputs.target_hash");
  d.inputs.graph = r.string(r.get(in, "graph", "inputs"), "inputs.graph");
  d.inputs.graphHash = r.string(r.get(in, "graph_hash", "inputs"), "inputs.graph_hash");
  d.resolution = (int)r.integer(r.get(j, "resolution", ""), "resolution", 5, 1000);
  d.thickness = r.number(r.get(j, "thickness", ""), "thickness");
  d.mmPerUnit = r.number(r.get(j, "mm_per_unit", ""), "mm_per_unit");
  if (!(d.mmPerUnit > 0)) r.fail("mm_per_unit", "must be positive");
  if (!(d.thickness > 0)) r.fail("thickness", "must be positive");
  d.youngModulus = r.number(r.get(j, "young_modulus", ""), "young_modulus");
  d.poisson = r.number(r.get(j, "poisson", ""), "poisson");
  d.bboxDiagonal = r.number(r.get(j, "bbox_diagonal", ""), "bbox_diagonal");
  // physical ranges: a design outside them cannot be simulated (the GUI re-solves loaded designs)
  if (!(d.youngModulus > 0)) r.fail("young_modulus", "must be positive (Young's modulus E > 0)");
  if (!(d.poisson > -1 && d.poisson < 0.5)) r.fail("poisson", "must be in (-1, 0.5) (Poisson's ratio)");
  if (!(d.bboxDiagonal >= 0)) r.fail("bbox_diagonal", "must not be negative");
  if (j.contains("parameters")) d.parameters = j["parameters"];
  if (j.contains("metrics")) {
    if (!j["metrics"].is_object()) r.fail("metrics", "expected an object");
    for (auto it = j["metrics"].begin(); it != j["metrics"].end(); ++it)
      d.metrics[it.key()] = r.number(it.value(), "metrics." + it.key());
  }
  const json& cs = r.get(j, "crossings", "");
  if (!cs.is_array()) r.fail("crossings", "expected an array");
  const json& rs = r.get(j, "ribbons", "");
  if (!rs.is_array() || rs.empty()) r.fail("ribbons", "expected a non-empty array");
  const long long nr = (long long)rs.size(), nc = (long long)cs.size();
  for (size_t k = 0; k < cs.size(); ++k) {
    std::string f = "crossings[" + std::to_string(k) + "]";
    DesignCrossing c;
    c.id = (int)r.integer(r.get(cs[k], "id", f), f + ".id", (long long)k, (long long)k);
    c.node = (int)r.integer(r.get(cs[k], "node", f), f + ".node", -1, INT_MAX);
    c.position = r.point(r.get(cs[k], "position", f), f + ".position");
    c.normal = r.point(r.get(cs[k], "normal", f), f + ".normal");
    c.ribbonA = (int)r.integer(r.get(cs[k], "ribbon_a", f), f + ".ribbon_a", -1, nr - 1);
    c.ribbonB = (int)r.integer(r.get(cs[k], "ribbon_b", f), f + ".ribbon_b", -1, nr - 1);
    c.type = (int)r.integer(r.get(cs[k], "type", f), f + ".type", -1, 1);
    if (cs[k].contains("separation_force")) c.separationForce = r.number(cs[k]["separation_force"], f + ".separation_force");
    if (cs[k].contains("feature")) c.feature = cs[k]["feature"].is_boolean() && cs[k]["feature"].get<bool>();
    d.crossings.push_back(c);
  }
  for (size_t k = 0; k < rs.size(); ++k) {
    std::string f = "ribbons[" + std::to_string(k) + "]";
    const json& rj = rs[k];
    DesignRibbon rb;
    rb.id = (int)r.integer(r.get(rj, "id", f), f + ".id", (long long)k, (long long)k);
    rb.label = r.string(r.get(rj, "label", f), f + ".label");
    const json& cl = r.get(rj, "closed", f);
    if (!cl.is_boolean()) r.fail(f + ".closed", "expected true or false");
    rb.closed = cl.get<bool>();
    const json& segs = r.get(rj, "segments", f);
    if (!segs.is_array()) r.fail(f + ".segments", "expected an array");
    for (size_t s = 0; s < segs.size(); ++s)
      rb.segments.push_back((int)r.integer(segs[s], f + ".segments", 0, INT_MAX));
    rb.restLengths = r.numbers(r.get(rj, "rest_lengths", f), f + ".rest_lengths");
    rb.turningAngles = r.numbers(r.get(rj, "turning_angles", f), f + ".turning_angles");
    rb.widths = r.numbers(r.get(rj, "widths", f), f + ".widths");
    const size_t ne = rb.restLengths.size();
    if (ne == 0) r.fail(f + ".rest_lengths", "empty");
    if (rb.turningAngles.size() != ne) r.fail(f + ".turning_angles", "needs one entry per edge (" + std::to_string(ne) + ")");
    if (rb.widths.size() != ne) r.fail(f + ".widths", "needs one entry per edge (" + std::to_string(ne) + ")");
    for (double l : rb.restLengths) if (!(l > 0)) r.fail(f + ".rest_lengths", "every rest length must be positive");
    for (double w : rb.widths) if (!(w > 0)) r.fail(f + ".widths", "every width must be positive");
    for (double a : rb.turningAngles) if (std::fabs(a) >= M_PI) r.fail(f + ".turning_angles", "turn of 180 degrees or more");
    const json& refs = r.get(rj, "crossings", f);
    if (!refs.is_array()) r.fail(f + ".crossings", "expected an array");
    for (size_t c = 0; c < refs.size(); ++c) {
      std::string fc = f + ".crossings[" + std::to_string(c) + "]";
      RibbonCrossingRef ref;
      ref.crossing = (int)r.integer(r.get(refs[c], "crossing", fc), fc + ".crossing", 0, nc - 1);
      ref.arclength = r.number(r.get(refs[c], "arclength", fc), fc + ".arclength");
      ref.edge = (int)r.integer(r.get(refs[c], "edge", fc), fc + ".edge", 0, (long long)ne - 1);
      const json& ov = r.get(refs[c], "over", fc);
      if (!ov.is_boolean()) r.fail(fc + ".over", "expected true or false");
      ref.over = ov.get<bool>();
      rb.crossings.push_back(ref);
    }
    rb.points = r.points(r.get(rj, "points", f), f + ".points");
    std::vector<Eigen::Vector3d> nrm = r.points(r.get(rj, "normals", f), f + ".normals");
    const size_t np = rb.closed ? ne : ne + 1;
    if (!rb.points.empty() && rb.points.size() != np)
      r.fail(f + ".points", "expected " + std::to_string(np) + " points for " + std::to_string(ne) + " edges");
    if (!nrm.empty() && nrm.size() != ne) r.fail(f + ".normals", "expected one normal per edge");
    for (auto& n : nrm) {
      if (!(n.norm() > 1e-12)) r.fail(f + ".normals", "zero normal");
      n.normalize();
    }
    rb.normals = std::move(nrm);
    d.ribbons.push_back(std::move(rb));
  }
  d.p = r.numbers(r.get(j, "p", ""), "p");
  d.x = r.numbers(r.get(j, "x", ""), "x");
  if (j.contains("source_frames")) d.sourceFrames = r.numbers(j["source_frames"], "source_frames");
  // magnitudes: finite but absurd values (1e300) overflow the solver to inf; nothing in a design
  // is 1e12 times larger than the target's bounding-box diagonal
  {
    const double limit = 1e12 * std::max(1.0, d.bboxDiagonal);
    auto bounded = [&](const std::vector<double>& v, const std::string& field) {
      for (size_t k = 0; k < v.size(); ++k)
        if (std::fabs(v[k]) > limit)
          r.fail(field + "[" + std::to_string(k) + "]", "absurd magnitude (more than 1e12 x the bounding-box diagonal)");
    };
    bounded(d.p, "p");
    bounded(d.x, "x");
    for (size_t k = 0; k < d.ribbons.size(); ++k)
      for (const auto& q : d.ribbons[k].points)
        if (q.cwiseAbs().maxCoeff() > limit)
          r.fail("ribbons[" + std::to_string(k) + "].points", "absurd magnitude (more than 1e12 x the bounding-box diagonal)");
  }
  // exact lengths: p has `resolution` entries per network segment (each segment on one ribbon)
  size_t segments = 0;
  for (const DesignRibbon& rb : d.ribbons) segments += rb.segments.size();
  const size_t np = segments * (size_t)d.resolution;
  if (!d.p.empty() && segments > 0 && d.p.size() != np)
    r.fail("p", "expected " + std::to_string(np) + " design variables (" + std::to_string(segments) +
                    " segments x resolution " + std::to_string(d.resolution) + "), got " + std::to_string(d.p.size()));
  if (!d.p.empty() && d.x.empty()) r.fail("x", "missing: p is given without the state x");
  // source frames: per segment 7 x resolution + 3 numbers, per crossing 6
  const size_t nf = segments * (7 * (size_t)d.resolution + 3) + 6 * d.crossings.size();
  if (!d.sourceFrames.empty() && segments > 0 && d.sourceFrames.size() != nf)
    r.fail("source_frames", "expected " + std::to_string(nf) + " numbers, got " + std::to_string(d.sourceFrames.size()));
  return d;
}

}  // namespace weft
