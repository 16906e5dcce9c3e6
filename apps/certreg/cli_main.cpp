#include "cli_main.hpp"

#include <cstdio>
#include <exception>

#ifdef __GLIBC__
#include <malloc.h>
#endif

#include "certreg/version.hpp"

namespace certreg::app {

namespace {

int parseAndRun(int argc, char** argv, const char* summary, AddCommands add_commands) {
  CLI::App app{summary, "certreg"};
  app.set_version_flag("--version", "certreg " CERTREG_VERSION);
  app.require_subcommand(1);
  const std::vector<Command> commands = add_commands(app, argv);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& error) {
    return app.exit(error) == 0 ? 0 : 2;
  }
  for (const Command& command : commands) {
    if (command.subcommand->parsed()) return command.run();
  }
  return 2;
}

}  // namespace

int runMain(int argc, char** argv, const char* summary, AddCommands add_commands) noexcept {
#ifdef __GLIBC__
  // Commands run the same solve file after file, allocating the same large buffers each time:
  // keep them in the heap instead of mapping and unmapping them (with their page faults) every
  // file. 0.3 ms of 2.2 a file of 1000 correspondences at 80% outliers (solve --robust).
  mallopt(M_MMAP_THRESHOLD, 64 << 20);
  mallopt(M_TRIM_THRESHOLD, 128 << 20);
#endif
  try {
    return parseAndRun(argc, argv, summary, add_commands);
  } catch (const std::exception& error) {
    std::fprintf(stderr, "certreg: %s\n", error.what());
  } catch (...) {
    std::fprintf(stderr, "certreg: unknown error\n");
  }
  return 2;
}

}  // namespace certreg::app
