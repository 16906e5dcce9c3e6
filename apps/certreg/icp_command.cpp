#include <pcl/common/io.h>
#include <pcl/common/transforms.h>
#include <pcl/console/print.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/filters/filter.h>
#include <pcl/io/pcd_io.h>
#include <pcl/registration/icp.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "certificate_json.hpp"
#include "certreg/pcl/correspondence_estimation_by_primitive.hpp"
#include "certreg/pcl/primitives.hpp"
#include "certreg/pcl/transformation_estimation_certified.hpp"
#include "certreg/so3.hpp"
#include "cloud_io.hpp"
#include "commands.hpp"
#include "validators.hpp"

namespace certreg::app {

namespace {

using Cloud = pcl::PointCloud<pcl::PointNormal>;
using Estimator = TransformationEstimationCertified<pcl::PointNormal, pcl::PointNormal, float>;

struct IcpOptions {
  std::string source;
  std::string target;
  std::string metric = "plane";
  std::string matching = "auto";  // like-to-like for the mixed metric, else nearest
  int max_iterations = 50;
  double max_distance = 1.0;
  double epsilon = 1e-8;
  int normal_k = 20;
  double normal_radius = 0.0;
  ClassifySettings classify;
  std::string init;
  std::string truth;
  std::string output;
  bool json = false;
};

int fail(const std::string& message) {
  std::cerr << "certreg icp: " << message << "\n";
  return 2;
}

// Keeps the points with finite coordinates (ICP's neighbour search needs them).
Cloud::Ptr finitePoints(const Cloud& cloud) {
  auto finite = std::make_shared<Cloud>();
  for (const pcl::PointNormal& point : cloud) {
    if (pcl::isXYZFinite(point)) finite->push_back(point);
  }
  return finite;
}

// Whether `path` can be written: not a directory, its folder writable, the file too if it
// exists; else the reason.
bool writable(const std::string& path, std::string& error) {
  std::error_code code;
  if (std::filesystem::is_directory(path, code)) {
    error = "is a directory";
    return false;
  }
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  const std::string folder = parent.empty() ? "." : parent.string();
  const bool exists = std::filesystem::exists(path, code);
  if (::access(folder.c_str(), W_OK) != 0 || (exists && ::access(path.c_str(), W_OK) != 0)) {
    error = std::string("cannot write file: ") + std::strerror(errno);
    return false;
  }
  return true;
}

// PCL's convergence state as a reason: why ICP stopped.
template <typename Icp>
const char* convergedReason(Icp& icp) {
  using State = pcl::registration::DefaultConvergenceCriteria<float>::ConvergenceState;
  switch (icp.getConvergeCriteria()->getConvergenceState()) {
    case State::CONVERGENCE_CRITERIA_TRANSFORM:
      return "transformation_epsilon";
    case State::CONVERGENCE_CRITERIA_ABS_MSE:
      return "absolute_mse";
    case State::CONVERGENCE_CRITERIA_REL_MSE:
      return "relative_mse";
    case State::CONVERGENCE_CRITERIA_ITERATIONS:
      return "iteration_cap";
    case State::CONVERGENCE_CRITERIA_FAILURE_AFTER_MAX_ITERATIONS:
      return "iteration_cap_without_convergence";
    case State::CONVERGENCE_CRITERIA_NO_CORRESPONDENCES:
      return "not_enough_correspondences";
    case State::CONVERGENCE_CRITERIA_NOT_CONVERGED:
      return "not_converged";
  }
  return "unknown";
}

void printMatrix(const Eigen::Matrix4d& T) {
  for (int i = 0; i < 4; ++i) {
    std::printf("  %14.9f %14.9f %14.9f %14.9f\n", T(i, 0), T(i, 1), T(i, 2), T(i, 3));
  }
}

int runIcp(const IcpOptions& options) {
  // PCL's warnings (for example fields a file lacks) would drown the per-iteration lines; the
  // tool reports what matters itself.
  pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
  std::string error;
  const auto source = loadCloud(options.source, error);
  if (!source) return fail(options.source + ": " + error);
  const auto target = loadCloud(options.target, error);
  if (!target) return fail(options.target + ": " + error);
  Eigen::Matrix4d init = Eigen::Matrix4d::Identity();
  if (!options.init.empty()) {
    const auto matrix = readRigidTransform(options.init, error);
    if (!matrix) return fail(options.init + ": " + error);
    init = *matrix;
  }
  std::optional<Eigen::Matrix4d> truth;
  if (!options.truth.empty()) {
    truth = readRigidTransform(options.truth, error);
    if (!truth) return fail(options.truth + ": " + error);
  }
  if (!options.output.empty() && !writable(options.output, error)) {
    return fail(options.output + ": " + error);
  }

  const Cloud::Ptr source_points = finitePoints(*source->cloud);
  const Cloud::Ptr target_points = finitePoints(*target->cloud);
  const Metric metric = options.metric == "point"   ? Metric::kPointToPoint
                        : options.metric == "mixed" ? Metric::kMixed
                                                    : Metric::kPointToPlane;
  if (metric == Metric::kPointToPlane && !target->has_normals) {
    pcl::NormalEstimationOMP<pcl::PointNormal, pcl::PointNormal> normals;
    normals.setInputCloud(target_points);
    if (options.normal_radius > 0.0) {
      normals.setRadiusSearch(options.normal_radius);
    } else {
      normals.setKSearch(options.normal_k);
    }
    normals.compute(*target_points);
    std::cout << "estimated target normals ("
              << (options.normal_radius > 0.0 ? "radius " + std::to_string(options.normal_radius)
                                              : std::to_string(options.normal_k) + " neighbours")
              << ")\n";
  }

  const bool like_to_like =
      options.matching == "like" || (options.matching == "auto" && metric == Metric::kMixed);
  ClassifySettings classify = options.classify;
  classify.k_neighbours = options.normal_k;
  classify.radius = options.normal_radius;
  const auto labelled = [&](const Cloud& cloud, const char* which) {
    auto labels =
        std::make_shared<const std::vector<PointPrimitive>>(classifyPrimitives(cloud, classify));
    std::size_t planes = 0, lines = 0;
    for (const PointPrimitive& label : *labels) {
      planes += label.type == PrimitiveType::kPlane ? 1 : 0;
      lines += label.type == PrimitiveType::kLine ? 1 : 0;
    }
    std::cout << which << " primitives: " << planes << " planes, " << lines << " lines, "
              << labels->size() - planes - lines << " points\n";
    return labels;
  };
  const auto target_labels =
      metric == Metric::kMixed || like_to_like ? labelled(*target_points, "target") : nullptr;
  auto estimator = std::make_shared<Estimator>();
  estimator->setMetric(metric);
  if (metric == Metric::kMixed) estimator->setTargetPrimitives(target_labels);
  int iteration = 0;
  int certified_steps = 0;
  // The steps composed in double as ICP composes them in Scalar (final = step * final), each
  // exactly rigid: the final pose without float's rounding.
  Eigen::Matrix4d T_double = init;
  auto step_start = std::chrono::steady_clock::now();
  estimator->setCertificateCallback([&](const RegistrationResult& certificate) {
    const auto now = std::chrono::steady_clock::now();
    const double step_ms = std::chrono::duration<double, std::milli>(now - step_start).count();
    step_start = now;
    ++iteration;
    certified_steps += certificate.certified() ? 1 : 0;
    const Eigen::Matrix4d step = certificate.T_target_source();
    if (certificate.status != RegistrationStatus::kInvalidInput && step.allFinite()) {
      T_double = step * T_double;
    }
    std::printf(
        "iteration %3d: %7zu correspondences, cost %.6e, %s, %s, "
        "%.2f ms (estimate %.0f us, of which solve %.0f us)\n",
        iteration, estimator->lastUsedCount(), certificate.cost, toString(certificate.status),
        gapSummary(certificate).c_str(), step_ms, estimator->lastEstimateTimeUs(),
        certificate.solve_time_us);
    if (!certificate.certified() && !certificate.reason.empty()) {
      std::printf("               %s\n", certificate.message().c_str());
    }
  });

  pcl::IterativeClosestPoint<pcl::PointNormal, pcl::PointNormal, float> icp;
  icp.setInputSource(source_points);
  icp.setInputTarget(target_points);
  icp.setMaximumIterations(options.max_iterations);
  icp.setMaxCorrespondenceDistance(options.max_distance);
  icp.setTransformationEpsilon(options.epsilon);
  icp.setTransformationEstimation(estimator);
  if (like_to_like) {
    auto matching = std::make_shared<
        CorrespondenceEstimationByPrimitive<pcl::PointNormal, pcl::PointNormal, float>>();
    matching->setSourcePrimitives(labelled(*source_points, "source"));
    matching->setTargetPrimitives(target_labels);
    icp.setCorrespondenceEstimation(matching);
  }
  std::cout << "source " << options.source << ": " << source_points->size() << " points, target "
            << options.target << ": " << target_points->size() << " points, metric "
            << options.metric << ", " << (like_to_like ? "like-to-like" : "nearest")
            << " correspondences\n";
  const auto start = std::chrono::steady_clock::now();
  Cloud aligned;
  icp.align(aligned, init.cast<float>());
  const double total_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  const Eigen::Matrix4d T = T_double;
  const double fitness = icp.getFitnessScore(options.max_distance * options.max_distance);
  const char* reason = convergedReason(icp);

  std::cout << (icp.hasConverged() ? "converged" : "did not converge") << " (" << reason
            << ") after " << iteration << " iterations (" << certified_steps
            << " certified), fitness " << fitness << ", " << total_ms << " ms\nT_target_source =\n";
  printMatrix(T);
  if (truth) {
    std::cout << "known T_target_source =\n";
    printMatrix(*truth);
    std::printf("error against the known pose: rotation %.3e deg, translation %.3e\n",
                geodesicAngle(T.topLeftCorner<3, 3>(), truth->topLeftCorner<3, 3>()) * 180.0 / M_PI,
                (T.topRightCorner<3, 1>() - truth->topRightCorner<3, 1>()).norm());
  }
  if (!options.output.empty()) {
    Cloud moved;
    pcl::transformPointCloudWithNormals(*source->cloud, moved, T.cast<float>());
    const int status =
        source->has_normals ? pcl::io::savePCDFileBinary(options.output, moved) : [&] {
          pcl::PointCloud<pcl::PointXYZ> xyz;
          pcl::copyPointCloud(moved, xyz);
          return pcl::io::savePCDFileBinary(options.output, xyz);
        }();
    if (status < 0) return fail(options.output + ": cannot write file");
  }
  if (options.json) {
    nlohmann::json out = {{"transformation", matrixJson(T)},
                          {"converged", icp.hasConverged()},
                          {"converged_reason", reason},
                          {"iterations", iteration},
                          {"fitness", fitness},
                          {"certified_steps", certified_steps},
                          {"matching", like_to_like ? "like" : "nearest"},
                          {"final_certificate", certificateJson(estimator->lastCertificate())}};
    if (truth) {
      out["rotation_error_deg"] =
          geodesicAngle(T.topLeftCorner<3, 3>(), truth->topLeftCorner<3, 3>()) * 180.0 / M_PI;
      out["translation_error"] = (T.topRightCorner<3, 1>() - truth->topRightCorner<3, 1>()).norm();
    }
    std::cout << jsonLine(out) << "\n";
  }
  return 0;
}

}  // namespace

Command addIcpCommand(CLI::App& app) {
  auto options = std::make_shared<IcpOptions>();
  CLI::App* command = app.add_subcommand(
      "icp", "Register two clouds (PCD or PLY) with PCL's ICP and a certified step");
  command->add_option("source", options->source, "Cloud to move")->required();
  command->add_option("target", options->target, "Cloud to align to")->required();
  command->add_option("--metric", options->metric, "Distance to the target")
      ->check(CLI::IsMember({"point", "plane", "mixed"}))
      ->capture_default_str();
  command
      ->add_option("--matching", options->matching,
                   "Correspondences: nearest target point, or like (the nearest of the same "
                   "primitive type, both clouds labelled); auto: like for mixed, else nearest")
      ->check(CLI::IsMember({"auto", "nearest", "like"}))
      ->capture_default_str();
  command->add_option("--max-iterations", options->max_iterations, "ICP iterations at most")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  command->add_option("--max-distance", options->max_distance, "Correspondence distance at most")
      ->check(positiveFinite())
      ->capture_default_str();
  command->add_option("--epsilon", options->epsilon, "Transformation epsilon (convergence)")
      ->check(nonNegativeFinite())
      ->capture_default_str();
  auto* k = command
                ->add_option("--normal-k", options->normal_k,
                             "Neighbours for normals and primitives (when the target has none)")
                ->check(CLI::Range(3, 10000))
                ->capture_default_str();
  command
      ->add_option("--normal-radius", options->normal_radius,
                   "Radius for normals and primitives instead of --normal-k")
      ->check(positiveFinite())
      ->excludes(k);
  command
      ->add_option("--plane-ratio", options->classify.plane_ratio,
                   "Primitives: a plane where l0 / l1 is below this (covariance eigenvalues)")
      ->check(finiteRange(0.0, 1.0))
      ->capture_default_str();
  command
      ->add_option("--line-ratio", options->classify.line_ratio,
                   "Primitives: a line where l1 / l2 is below this")
      ->check(finiteRange(0.0, 1.0))
      ->capture_default_str();
  command->add_option("--init", options->init, "Initial 4x4 T_target_source (text, row-major)");
  command->add_option("--truth", options->truth, "Known 4x4 T_target_source, to report the error");
  command->add_option("--output", options->output, "Write the source moved onto the target (PCD)");
  command->add_flag("--json", options->json, "End with one JSON object");
  return {command, [options] { return runIcp(*options); }};
}

}  // namespace certreg::app
