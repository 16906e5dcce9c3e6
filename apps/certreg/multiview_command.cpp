// certreg multiview: several clouds registered jointly. Each cloud is aligned to the one before
// it with no initial guess (certreg align's pipeline: FPFH matches, the robust certified
// estimate, ICP with the certified step), the chained poses start MultiViewRegistration, and the
// joint point-to-point cost over all overlapping pairs is solved with a certificate.
#include <pcl/console/print.h>

#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "certificate_json.hpp"
#include "certreg/pcl/cloud_alignment.hpp"
#include "certreg/pcl/multiview_registration.hpp"
#include "cloud_io.hpp"
#include "commands.hpp"
#include "validators.hpp"

namespace certreg::app {

namespace {

struct MultiViewOptions {
  std::vector<std::string> clouds;
  double distance = 0.0;  // 0: the first alignment's ICP distance
  bool align = true;
  bool json = false;
};

int fail(const std::string& message) {
  std::cerr << "certreg multiview: " << message << "\n";
  return 2;
}

int failOn(const std::string& what, const std::string& reason) {
  return fail(what + ": " + reason);
}

int runMultiView(const MultiViewOptions& options) {
  pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
  std::vector<LoadedCloud> clouds;
  for (const std::string& path : options.clouds) {
    std::string error;
    std::optional<LoadedCloud> cloud = loadCloud(path, error);
    if (!cloud) return failOn(path, error);
    clouds.push_back(std::move(*cloud));
  }
  // Initial poses: each cloud aligned onto the one before it, chained from cloud 0.
  std::vector<Eigen::Matrix4d> initial(clouds.size(), Eigen::Matrix4d::Identity());
  nlohmann::json alignments = nlohmann::json::array();
  double distance = options.distance;
  for (std::size_t k = 1; k < clouds.size() && options.align; ++k) {
    const CloudAlignmentResult alignment =
        alignClouds(*clouds[k].cloud, *clouds[k - 1].cloud, CloudAlignmentSettings());
    if (alignment.robust.status == RegistrationStatus::kInvalidInput) {
      return failOn(options.clouds[k] + " onto " + options.clouds[k - 1],
                    "no robust estimate: " + alignment.reason);
    }
    initial[k] = initial[k - 1] * alignment.T_target_source;
    if (distance == 0.0) distance = alignment.settings.icp_distance;
    std::printf("align %zu onto %zu: %s, last ICP step %s\n", k, k - 1,
                alignment.converged ? "converged" : alignment.reason.c_str(),
                toString(alignment.final_certificate.status));
    alignments.push_back({{"source", k},
                          {"target", k - 1},
                          {"converged", alignment.converged},
                          {"final_certificate", certificateJson(alignment.final_certificate)}});
  }
  if (distance == 0.0) return fail("--distance is required with --no-align");
  MultiViewRegistration<pcl::PointNormal> multiview;
  for (std::size_t k = 0; k < clouds.size(); ++k)
    multiview.addPointCloud(clouds[k].cloud, initial[k]);
  MultiViewSettings settings;
  settings.max_correspondence_distance = distance;
  multiview.setSettings(settings);
  const MultiViewResult result = multiview.compute();
  if (result.status == MultiViewStatus::kInvalidInput) return fail(result.reason);
  std::printf(
      "multiview: %s%s\n  %zu links, %zu point pairs, %d solves, cost %.10g, relative gap "
      "%.3g\n",
      toString(result.status), result.reason.empty() ? "" : (" (" + result.reason + ")").c_str(),
      result.links.size(), result.point_pairs, result.iterations, result.graph.cost,
      result.graph.relative_gap);
  for (std::size_t k = 0; k < clouds.size(); ++k) {
    const Eigen::Matrix4d& T = result.poses[k];
    std::printf("T_0_%zu =\n", k);
    for (int i = 0; i < 4; ++i) {
      std::printf("  %14.9f %14.9f %14.9f %14.9f\n", T(i, 0), T(i, 1), T(i, 2), T(i, 3));
    }
  }
  if (options.json) {
    nlohmann::json poses = nlohmann::json::array(), links = nlohmann::json::array();
    for (std::size_t k = 0; k < clouds.size(); ++k) {
      poses.push_back(
          {{"file", options.clouds[k]}, {"transformation", matrixJson(result.poses[k])}});
    }
    for (const auto& [i, j] : result.links) links.push_back({i, j});
    nlohmann::json out = {{"status", toString(result.status)},
                          {"certified", result.certified()},
                          {"poses", poses},
                          {"links", links},
                          {"point_pairs", result.point_pairs},
                          {"iterations", result.iterations},
                          {"distance", distance},
                          {"cost", result.graph.cost},
                          {"lower_bound", result.graph.lower_bound},
                          {"relative_gap", result.graph.relative_gap},
                          {"alignments", alignments}};
    if (!result.reason.empty()) out["reason"] = result.reason;
    std::cout << jsonLine(out) << "\n";
  }
  return 0;
}

}  // namespace

Command addMultiViewCommand(CLI::App& app) {
  auto options = std::make_shared<MultiViewOptions>();
  CLI::App* command = app.add_subcommand("multiview", kMultiViewSummary);
  command->add_option("clouds", options->clouds, "Two or more clouds (PCD or PLY)")
      ->required()
      ->expected(2, -1);
  command
      ->add_option("--distance", options->distance,
                   "Points farther apart are not paired; default: the first alignment's ICP "
                   "distance (1.5 voxels)")
      ->check(positiveFinite());
  command->add_flag("!--no-align", options->align,
                    "Start from the clouds as they are (identity poses), not from aligning each "
                    "onto the one before");
  command->add_flag("--json", options->json, "End with one JSON object");
  return {command, [options] { return runMultiView(*options); }};
}

}  // namespace certreg::app
