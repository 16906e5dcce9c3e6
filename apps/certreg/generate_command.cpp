#include <cstddef>
#include <fstream>
#include <iostream>
#include <memory>
#include <random>
#include <string>

#include "certreg/tools/correspondence_file.hpp"
#include "certreg/tools/synthetic.hpp"
#include "commands.hpp"
#include "validators.hpp"

namespace certreg::app {

namespace {

struct GenerateOptions {
  int points = -1;
  int lines = -1;
  int planes = -1;
  int m_hat = 10;
  double sigma = 0.1;
  double outliers = 0.0;
  std::uint64_t seed = 1;
  std::string output;
};

int runGenerate(const GenerateOptions& options) {
  std::mt19937_64 rng(options.seed);
  SyntheticSettings settings;
  settings.sigma = options.sigma;
  settings.outlier_fraction = options.outliers;
  if (options.points >= 0 || options.lines >= 0 || options.planes >= 0) {
    settings.mix = {std::max(options.points, 0), std::max(options.lines, 0),
                    std::max(options.planes, 0)};
  } else {
    settings.mix = randomMix(options.m_hat, rng);
  }
  const SyntheticProblem problem = generateProblem(settings, rng);
  std::ofstream file;
  if (!options.output.empty()) {
    file.open(options.output);
    if (!file) {
      std::cerr << options.output << ": cannot write file\n";
      return 2;
    }
  }
  std::ostream& out = options.output.empty() ? std::cout : file;
  out.precision(17);
  out << "# certreg generate: " << settings.mix.points << " points, " << settings.mix.lines
      << " lines, " << settings.mix.planes << " planes (m_hat " << settings.mix.effectiveCount()
      << "), sigma " << options.sigma << ", seed " << options.seed << "\n";
  out << "# true R_target_source (row-major):";
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) out << ' ' << problem.R_target_source(i, j);
  }
  out << "\n# true t_target_source: " << problem.t_target_source.x() << ' '
      << problem.t_target_source.y() << ' ' << problem.t_target_source.z() << "\n";
  if (!problem.outliers.empty()) {
    out << "# outliers (0-based):";
    for (const std::size_t i : problem.outliers) out << ' ' << i;
    out << "\n";
  }
  writeCorrespondences(out, problem.correspondences);
  return 0;
}

}  // namespace

Command addGenerateCommand(CLI::App& app) {
  auto options = std::make_shared<GenerateOptions>();
  CLI::App* command =
      app.add_subcommand("generate", "Write a random problem (paper sec. 5.1) in the file format");
  command->add_option("--points", options->points, "Point-to-point correspondences")
      ->check(nonNegativeFinite());
  command->add_option("--lines", options->lines, "Point-to-line correspondences")
      ->check(nonNegativeFinite());
  command->add_option("--planes", options->planes, "Point-to-plane correspondences")
      ->check(nonNegativeFinite());
  command->add_option("--mhat", options->m_hat, "Random mix adding up to this m_hat")
      ->check(positiveFinite());
  command->add_option("--sigma", options->sigma, "Gaussian noise on the measured points")
      ->check(nonNegativeFinite());
  command
      ->add_option("--outliers", options->outliers,
                   "Fraction of correspondences whose target is replaced by a random point")
      ->check(finiteRange(0.0, 1.0));
  command->add_option("--seed", options->seed, "Random seed");
  command->add_option("-o,--output", options->output, "Output file (default: stdout)");
  return {command, [options] { return runGenerate(*options); }};
}

}  // namespace certreg::app
