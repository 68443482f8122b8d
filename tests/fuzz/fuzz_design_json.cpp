// libFuzzer target: the design.json loader (weft::parseDesign). Any input must load into a
// consistent Design (per-edge arrays of equal length, references in range) or throw
// weft::InputError.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "weft/design.hpp"
#include "weft/errors.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string bytes(reinterpret_cast<const char*>(data), size);
  try {
    weft::Design d = weft::parseDesign(bytes, "fuzz.json");
    for (const auto& r : d.ribbons) {
      if (r.restLengths.empty() || r.turningAngles.size() != r.restLengths.size() ||
          r.widths.size() != r.restLengths.size())
        std::abort();
      for (const auto& c : r.crossings)
        if (c.crossing < 0 || c.crossing >= (int)d.crossings.size() || c.edge < 0 ||
            c.edge >= (int)r.restLengths.size())
          std::abort();
    }
  } catch (const weft::InputError&) {
  }
  return 0;
}
