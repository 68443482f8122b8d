// Names of the automatic graph methods (weft/auto_graph.hpp GraphMethod) for the CLI and files.
#include "weft/auto_graph.hpp"
#include "weft/errors.hpp"

namespace weft {

GraphMethod parseGraphMethod(const std::string& text, const std::string& flag) {
  if (text == "isotropic") return GraphMethod::Isotropic;
  if (text == "field") return GraphMethod::FieldAligned;
  throw InputError(flag + ": expected isotropic or field, got '" + text + "'");
}

const char* graphMethodName(GraphMethod method) {
  return method == GraphMethod::FieldAligned ? "field" : "isotropic";
}

}  // namespace weft
