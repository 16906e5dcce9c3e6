#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <vector>

#include "certreg/version.hpp"
#include "commands.hpp"

namespace {

int run(int argc, char** argv) {
  CLI::App app{"certreg: certified globally optimal 3D registration"};
  app.set_version_flag("--version", "certreg " CERTREG_VERSION);
  app.require_subcommand(1);
  std::vector<certreg::app::Command> commands = {
      certreg::app::addSolveCommand(app), certreg::app::addGenerateCommand(app),
      certreg::app::addEvalCommand(app), certreg::app::addSoakCommand(app)};
#ifdef CERTREG_HAVE_PCL
  commands.push_back(certreg::app::addIcpCommand(app));
  commands.push_back(certreg::app::addSceneCommand(app));
#endif
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& error) {
    return app.exit(error) == 0 ? 0 : 2;
  }
  for (const certreg::app::Command& command : commands) {
    if (command.subcommand->parsed()) return command.run();
  }
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& error) {
    std::fprintf(stderr, "certreg: %s\n", error.what());
  } catch (...) {
    std::fprintf(stderr, "certreg: unknown error\n");
  }
  return 2;
}
