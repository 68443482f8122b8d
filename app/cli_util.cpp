// Small shared helpers for the subcommands: option parsing and input checks.
#include <cmath>
#include <filesystem>
#include <string>

#include "commands.hpp"
#include "weft/errors.hpp"
#include "weft/file_util.hpp"

namespace weft::app {

void parseSize2(const std::string& flag, const std::string& text, double& w, double& h) {
  auto x = text.find_first_of("xX");
  try {
    if (x == std::string::npos) throw std::invalid_argument("no x");
    size_t p1 = 0, p2 = 0;
    std::string a = text.substr(0, x), b = text.substr(x + 1);
    w = std::stod(a, &p1);
    h = std::stod(b, &p2);
    if (p1 != a.size() || p2 != b.size()) throw std::invalid_argument("trailing");
  } catch (const std::exception&) {
    throw InputError(flag + ": expected WIDTHxHEIGHT (e.g. 1000x610), got '" + text + "'");
  }
  if (!(w > 0) || !(h > 0) || !std::isfinite(w) || !std::isfinite(h))
    throw InputError(flag + ": both sizes must be positive and finite, got '" + text + "'");
}

void requireInputFile(const std::string& path) { requireRegularFile(path); }

}  // namespace weft::app

namespace weft::app {

LengthArg parseLength(const std::string& flag, const std::string& text, bool allowZero) {
  LengthArg a;
  if (text.empty()) return a;
  a.given = true;
  size_t pos = 0;
  double v = 0;
  try {
    v = std::stod(text, &pos);
  } catch (const std::exception&) {
    throw InputError(flag + ": expected a length such as 0.12 (model units) or 12mm, got '" + text + "'");
  }
  std::string unit = text.substr(pos);
  double scale = 0;
  if (unit.empty()) scale = 0;
  else if (unit == "mm") scale = 1;
  else if (unit == "cm") scale = 10;
  else if (unit == "m") scale = 1000;
  else if (unit == "in") scale = 25.4;
  else throw InputError(flag + ": unknown unit '" + unit + "' (use mm, cm, m, in, or none for model units)");
  if (allowZero && v == 0 && std::isfinite(v)) {
    // 0 needs no unit
  } else if (!std::isfinite(v) || !(v > 0)) {
    throw InputError(flag + (allowZero ? ": must be a length >= 0, got '" : ": must be a positive length, got '") + text + "'");
  }
  a.physical = scale > 0;
  a.value = a.physical ? v * scale : v;
  return a;
}

}  // namespace weft::app
