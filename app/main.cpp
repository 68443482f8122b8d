// weft: entry point. Parses the command line (CLI11), runs one subcommand inside the error
// boundary: InputError -> "weft: <file>:<line>: <problem>" on stderr, exit 2; any other
// exception -> "weft: internal error: ...", exit 1. Messages are printed as one line with control
// characters escaped (a file name with a newline or an ANSI escape sequence in it).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <iostream>

#include "commands.hpp"
#include "weft/errors.hpp"
#include "process_policy.hpp"
#include "weft/file_util.hpp"

int main(int argc, char** argv) {
  using namespace weft::app;
  CLI::App app{"weft: design woven 3D surfaces from flat curved ribbons, and everything needed to build them"};
  app.require_subcommand(1);
  // process-wide policies (app/process_policy.hpp), given before the command: weft --no-heap-tuning bench ...
  bool noHeapTuning = false;
  int blasThreads = 1;
  app.add_flag("--no-heap-tuning", noHeapTuning,
               "Keep glibc's default heap instead of the huge-page heap for large solver arrays (results are the same; "
               "also WEFT_HEAP_TUNING=0)");
  app.add_option("--blas-threads", blasThreads,
                 "OpenBLAS threads when OpenBLAS is the BLAS (used by --solver cholmod only; 0 = OpenBLAS's choice)")
      ->capture_default_str();
  app.set_version_flag("--version", "weft 0.1.0");
  CommandRunner run;
  // -- subcommands (one line each) --
  addDemoCommand(app, run);
  addInspectCommand(app, run);
  addGraphCommand(app, run);
  addDesignCommand(app, run);
  addFabCommand(app, run);
  addRenderCommands(app, run);
  addBenchCommand(app, run);
  addGuiCommand(app, run);
  addCheckCommand(app, run);
  addCompareCommand(app, run);
  // -- end subcommands --
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "weft: " << weft::printable(e.what()) << " (see weft --help)\n";
    return 2;
  } catch (const weft::InputError& e) {
    std::cerr << "weft: " << weft::printable(e.what()) << "\n";
    return 2;
  }
  if (!run) return 0;
  if (!noHeapTuning) tuneHeapForLargeArrays();
  limitBlasThreads(blasThreads);
  try {
    return run();
  } catch (const weft::InputError& e) {
    std::cerr << "weft: " << weft::printable(e.what()) << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "weft: internal error: " << weft::printable(e.what()) << "\n";
    return 1;
  }
}
