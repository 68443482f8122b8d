// Helpers shared by the test suites: where the reference models are, temporary folders,
// and running the weft executable. Tests never write into the working directory.
#pragma once
#include <filesystem>
#include <string>
#include <cstdlib>
#include <random>

namespace weft::test {

// ../shared/data/reference, or an empty path when this clone has no ../shared.
inline std::filesystem::path referenceDir() {
  std::filesystem::path p = std::filesystem::path(WEFT_SHARED_DIR) / "data" / "reference";
  if (std::filesystem::exists(p / "models.json")) return p;
  return {};
}

// Use at the top of a test that needs the reference models: skips with a message when absent.
#define WEFT_REQUIRE_REFERENCE(dirVar)                                                        \
  const std::filesystem::path dirVar = ::weft::test::referenceDir();                          \
  if (dirVar.empty()) {                                                                       \
    WARN("skipped: ../shared/data/reference not found (a clone without ../shared)");          \
    return;                                                                                   \
  }

// A fresh, empty temporary folder unique to this call.
inline std::filesystem::path tempDir(const std::string& tag) {
  static std::mt19937_64 rng(std::random_device{}());
  auto base = std::filesystem::temp_directory_path() /
              ("weft-test-" + tag + "-" + std::to_string(rng() % 100000000));
  std::filesystem::remove_all(base);
  std::filesystem::create_directories(base);
  return base;
}

inline std::string weftBinary() { return WEFT_BINARY; }

}  // namespace weft::test
