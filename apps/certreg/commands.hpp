#pragma once

#include <CLI/CLI.hpp>
#include <functional>

namespace certreg::app {

/// A subcommand and the function that runs it once parsed, returning the exit code.
struct Command {
  CLI::App* subcommand;
  std::function<int()> run;
};

Command addSolveCommand(CLI::App& app);
Command addGenerateCommand(CLI::App& app);
Command addEvalCommand(CLI::App& app);
Command addSoakCommand(CLI::App& app);
#ifdef CERTREG_HAVE_PCL
Command addIcpCommand(CLI::App& app);
Command addSceneCommand(CLI::App& app);
#endif

}  // namespace certreg::app
