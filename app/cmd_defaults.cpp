// Weak default registrations: a subcommand whose module has not been built into this binary is
// simply not offered (it does not appear in --help). Each cmd_<name>.cpp provides the strong
// definition that replaces the default here.
#include "commands.hpp"

namespace weft::app {

__attribute__((weak)) void addInspectCommand(CLI::App&, CommandRunner&) {}
__attribute__((weak)) void addGraphCommand(CLI::App&, CommandRunner&) {}
__attribute__((weak)) void addDesignCommand(CLI::App&, CommandRunner&) {}
__attribute__((weak)) void addFabCommand(CLI::App&, CommandRunner&) {}
__attribute__((weak)) void addRenderCommands(CLI::App&, CommandRunner&) {}
__attribute__((weak)) void addBenchCommand(CLI::App&, CommandRunner&) {}
__attribute__((weak)) void addDemoCommand(CLI::App&, CommandRunner&) {}
__attribute__((weak)) void addGuiCommand(CLI::App&, CommandRunner&) {}

}  // namespace weft::app
