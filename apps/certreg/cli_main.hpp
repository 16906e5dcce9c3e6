#pragma once

#include <CLI/CLI.hpp>
#include <vector>

#include "commands.hpp"

namespace certreg::app {

/// Adds an executable's commands to its app; argv is main's.
using AddCommands = std::vector<Command> (*)(CLI::App& app, char** argv);

/// main's body: the app named certreg with `summary`, --version and the commands, the command
/// line parsed into one of them and run. Its exit code; 0 after --help or --version; 2 on a
/// parse error (with CLI11's message) or an escaped exception (reported as "certreg: ...").
int runMain(int argc, char** argv, const char* summary, AddCommands add_commands) noexcept;

}  // namespace certreg::app
