#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "certificate_json.hpp"
#include "certreg/registration.hpp"
#include "certreg/tools/correspondence_file.hpp"
#include "commands.hpp"

namespace certreg::app {

namespace {

struct SolveOptions {
  std::vector<std::string> files;
  RelaxationType relaxation = RelaxationType::kStrengthened;
  bool json = false;
};

nlohmann::json toJson(const std::string& file, const RegistrationResult& result) {
  nlohmann::json out = certificateJson(result);
  out["file"] = printable(file);
  return out;
}

void printSummary(const std::string& file, const RegistrationResult& result) {
  std::cout << file << ": " << toString(result.status);
  if (!result.reason.empty()) std::cout << " (" << result.reason << ")";
  std::cout << "\n";
  if (result.status == RegistrationStatus::kInvalidInput) return;
  const auto precision = std::cout.precision(10);
  std::cout << "  T_target_source =\n";
  const Eigen::Matrix4d T = result.T_target_source();
  for (int i = 0; i < 4; ++i) {
    std::cout << "   ";
    for (int j = 0; j < 4; ++j) std::cout << ' ' << std::setw(16) << T(i, j);
    std::cout << "\n";
  }
  std::cout << "  cost " << result.cost << ", lower bound " << result.lower_bound << ", "
            << gapSummary(result) << "\n"
            << "  m_hat " << result.effective_count << ", relaxation "
            << toString(result.relaxation) << ", " << result.iterations << " iterations, "
            << std::setprecision(4) << result.solve_time_us << " us\n";
  std::cout.precision(precision);
}

int runSolve(const SolveOptions& options) {
  RegistrationSettings settings;
  settings.relaxation = options.relaxation;
  Registration registration(settings);
  int exit_code = 0;
  for (const std::string& path : options.files) {
    const CorrespondenceFile file = readCorrespondenceFile(path);
    RegistrationResult result;
    result.relaxation = settings.relaxation;
    std::string error;
    if (!file.ok()) {
      error = describeError(path, file);
    } else {
      result = registration.solve(file.correspondences);
      if (result.status == RegistrationStatus::kInvalidInput) {
        error = path +
                (result.offending_index
                     ? ":" + std::to_string(file.line_numbers[*result.offending_index])
                     : std::string()) +
                ": " + result.reason;
      }
    }
    if (!error.empty()) {
      error = printable(error);
      result.status = RegistrationStatus::kInvalidInput;
      std::cerr << error << "\n";
      exit_code = 2;
    }
    if (options.json) {
      nlohmann::json out = toJson(path, result);
      if (!error.empty()) out["error"] = error;
      std::cout << jsonLine(out) << "\n";
    } else if (error.empty()) {
      printSummary(path, result);
    }
  }
  return exit_code;
}

}  // namespace

Command addSolveCommand(CLI::App& app) {
  auto options = std::make_shared<SolveOptions>();
  CLI::App* command = app.add_subcommand(
      "solve", "Register correspondence files with a certificate of global optimality");
  command->add_option("files", options->files, "Correspondence files (see README)")->required();
  const std::map<std::string, RelaxationType> relaxations = {
      {"strengthened", RelaxationType::kStrengthened}, {"olsson", RelaxationType::kOlsson}};
  command->add_option("--relaxation", options->relaxation, "Relaxation of the rotation set")
      ->transform(CLI::CheckedTransformer(relaxations).description(""))
      ->type_name("strengthened|olsson")
      ->default_str("strengthened");
  command->add_flag("--json", options->json, "One JSON object per file, one per line");
  return {command, [options] { return runSolve(*options); }};
}

}  // namespace certreg::app
