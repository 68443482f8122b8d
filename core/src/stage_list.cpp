// parseStageList (see weft/stage_list.hpp).
#include "weft/stage_list.hpp"

#include <sstream>

#include "weft/errors.hpp"

namespace weft {

std::set<std::string> parseStageList(const std::string& text, const std::string& what) {
  std::set<std::string> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    item.erase(0, item.find_first_not_of(" \t"));
    item.erase(item.find_last_not_of(" \t") + 1);
    if (item.empty()) continue;
    if (item == "all") {
      out.insert({"1", "2", "3", "flip"});
      continue;
    }
    if (item == "I") item = "1";
    if (item == "II") item = "2";
    if (item == "III") item = "3";
    if (item != "1" && item != "2" && item != "3" && item != "flip" && item != "none")
      throw InputError(what + ": unknown stage '" + item + "' (use 1,2,3,flip, all or none)");
    out.insert(item);
  }
  if (out.empty()) throw InputError(what + ": empty list (use 1,2,3,flip, all or none)");
  return out;
}

}  // namespace weft
