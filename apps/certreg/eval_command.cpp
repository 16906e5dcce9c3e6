#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "certreg/tools/correspondence_file.hpp"
#include "commands.hpp"
#include "evaluation.hpp"

namespace certreg::app {

namespace {

struct EvalOptions {
  std::string m_hat = "7:15";
  std::string sigma = "0.1";
  int trials = 100;
  std::uint64_t seed = 1;
  std::string methods = "strengthened,olsson,local";
  std::string csv;
  std::string label;
  std::string save_uncertified;  // directory for problems without a certified optimum
  int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  std::string file;  // subsets only
};

/// "7,10,14", "7:15" (inclusive, step 1) or "0:0.5:0.1", and any comma-separated mix.
std::optional<std::vector<double>> parseValues(const std::string& text) {
  std::vector<double> values;
  std::stringstream items(text);
  std::string item;
  while (std::getline(items, item, ',')) {
    std::vector<double> bounds;
    std::stringstream parts(item);
    std::string part;
    while (std::getline(parts, part, ':')) {
      try {
        std::size_t used = 0;
        bounds.push_back(std::stod(part, &used));
        if (used != part.size()) return std::nullopt;
      } catch (const std::exception&) {
        return std::nullopt;
      }
    }
    if (bounds.size() == 1) {
      values.push_back(bounds[0]);
    } else if (bounds.size() == 2 || bounds.size() == 3) {
      const double step = bounds.size() == 3 ? bounds[2] : 1.0;
      if (!(step > 0.0) || bounds[1] < bounds[0]) return std::nullopt;
      const long steps = std::lround(std::floor((bounds[1] - bounds[0]) / step + 1e-9));
      for (long k = 0; k <= steps; ++k) values.push_back(bounds[0] + static_cast<double>(k) * step);
    } else {
      return std::nullopt;
    }
  }
  if (values.empty()) return std::nullopt;
  return values;
}

void printProgress(std::size_t done, std::size_t count) {
  constexpr int kWidth = 40;
  const int filled = count ? static_cast<int>(kWidth * done / count) : kWidth;
  std::fprintf(stderr, "\r[%s%s] %zu/%zu", std::string(filled, '#').c_str(),
               std::string(kWidth - filled, ' ').c_str(), done, count);
  if (done == count) std::fprintf(stderr, "\n");
  std::fflush(stderr);
}

int fail(const std::string& message) {
  std::cerr << "certreg eval: " << message << "\n";
  return 2;
}

int runEval(const EvalOptions& options, bool subsets) {
  const auto m_hat_values = parseValues(options.m_hat);
  const auto sigma_values = parseValues(options.sigma);
  if (!m_hat_values) return fail("--mhat: expected a list like 7,10 or a range like 7:15");
  if (!sigma_values) return fail("--sigma: expected a list like 0.1,1 or a range like 0:0.5:0.1");
  std::vector<int> m_hats;
  for (const double value : *m_hat_values) {
    if (value != std::floor(value) || value < 7 || value > 1e6) {
      return fail("--mhat: every m_hat must be an integer of at least 7 (the minimum, eq. 18)");
    }
    m_hats.push_back(static_cast<int>(value));
  }
  for (const double sigma : *sigma_values) {
    if (!(sigma >= 0.0) || !std::isfinite(sigma)) return fail("--sigma: must be finite, >= 0");
  }
  std::vector<eval::Method> methods;
  {
    std::stringstream items(options.methods);
    std::string item;
    while (std::getline(items, item, ',')) {
      const auto method = eval::parseMethod(item);
      if (!method) {
        return fail("--methods: unknown method '" + item +
                    "' (strengthened, olsson, local, local-identity)");
      }
      methods.push_back(*method);
    }
    if (methods.empty()) return fail("--methods: no method given");
  }
  CorrespondenceFile file;
  if (subsets) {
    file = readCorrespondenceFile(options.file);
    if (!file.ok()) return fail(describeError(options.file, file));
    int total = 0;
    for (const Correspondence& c : file.correspondences) total += effectiveCount(c);
    for (const int m_hat : m_hats) {
      if (m_hat > total) {
        return fail(options.file + ": m_hat " + std::to_string(m_hat) +
                    " exceeds the whole file's m_hat " + std::to_string(total));
      }
    }
  }
  std::unique_ptr<std::ofstream> csv;
  if (!options.csv.empty()) {
    csv = std::make_unique<std::ofstream>(options.csv);
    if (!*csv) return fail(options.csv + ": cannot open for writing");
  }

  const std::vector<double> sigmas = subsets ? std::vector<double>{0.0} : *sigma_values;
  const std::string experiment =
      !options.label.empty() ? options.label : (subsets ? "subsets" : "synthetic");
  const std::size_t trials = static_cast<std::size_t>(options.trials);
  const std::size_t cells = m_hats.size() * sigmas.size();
  const int threads = std::max(1, options.threads);

  struct Solvers {
    Registration strengthened{RegistrationSettings{}};
    Registration olsson{[] {
      RegistrationSettings settings;
      settings.relaxation = RelaxationType::kOlsson;
      settings.check_uniqueness = false;  // the relaxation's own pose, refined locally
      return settings;
    }()};
  };
  std::vector<Solvers> solvers(static_cast<std::size_t>(threads));
  std::atomic<long> rejected{0};
  std::atomic<long> empty{0};
  auto job = [&](std::size_t index, int worker) {
    const std::size_t cell = index / trials;
    const int trial = static_cast<int>(index % trials);
    const int m_hat = m_hats[cell / sigmas.size()];
    const int sigma_index = static_cast<int>(cell % sigmas.size());
    Solvers& solver = solvers[static_cast<std::size_t>(worker)];
    const eval::Problem problem =
        subsets ? eval::makeSubsetProblem(file.correspondences, m_hat, trial, options.seed,
                                          solver.strengthened)
                : eval::makeSyntheticProblem(m_hat, sigmas[sigma_index], sigma_index, trial,
                                             options.seed, solver.strengthened);
    rejected += problem.rejected;
    if (problem.correspondences.empty()) {
      ++empty;
      return std::vector<eval::Row>{};
    }
    std::vector<eval::Row> rows =
        eval::evaluateProblem(experiment, problem, methods, solver.strengthened, solver.olsson);
    if (!options.save_uncertified.empty() && !rows.empty() && std::isnan(rows.front().gap)) {
      std::ostringstream name;
      name << options.save_uncertified << "/" << experiment << "_mhat" << m_hat << "_sigma"
           << sigmas[sigma_index] << "_trial" << trial << ".txt";
      std::ofstream out(name.str());
      out << "# " << experiment << " m_hat " << m_hat << " sigma " << sigmas[sigma_index]
          << " trial " << trial << " seed " << options.seed << ": no method certified it\n";
      writeCorrespondences(out, problem.correspondences);
      if (!out) std::cerr << "certreg eval: cannot write " << name.str() << "\n";
    }
    return rows;
  };
  const bool show_progress = isatty(STDERR_FILENO) != 0;
  const std::vector<eval::Row> rows =
      eval::runJobs(cells * trials, threads, job, [&](std::size_t done, std::size_t count) {
        if (show_progress) printProgress(done, count);
      });

  if (csv) {
    eval::writeCsv(*csv, rows);
    if (!*csv) return fail(options.csv + ": write failed");
  }
  eval::writeSummary(std::cout, rows);
  std::size_t without_optimum = 0;
  for (const eval::Row& row : rows) without_optimum += std::isnan(row.gap) ? 1 : 0;
  std::cout << "problems " << cells * trials - static_cast<std::size_t>(empty.load())
            << ", degenerate draws rejected " << rejected.load()
            << ", problems no method certified " << without_optimum / methods.size() << "\n";
  if (empty.load() > 0) {
    std::cerr << "certreg eval: " << empty.load()
              << " problems had no subset of the requested m_hat\n";
  }
  return 0;
}

void addCommonOptions(CLI::App* command, EvalOptions& options) {
  command->add_option("--mhat", options.m_hat, "m_hat values: list 7,10 or range 7:15[:step]")
      ->capture_default_str();
  command->add_option("--trials", options.trials, "Problems per cell")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  command->add_option("--seed", options.seed, "Random seed")->capture_default_str();
  command
      ->add_option("--methods", options.methods,
                   "Comma-separated: strengthened, olsson, local, local-identity")
      ->capture_default_str();
  command->add_option("--csv", options.csv, "Write one row per (problem, method) to this file");
  command->add_option("--label", options.label, "Experiment name in the CSV");
  command
      ->add_option("--save-uncertified", options.save_uncertified,
                   "Write each problem nobody certified to this directory, for inspection")
      ->check(CLI::ExistingDirectory);
  command->add_option("--threads", options.threads, "Worker threads")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
}

}  // namespace

Command addEvalCommand(CLI::App& app) {
  auto synthetic_options = std::make_shared<EvalOptions>();
  auto subsets_options = std::make_shared<EvalOptions>();
  CLI::App* command =
      app.add_subcommand("eval", "Reproduce the paper's experiments (optimality, certificates)");
  command->require_subcommand(1);
  CLI::App* synthetic = command->add_subcommand(
      "synthetic", "Random problems of the paper's generator (sec. 5.1), per (m_hat, sigma) cell");
  addCommonOptions(synthetic, *synthetic_options);
  synthetic
      ->add_option("--sigma", synthetic_options->sigma,
                   "Noise levels: list 0.1,1 or range 0:0.5:0.1")
      ->capture_default_str();
  CLI::App* subsets = command->add_subcommand(
      "subsets", "Random subsets of a correspondence file with a given m_hat (sec. 5.2)");
  addCommonOptions(subsets, *subsets_options);
  subsets->add_option("file", subsets_options->file, "Correspondence file")->required();
  return {command, [=] {
            return synthetic->parsed() ? runEval(*synthetic_options, false)
                                       : runEval(*subsets_options, true);
          }};
}

}  // namespace certreg::app
