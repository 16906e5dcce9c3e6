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
Command addPoseGraphCommand(CLI::App& app);

/// The commands that need PCL run in the executable certreg-pcl, so that the others start
/// without loading PCL and VTK; certreg hands them over with their arguments.
inline constexpr const char* kPclExecutable = "certreg-pcl";
inline constexpr const char* kIcpSummary =
    "Register two clouds (PCD or PLY) with PCL's ICP and a certified step";
inline constexpr const char* kSceneSummary =
    "Write two partly overlapping scans of a building-like scene and their true pose";
inline constexpr const char* kAlignSummary =
    "Register two clouds with no initial guess: FPFH matches, the robust certified estimate, ICP";
inline constexpr const char* kMultiViewSummary =
    "Register several clouds jointly: chained alignments, then the certified multi-view solve";
Command addIcpCommand(CLI::App& app);
Command addMultiViewCommand(CLI::App& app);
Command addAlignCommand(CLI::App& app);
Command addSceneCommand(CLI::App& app);

}  // namespace certreg::app
