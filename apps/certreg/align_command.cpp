// certreg align: global registration of two clouds with no initial guess: voxel downsampling,
// normals, FPFH features, matching, the robust certified estimate (certreg::FeatureRegistration),
// ICP with the certified step.
#include <pcl/common/transforms.h>
#include <pcl/console/print.h>
#include <pcl/io/pcd_io.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "certificate_json.hpp"
#include "certreg/pcl/cloud_alignment.hpp"
#include "certreg/so3.hpp"
#include "cloud_io.hpp"
#include "commands.hpp"
#include "validators.hpp"

namespace certreg::app {

namespace {

using Cloud = pcl::PointCloud<pcl::PointNormal>;

struct AlignOptions {
  std::string source;
  std::string target;
  CloudAlignmentSettings settings;  // lengths 0: derived
  std::string truth;
  std::string output;
  bool json = false;
};

int fail(const std::string& message) {
  std::cerr << "certreg align: " << message << "\n";
  return 2;
}

// Times the stages and prints one line for each.
class Stages {
 public:
  template <typename Body>
  void run(const char* name, Body body) {
    const auto start = std::chrono::steady_clock::now();
    const std::string summary = body();
    record(
        name,
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count(),
        summary);
  }
  void record(const char* name, double ms, const std::string& summary) {
    times_[name] = ms;
    std::printf("%-10s %8.1f ms  %s\n", name, ms, summary.c_str());
  }
  const nlohmann::json& times() const { return times_; }

 private:
  nlohmann::json times_ = nlohmann::json::object();
};

std::string format(const char* pattern, double a, double b = 0.0, double c = 0.0) {
  char text[256];
  std::snprintf(text, sizeof text, pattern, a, b, c);
  return text;
}

int runAlign(const AlignOptions& options) {
  pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
  Stages stages;
  std::optional<LoadedCloud> source, target;
  std::optional<Eigen::Matrix4d> truth;
  std::string error, failed;
  stages.run("load", [&] {
    source = loadCloud(options.source, error);
    if (!source) return failed = options.source + ": " + error, std::string();
    target = loadCloud(options.target, error);
    if (!target) return failed = options.target + ": " + error, std::string();
    if (!options.truth.empty() && !(truth = readRigidTransform(options.truth, error))) {
      return failed = options.truth + ": " + error, std::string();
    }
    if (!options.output.empty() && !writable(options.output, error)) {
      return failed = options.output + ": " + error, std::string();
    }
    return format("source %.0f points, target %.0f", static_cast<double>(source->finite_points),
                  static_cast<double>(target->finite_points));
  });
  if (!failed.empty()) return fail(failed);
  const CloudAlignmentResult alignment =
      alignClouds(*source->cloud, *target->cloud, options.settings);
  if (alignment.robust.status == RegistrationStatus::kInvalidInput) {
    return fail(alignment.diagonal > 0.0 ? "no robust estimate: " + alignment.reason
                                         : alignment.reason);
  }
  const CloudAlignmentSettings& used = alignment.settings;
  const CloudAlignmentTimes& times = alignment.times;
  const auto count = [](std::size_t n) { return static_cast<double>(n); };
  stages.record("downsample", times.downsample_ms,
                format("voxel %.4g: source %.0f points, target %.0f", used.voxel,
                       count(alignment.downsampled_source_points),
                       count(alignment.downsampled_target_points)));
  stages.record("normals", times.normals_ms,
                format("radius %.4g: source %.0f points with one, target %.0f", used.normal_radius,
                       count(alignment.source_points), count(alignment.target_points)));
  stages.record("features", times.features_ms, format("FPFH, radius %.4g", used.feature_radius));
  stages.record("matching", times.matching_ms,
                format("%.0f matches", count(alignment.matches)) +
                    (used.matching == FeatureMatching::kMutual ? ", mutual" : ", k best"));
  const RobustResult& robust = alignment.robust;
  stages.record(
      "robust", times.robust_ms,
      format("%.0f inliers, noise bound %.4g", count(robust.inliers.size()), used.noise_bound) +
          ", " + toString(robust.status));
  const RegistrationResult& final_certificate = alignment.final_certificate;
  if (used.icp_iterations > 0) {
    stages.record(
        "icp", times.icp_ms,
        format("at most %.0f iterations, distance %.4g", used.icp_iterations, used.icp_distance) +
            ", last step " + toString(final_certificate.status));
  }
  const Eigen::Matrix4d& T = alignment.T_target_source;
  const bool converged = alignment.converged;
  std::cout << (converged ? "converged" : "did not converge: " + alignment.reason)
            << "\nT_target_source =\n";
  for (int i = 0; i < 4; ++i) {
    std::printf("  %14.9f %14.9f %14.9f %14.9f\n", T(i, 0), T(i, 1), T(i, 2), T(i, 3));
  }
  double rotation_error = 0.0, translation_error = 0.0;
  if (truth) {
    rotation_error =
        geodesicAngle(T.topLeftCorner<3, 3>(), truth->topLeftCorner<3, 3>()) * 180.0 / M_PI;
    translation_error = (T.topRightCorner<3, 1>() - truth->topRightCorner<3, 1>()).norm();
    std::printf(
        "error against the known pose: rotation %.3f deg, translation %.4g (%.2f%% of %.4g)\n",
        rotation_error, translation_error, 100.0 * translation_error / alignment.diagonal,
        alignment.diagonal);
  }
  if (!options.output.empty()) {
    Cloud moved;
    pcl::transformPointCloudWithNormals(*source->cloud, moved, T.cast<float>());
    if (pcl::io::savePCDFileBinary(options.output, moved) < 0) {
      return fail(options.output + ": cannot write file");
    }
  }
  if (options.json) {
    nlohmann::json out = {{"transformation", matrixJson(T)},
                          {"converged", converged},
                          {"inliers", robust.inliers.size()},
                          {"correspondences", alignment.matches},
                          {"robust_certificate", certificateJson(robust.asRegistrationResult())},
                          {"final_certificate", certificateJson(final_certificate)},
                          {"voxel", used.voxel},
                          {"noise_bound", used.noise_bound},
                          {"stage_times_ms", stages.times()}};
    if (truth) {
      out["rotation_error_deg"] = rotation_error;
      out["translation_error"] = translation_error;
    }
    std::cout << jsonLine(out) << "\n";
  }
  return 0;
}

}  // namespace

Command addAlignCommand(CLI::App& app) {
  auto options = std::make_shared<AlignOptions>();
  CLI::App* command = app.add_subcommand("align", kAlignSummary);
  command->add_option("source", options->source, "Cloud to move (PCD or PLY)")->required();
  command->add_option("target", options->target, "Cloud to align to")->required();
  command
      ->add_option("--voxel", options->settings.voxel,
                   "Downsampling voxel; default: the larger bounding-box diagonal / 40")
      ->check(positiveFinite());
  command->add_option("--normal-radius", options->settings.normal_radius, "Default: 2 voxels")
      ->check(positiveFinite());
  command
      ->add_option("--feature-radius", options->settings.feature_radius,
                   "FPFH radius; default: 5 voxels")
      ->check(positiveFinite());
  command
      ->add_option("--noise-bound", options->settings.noise_bound,
                   "Largest distance of an inlier match; default: 1.5 voxels")
      ->check(positiveFinite());
  const std::map<std::string, FeatureMatching> matchings = {{"mutual", FeatureMatching::kMutual},
                                                            {"kbest", FeatureMatching::kKBest}};
  command
      ->add_option("--matching", options->settings.matching,
                   "Feature matches: mutual nearest neighbours, or each source feature's k best")
      ->transform(CLI::CheckedTransformer(matchings).description(""))
      ->type_name("mutual|kbest")
      ->default_str("mutual");
  command->add_option("--k", options->settings.k_best, "Target features per source one with kbest")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  command
      ->add_option("--icp-iterations", options->settings.icp_iterations,
                   "ICP iterations with the certified step after the robust estimate (0: none)")
      ->check(CLI::Range(0, 100000))
      ->capture_default_str();
  command
      ->add_option("--icp-distance", options->settings.icp_distance,
                   "ICP correspondence distance at most; default: 1.5 voxels")
      ->check(positiveFinite());
  command->add_option("--truth", options->truth, "Known 4x4 T_target_source, to report the error");
  command->add_option("--output", options->output, "Write the source moved onto the target (PCD)");
  command->add_flag("--json", options->json, "End with one JSON object");
  return {command, [options] { return runAlign(*options); }};
}

}  // namespace certreg::app
