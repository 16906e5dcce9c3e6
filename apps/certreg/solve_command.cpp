#include <cstddef>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "certificate_json.hpp"
#include "certreg/registration.hpp"
#include "certreg/robust_registration.hpp"
#include "certreg/tools/correspondence_file.hpp"
#include "commands.hpp"
#include "validators.hpp"

namespace certreg::app {

namespace {

struct SolveOptions {
  std::vector<std::string> files;
  RelaxationType relaxation = RelaxationType::kStrengthened;
  bool json = false;
  bool robust = false;
  double noise_bound = 0.0;   // with robust
  double anchor_bound = 0.0;  // with robust
};

nlohmann::json toJson(const std::string& file, const RegistrationResult& result) {
  nlohmann::json out = certificateJson(result);
  out["file"] = printable(file);
  return out;
}

void printSummary(const std::string& file, const RegistrationResult& result,
                  const RobustResult* robust, std::size_t count) {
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
  if (robust != nullptr) {
    std::cout << "  inliers " << robust->inliers.size() << " of " << count << ", TLS cost "
              << std::setprecision(10) << robust->tls_cost << ", " << robust->gnc_iterations
              << " GNC iterations, " << robust->warm_starts << " of "
              << robust->gnc_iterations + robust->inlier_solves << " solves warm\n";
  }
  std::cout.precision(precision);
}

int runSolve(const SolveOptions& options) {
  RegistrationSettings settings;
  settings.relaxation = options.relaxation;
  Registration registration(settings);
  RobustSettings robust_settings;
  robust_settings.noise_bound = options.noise_bound;
  robust_settings.anchor_bound = options.anchor_bound;
  robust_settings.registration = settings;
  RobustRegistration robust_registration(robust_settings);
  int exit_code = 0;
  for (const std::string& path : options.files) {
    const CorrespondenceFile file = readCorrespondenceFile(path);
    RegistrationResult result;
    result.relaxation = settings.relaxation;
    RobustResult robust;
    std::string error;
    if (!file.ok()) {
      error = describeError(path, file);
    } else {
      if (options.robust) {
        robust = robust_registration.solve(file.correspondences);
        result = robust.asRegistrationResult();
      } else {
        result = registration.solve(file.correspondences);
      }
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
      if (options.robust && error.empty()) {
        out["inliers"] = robust.inliers;
        out["tls_cost"] = robust.tls_cost;
        out["gnc_iterations"] = robust.gnc_iterations;
        out["inlier_solves"] = robust.inlier_solves;
        out["warm_starts"] = robust.warm_starts;
        out["noise_bound"] = options.noise_bound;
        out["anchor_bound"] = options.anchor_bound;
      }
      if (!error.empty()) out["error"] = error;
      std::cout << jsonLine(out) << "\n";
    } else if (error.empty()) {
      printSummary(path, result, options.robust ? &robust : nullptr, file.correspondences.size());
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
  CLI::Option* robust = command->add_flag(
      "--robust", options->robust,
      "Outliers: GNC-TLS, then the certified least squares on the inliers (needs --noise-bound)");
  command
      ->add_option("--noise-bound", options->noise_bound,
                   "Largest residual of an inlier, in the data's units (with --robust)")
      ->check(positiveFinite())
      ->needs(robust);
  command
      ->add_option("--anchor-bound", options->anchor_bound,
                   "Lines and planes join the pruning with their point, which an inlier's lies "
                   "within this of (with --robust; 0, the default: they do not)")
      ->check(nonNegativeFinite())
      ->needs(robust);
  robust->needs(command->get_option("--noise-bound"));
  return {command, [options] { return runSolve(*options); }};
}

}  // namespace certreg::app
