// certreg-pcl: the commands of certreg that need PCL, which certreg hands over to it
// (commands.hpp).
#include <CLI/CLI.hpp>
#include <vector>

#include "cli_main.hpp"
#include "commands.hpp"

namespace {

std::vector<certreg::app::Command> addCommands(CLI::App& app, char** /*argv*/) {
  return {certreg::app::addIcpCommand(app), certreg::app::addAlignCommand(app),
          certreg::app::addSceneCommand(app), certreg::app::addMultiViewCommand(app)};
}

}  // namespace

int main(int argc, char** argv) {
  return certreg::app::runMain(
      argc, argv, "certreg: certified globally optimal 3D registration (the commands with PCL)",
      addCommands);
}
