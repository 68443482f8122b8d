// The weft command-line: one file per subcommand (cmd_<name>.cpp), each adding itself to the
// CLI11 app through an add<Name>Command function. A subcommand's callback stores the work to do
// in `run`; main() runs it inside the error boundary (InputError -> one line, exit 2).
#pragma once
#include <CLI/CLI.hpp>
#include <functional>
#include <string>

namespace weft::app {

using CommandRunner = std::function<int()>;

void addInspectCommand(CLI::App& app, CommandRunner& run);
void addGraphCommand(CLI::App& app, CommandRunner& run);
void addDesignCommand(CLI::App& app, CommandRunner& run);
void addFabCommand(CLI::App& app, CommandRunner& run);
void addRenderCommands(CLI::App& app, CommandRunner& run);  // render, guide
void addBenchCommand(CLI::App& app, CommandRunner& run);
void addDemoCommand(CLI::App& app, CommandRunner& run);
void addGuiCommand(CLI::App& app, CommandRunner& run);
void addCheckCommand(CLI::App& app, CommandRunner& run);    // check (app/cmd_check.cpp)
void addCompareCommand(CLI::App& app, CommandRunner& run);  // compare (app/cmd_compare.cpp)

// Shared option parsing helpers (app/cli_util.cpp).
// Parses "1000x610" into two positive numbers; throws InputError naming the flag.
void parseSize2(const std::string& flag, const std::string& text, double& w, double& h);
// Checks that a file exists and is a regular file; throws InputError("PATH: ...").
void requireInputFile(const std::string& path);

}  // namespace weft::app

namespace weft::app {
// A length flag: bare numbers are model units, a unit suffix (mm, cm, m, in) makes it physical.
struct LengthArg {
  bool given = false;
  bool physical = false;
  double value = 0;  // model units, or millimetres if physical
};
// Parses "0.118", "12mm", "1.5cm", "0.25m", "2in"; throws InputError naming the flag. Zero is
// refused unless allowZero (margins, gaps).
LengthArg parseLength(const std::string& flag, const std::string& text, bool allowZero = false);
}  // namespace weft::app
