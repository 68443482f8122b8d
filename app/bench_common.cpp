// What the `weft bench` suites share: reading and checking models.json (the paper's per-model
// parameters and Table 1 figures), the --models list, peak memory and the load average. A
// malformed models.json is bad input: one InputError naming the file and the model.
#include <sys/resource.h>

#include <cstdlib>
#include <filesystem>
#include <sstream>

#include "bench_suites.hpp"
#include "weft/errors.hpp"
#include "weft/file_util.hpp"

namespace weft::app {

using nlohmann::json;

std::vector<std::string> splitList(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    const auto b = item.find_first_not_of(" \t"), e = item.find_last_not_of(" \t");
    if (b != std::string::npos) out.push_back(item.substr(b, e - b + 1));
  }
  return out;
}

double peakRssMb() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_maxrss / 1024.0;  // kB on Linux
}

double loadAverage() {
  double l[1] = {0};
  return getloadavg(l, 1) == 1 ? l[0] : -1;
}

json readModelsJson(const std::string& dataDir) {
  const std::string path = (std::filesystem::path(dataDir) / "models.json").string();
  if (!std::filesystem::is_regular_file(path)) throw InputError(path, 0, "cannot read models.json (--data must hold it)");
  json j;
  try {
    j = json::parse(readFileBytes(path));
  } catch (const json::exception& e) {
    throw InputError(path, 0, std::string("not valid JSON: ") + e.what());
  }
  if (!j.is_object() || !j.contains("models") || !j["models"].is_array()) throw InputError(path, 0, "no \"models\" array");
  return j;
}

namespace {

BenchModel parseModel(const json& m, const std::string& path) {
  BenchModel b;
  if (!m.is_object() || !m.contains("name") || !m["name"].is_string())
    throw InputError(path, 0, "a \"models\" entry without a \"name\" string");
  b.name = m["name"].get<std::string>();
  auto bad = [&](const std::string& what) { return InputError(path, 0, b.name + ": " + what); };
  auto number = [&](const char* key, double fallback, bool required) {
    if (!m.contains(key) || m[key].is_null()) {
      if (required) throw bad(std::string(key) + " missing");
      return fallback;
    }
    if (!m[key].is_number()) throw bad(std::string(key) + " is not a number");
    return m[key].get<double>();
  };
  auto flag = [&](const char* key) {
    if (!m.contains(key)) return false;
    if (!m[key].is_boolean()) throw bad(std::string(key) + " is not true/false");
    return m[key].get<bool>();
  };
  b.width = number("ribbon_width", 0, true);
  b.thickness = number("ribbon_thickness", 0, true);
  if (!(b.width > 0) || !(b.thickness > 0)) throw bad("ribbon_width and ribbon_thickness must be > 0");
  b.variableWidth = flag("variable_width");
  if (b.variableWidth) {
    const json& r = m.contains("width_scale_range") ? m["width_scale_range"] : json();
    if (!r.is_array() || r.size() != 2 || !r[0].is_number() || !r[1].is_number() ||
        !(r[0].get<double>() > 0) || !(r[1].get<double>() >= r[0].get<double>()))
      throw bad("variable_width needs width_scale_range [lo, hi] with 0 < lo <= hi");
    b.widthScale[0] = r[0].get<double>();
    b.widthScale[1] = r[1].get<double>();
  }
  b.fixBoundary = flag("fix_boundary");
  b.twoStagesOnly = flag("two_stages_only");
  if (m.contains("feature_weights")) {
    if (!m["feature_weights"].is_string()) throw bad("feature_weights is not a string");
    const auto parts = splitList(m["feature_weights"].get<std::string>());
    if (!parts.empty() && parts[0] != "-1") {
      try {
        size_t used = 0;
        b.featureJointWeight = std::stod(parts[0], &used);
        if (used != parts[0].size()) throw std::invalid_argument(parts[0]);
        if (parts.size() > 1) {
          b.featureMultiplier = std::stod(parts[1], &used);
          if (used != parts[1].size()) throw std::invalid_argument(parts[1]);
        }
        for (size_t k = 2; k < parts.size(); ++k) {
          b.featureCrossings.push_back(std::stoi(parts[k], &used));
          if (used != parts[k].size()) throw std::invalid_argument(parts[k]);
        }
      } catch (const std::exception&) {
        throw bad("feature_weights: expected \"a, m, i1, i2, ...\" or \"-1\"");
      }
      b.hasFeatures = true;
    }
  }
  b.paperSimFit = number("paper_sim_fit", 0, false);
  if (m.contains("paper_seconds") && m["paper_seconds"].is_object()) b.paperSeconds = m["paper_seconds"];
  return b;
}

}  // namespace

std::vector<BenchModel> selectModels(const json& models, const std::string& dataDir, const std::string& names) {
  const std::string path = (std::filesystem::path(dataDir) / "models.json").string();
  std::vector<BenchModel> out;
  const std::vector<std::string> wanted = splitList(names);
  if (wanted.empty()) {
    for (const auto& m : models["models"]) out.push_back(parseModel(m, path));
    return out;
  }
  for (const auto& name : wanted) {
    const json* entry = nullptr;
    for (const auto& m : models["models"])
      if (m.is_object() && m.value("name", std::string()) == name) entry = &m;
    if (!entry) throw InputError(path, 0, "no model \"" + name + "\" (from --models/--model)");
    out.push_back(parseModel(*entry, path));
  }
  return out;
}

}  // namespace weft::app
