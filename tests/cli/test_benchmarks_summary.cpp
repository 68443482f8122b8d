// docs/benchmarks.md is generated from the kept records in docs/benchmarks/*.json by
// docs/benchmarks/make_summary.py: the committed page must equal the script's output (so it cannot
// drift from the records), and the check must notice a record that changed.
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "run_process.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;

namespace {
const fs::path kSource = WEFT_SOURCE_DIR;
const fs::path kScript = kSource / "docs" / "benchmarks" / "make_summary.py";
}  // namespace

TEST_CASE("docs/benchmarks.md equals make_summary.py's output on the kept records", "[docs][bench]") {
  REQUIRE(fs::exists(kScript));
  size_t records = 0;
  for (const auto& e : fs::directory_iterator(kScript.parent_path())) records += e.path().extension() == ".json";
  REQUIRE(records >= 1);
  const auto r = weft::test::runProcess({"/usr/bin/env", "python3", kScript.string(), "--check"});
  INFO("stderr: " << r.err);
  CHECK(r.exitCode == 0);
}

TEST_CASE("make_summary.py --check fails when a record no longer matches the page", "[docs][bench]") {
  const fs::path dir = weft::test::tempDir("bench-summary");
  const fs::path recs = dir / "records";
  fs::create_directories(recs);
  for (const auto& e : fs::directory_iterator(kScript.parent_path()))
    if (e.path().extension() == ".json") fs::copy_file(e.path(), recs / e.path().filename());
  const fs::path page = dir / "benchmarks.md";
  auto r = weft::test::runProcess({"/usr/bin/env", "python3", kScript.string(), recs.string(), page.string()});
  REQUIRE(r.exitCode == 0);
  const std::string first = weft::test::slurpFile(page);
  CHECK(first.find("# Benchmarks") != std::string::npos);
  r = weft::test::runProcess({"/usr/bin/env", "python3", kScript.string(), recs.string(), page.string(), "--check"});
  CHECK(r.exitCode == 0);
  // a new record changes the page: the check must fail until the page is regenerated
  {
    nlohmann::json extra = {{"schema", "weft.bench/1"}, {"suite", "equilibrium"}, {"commit", "test"},
                            {"date", "2099-01-01T00:00:00Z"}, {"machine", {{"cores", 2}}},
                            {"parameters", {{"resolution", 5}}},
                            {"models", {{{"name", "made_up"}, {"newton_iterations", 3}, {"energy", 1.5}}}}};
    std::ofstream(recs / "zz-test.json") << extra.dump(1);
  }
  r = weft::test::runProcess({"/usr/bin/env", "python3", kScript.string(), recs.string(), page.string(), "--check"});
  CHECK(r.exitCode == 1);
  CHECK(r.err.find("out of date") != std::string::npos);
  fs::remove_all(dir);
}
