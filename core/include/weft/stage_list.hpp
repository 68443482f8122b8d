// The stage list of `weft design --stages` and the UI's "Stages" field, parsed in one place.
#pragma once
#include <set>
#include <string>

namespace weft {

// A comma list of stages: 1, 2, 3, flip (I, II, III accepted), all (= 1, 2, 3, flip) or none.
// Blanks around an item and empty items are ignored ("1, 2" = "1,2"). Returns the set
// DesignOptions::stages takes; throws InputError naming `what` ("--stages", "Stages") on an
// unknown stage or a list without any stage.
std::set<std::string> parseStageList(const std::string& text, const std::string& what);

}  // namespace weft
