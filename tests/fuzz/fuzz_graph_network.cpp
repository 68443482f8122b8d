// libFuzzer target: the weaving-graph OBJ reader and validation (weft::parseGraphObj), then the
// graph -> RibbonNetwork builder (ribbon tracing, crossings, over/under) and its statistics.
// A valid graph must build a network or be refused with weft::InputError; nothing else.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "weft/errors.hpp"
#include "weft/mesh_io.hpp"
#include "weft/ribbon_network.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string bytes(reinterpret_cast<const char*>(data), size);
  weft::WeaveGraph g;
  try {
    g = weft::parseGraphObj(bytes, "fuzz.obj");
  } catch (const weft::InputError&) {
    return 0;
  }
  for (const auto& e : g.edges)
    if (e[0] < 0 || e[1] < 0 || e[0] >= (int)g.nodes.size() || e[1] >= (int)g.nodes.size() || e[0] == e[1]) std::abort();
  try {
    weft::RibbonNetwork net = weft::RibbonNetwork::build(g, "fuzz.obj");
    auto st = net.stats(5);
    if (st.crossings < 0 || st.ribbons <= 0) std::abort();
  } catch (const weft::InputError&) {
  }
  return 0;
}
