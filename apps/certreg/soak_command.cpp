#include <unistd.h>

#include <chrono>
#include <iostream>
#include <memory>
#include <thread>

#include "commands.hpp"
#include "soak.hpp"
#include "validators.hpp"

namespace certreg::app {

namespace {

struct SoakOptions {
  std::uint64_t problems = 100000;
  std::uint64_t seed = 1;
  int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  int oracle_starts = 8;
};

int runSoak(const SoakOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  const soak::Report report = soak::run(options.seed, options.problems, options.threads,
                                        options.oracle_starts, isatty(STDERR_FILENO) != 0);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  report.print(std::cout);
  std::cout << "seed " << options.seed << ", " << options.oracle_starts
            << " oracle starts a certified problem, " << seconds << " s\n";
  std::cout << (report.passed() ? "PASSED" : "FAILED") << "\n";
  return report.passed() ? 0 : 1;
}

}  // namespace

Command addSoakCommand(CLI::App& app) {
  auto options = std::make_shared<SoakOptions>();
  CLI::App* command = app.add_subcommand(
      "soak", "Random problems across the hard corners, each certificate checked independently");
  command->add_option("--problems", options->problems, "Number of problems")
      ->check(positiveFinite())
      ->capture_default_str();
  command->add_option("--seed", options->seed, "Random seed")->capture_default_str();
  command->add_option("--threads", options->threads, "Worker threads")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  command
      ->add_option("--oracle-starts", options->oracle_starts,
                   "Local searches from random rotations that must not beat a certified cost")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  return {command, [options] { return runSoak(*options); }};
}

}  // namespace certreg::app
