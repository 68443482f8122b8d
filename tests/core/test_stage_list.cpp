// parseStageList (weft/stage_list.hpp): the one parser of `weft design --stages` and the UI's
// "Stages" field (they used to differ on blanks).
#include <catch2/catch.hpp>

#include "weft/errors.hpp"
#include "weft/stage_list.hpp"

using Stages = std::set<std::string>;

TEST_CASE("stage list: stages, aliases, all and blanks", "[stages]") {
  CHECK(weft::parseStageList("1,2", "--stages") == Stages{"1", "2"});
  CHECK(weft::parseStageList(" 1 , 2\t", "--stages") == Stages{"1", "2"});
  CHECK(weft::parseStageList("1,,2,", "--stages") == Stages{"1", "2"});
  CHECK(weft::parseStageList("I,II,III", "--stages") == Stages{"1", "2", "3"});
  CHECK(weft::parseStageList("all", "--stages") == Stages{"1", "2", "3", "flip"});
  CHECK(weft::parseStageList("flip", "--stages") == Stages{"flip"});
  CHECK(weft::parseStageList("none", "--stages") == Stages{"none"});
}

TEST_CASE("stage list: unknown stages and empty lists are input errors naming the field", "[stages]") {
  CHECK_THROWS_WITH(weft::parseStageList("1,banana", "--stages"), Catch::Contains("--stages: unknown stage 'banana'"));
  CHECK_THROWS_WITH(weft::parseStageList("7", "Stages"), Catch::Contains("Stages: unknown stage '7'"));
  CHECK_THROWS_AS(weft::parseStageList("", "--stages"), weft::InputError);
  CHECK_THROWS_WITH(weft::parseStageList(" , ", "--stages"), Catch::Contains("--stages: empty list"));
}
