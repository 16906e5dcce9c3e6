#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "cli_main.hpp"
#include "commands.hpp"

namespace {

using certreg::app::Command;

// Replaces this process by certreg-pcl, from this executable's directory, with the same
// arguments; returns only when that fails.
int runPclExecutable(char** argv) {
  std::string self(4096, '\0');
  const ssize_t length = readlink("/proc/self/exe", self.data(), self.size());
  const std::string directory =
      length > 0 ? self.substr(0, self.rfind('/', static_cast<std::size_t>(length)) + 1) : "";
  const std::string path = directory + certreg::app::kPclExecutable;
  argv[0] = const_cast<char*>(path.c_str());
  execv(path.c_str(), argv);
  std::fprintf(stderr, "certreg: cannot run %s: %s\n", path.c_str(), std::strerror(errno));
  return 2;
}

// A command of certreg-pcl: its arguments, --help included, are left for certreg-pcl to parse.
Command addPclCommand(CLI::App& app, const char* name, const char* summary, char** argv) {
  CLI::App* command = app.add_subcommand(name, summary);
  command->prefix_command()->allow_extras()->set_help_flag();
  return {command, [argv] { return runPclExecutable(argv); }};
}

std::vector<Command> addCommands(CLI::App& app, char** argv) {
  std::vector<Command> commands = {
      certreg::app::addSolveCommand(app), certreg::app::addGenerateCommand(app),
      certreg::app::addEvalCommand(app), certreg::app::addSoakCommand(app),
      certreg::app::addPoseGraphCommand(app)};
#ifdef CERTREG_HAVE_PCL
  commands.push_back(addPclCommand(app, "icp", certreg::app::kIcpSummary, argv));
  commands.push_back(addPclCommand(app, "align", certreg::app::kAlignSummary, argv));
  commands.push_back(addPclCommand(app, "scene", certreg::app::kSceneSummary, argv));
  commands.push_back(addPclCommand(app, "multiview", certreg::app::kMultiViewSummary, argv));
#else
  (void)argv;
#endif
  return commands;
}

}  // namespace

int main(int argc, char** argv) {
  return certreg::app::runMain(argc, argv, "certreg: certified globally optimal 3D registration",
                               addCommands);
}
