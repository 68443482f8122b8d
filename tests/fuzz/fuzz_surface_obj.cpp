// libFuzzer target: the target-surface OBJ reader (weft::parseSurfaceObj). Any input must either
// parse into a valid mesh (indices in range, finite coordinates) or throw weft::InputError;
// anything else (a crash, another exception, a sanitizer report) is a finding.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "weft/errors.hpp"
#include "weft/mesh_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string bytes(reinterpret_cast<const char*>(data), size);
  try {
    weft::TriangleMesh m = weft::parseSurfaceObj(bytes, "fuzz.obj");
    if (m.F.rows() == 0 || !m.V.allFinite()) std::abort();
    if (m.F.minCoeff() < 0 || m.F.maxCoeff() >= m.V.rows()) std::abort();
  } catch (const weft::InputError&) {
  }
  return 0;
}
