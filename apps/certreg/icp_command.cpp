#include <pcl/common/io.h>
#include <pcl/common/transforms.h>
#include <pcl/console/print.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/filters/filter.h>
#include <pcl/io/pcd_io.h>
#include <pcl/registration/icp.h>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <map>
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

// Correspondences: PCL's nearest neighbour, like-to-like (CorrespondenceEstimationByPrimitive),
// or like-to-like for the mixed metric and nearest otherwise.
enum class Matching { kAuto, kNearest, kLike };

// The names the options take, mapped to enums by CLI11.
const std::map<std::string, Metric> kMetricNames = {
    {"point", Metric::kPointToPoint}, {"plane", Metric::kPointToPlane}, {"mixed", Metric::kMixed}};
const std::map<std::string, Matching> kMatchingNames = {
    {"auto", Matching::kAuto}, {"nearest", Matching::kNearest}, {"like", Matching::kLike}};

const char* metricName(Metric metric) {
  for (const auto& [name, value] : kMetricNames) {
    if (value == metric) return name.c_str();
  }
  return "default";
}

struct IcpOptions {
  std::string source;
  std::string target;
  Metric metric = Metric::kPointToPlane;
  Matching matching = Matching::kAuto;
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

void printMatrix(const Eigen::Matrix4d& T) {
  for (int i = 0; i < 4; ++i) {
    std::printf("  %14.9f %14.9f %14.9f %14.9f\n", T(i, 0), T(i, 1), T(i, 2), T(i, 3));
  }
}

// The inputs read and checked: the clouds, the initial and known poses.
struct IcpInputs {
  LoadedCloud source;
  LoadedCloud target;
  Eigen::Matrix4d init = Eigen::Matrix4d::Identity();
  std::optional<Eigen::Matrix4d> truth;
};

// Load: every file read and every path checked before anything is registered; the message of
// the first failure in `failure`.
std::optional<IcpInputs> loadInputs(const IcpOptions& options, std::string& failure) {
  std::string error;
  auto failed = [&](const std::string& path) {
    failure = path + ": " + error;
    return std::nullopt;
  };
  IcpInputs inputs;
  const auto source = loadCloud(options.source, error);
  if (!source) return failed(options.source);
  const auto target = loadCloud(options.target, error);
  if (!target) return failed(options.target);
  inputs.source = *source;
  inputs.target = *target;
  if (!options.init.empty()) {
    const auto init = readRigidTransform(options.init, error);
    if (!init) return failed(options.init);
    inputs.init = *init;
  }
  if (!options.truth.empty()) {
    inputs.truth = readRigidTransform(options.truth, error);
    if (!inputs.truth) return failed(options.truth);
  }
  if (!options.output.empty() && !writable(options.output, error)) {
    return failed(options.output);
  }
  return inputs;
}

using Labels = std::shared_ptr<const std::vector<PointPrimitive>>;

// The clouds ICP runs on: finite points only, target normals estimated where the metric needs
// them and the file has none, primitive labels where the metric or the matching needs them.
struct PreparedClouds {
  Cloud::Ptr source;
  Cloud::Ptr target;
  bool like_to_like = false;
  Labels source_labels;
  Labels target_labels;
};

Labels labelled(const Cloud& cloud, const ClassifySettings& classify, const char* which) {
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
}

PreparedClouds prepare(const IcpOptions& options, const IcpInputs& inputs) {
  PreparedClouds prepared;
  prepared.source = finitePoints(*inputs.source.cloud);
  prepared.target = finitePoints(*inputs.target.cloud);
  if (options.metric == Metric::kPointToPlane && !inputs.target.has_normals) {
    pcl::NormalEstimationOMP<pcl::PointNormal, pcl::PointNormal> normals;
    normals.setInputCloud(prepared.target);
    if (options.normal_radius > 0.0) {
      normals.setRadiusSearch(options.normal_radius);
    } else {
      normals.setKSearch(options.normal_k);
    }
    normals.compute(*prepared.target);
    std::cout << "estimated target normals ("
              << (options.normal_radius > 0.0 ? "radius " + std::to_string(options.normal_radius)
                                              : std::to_string(options.normal_k) + " neighbours")
              << ")\n";
  }
  prepared.like_to_like = options.matching == Matching::kLike ||
                          (options.matching == Matching::kAuto && options.metric == Metric::kMixed);
  ClassifySettings classify = options.classify;
  classify.k_neighbours = options.normal_k;
  classify.radius = options.normal_radius;
  if (options.metric == Metric::kMixed || prepared.like_to_like) {
    prepared.target_labels = labelled(*prepared.target, classify, "target");
  }
  if (prepared.like_to_like)
    prepared.source_labels = labelled(*prepared.source, classify, "source");
  return prepared;
}

// What the steps report, as they come: the count, the certified ones, and the pose composed in
// double as ICP composes it in Scalar (final = step * final), each step exactly rigid.
struct StepLog {
  int iterations = 0;
  int certified = 0;
  int warm = 0;  // certified from the step before's multipliers, no SDP solved
  nlohmann::json steps = nlohmann::json::array();  // each step's certificate in brief
  Eigen::Matrix4d T_target_source = Eigen::Matrix4d::Identity();
  std::chrono::steady_clock::time_point step_start = std::chrono::steady_clock::now();
};

// Configure: the certified estimator with its per-step line, and PCL's ICP around it.
void configure(const IcpOptions& options, const PreparedClouds& prepared,
               const std::shared_ptr<Estimator>& estimator, StepLog& log,
               pcl::IterativeClosestPoint<pcl::PointNormal, pcl::PointNormal, float>& icp) {
  estimator->setMetric(options.metric);
  if (options.metric == Metric::kMixed) estimator->setTargetPrimitives(prepared.target_labels);
  // The estimator holds the callback: it sees the estimator by plain pointer, not by owner.
  const Estimator* step_estimator = estimator.get();
  estimator->setCertificateCallback([&log, step_estimator](const RegistrationResult& certificate) {
    const auto now = std::chrono::steady_clock::now();
    const double step_ms = std::chrono::duration<double, std::milli>(now - log.step_start).count();
    log.step_start = now;
    ++log.iterations;
    log.certified += certificate.certified() ? 1 : 0;
    log.warm += certificate.warm_started ? 1 : 0;
    log.steps.push_back({{"correspondences", step_estimator->lastUsedCount()},
                         {"status", toString(certificate.status)},
                         {"cost", certificate.cost},
                         {"relative_gap", certificate.relative_gap},
                         {"warm", certificate.warm_started}});
    const Eigen::Matrix4d step = certificate.T_target_source();
    if (certificate.status != RegistrationStatus::kInvalidInput && step.allFinite()) {
      log.T_target_source = step * log.T_target_source;
    }
    std::printf(
        "iteration %3d: %7zu correspondences, cost %.6e, %s, %s, "
        "%.2f ms (estimate %.0f us, of which solve %.0f us%s)\n",
        log.iterations, step_estimator->lastUsedCount(), certificate.cost,
        toString(certificate.status), gapSummary(certificate).c_str(), step_ms,
        step_estimator->lastEstimateTimeUs(), certificate.solve_time_us,
        certificate.warm_started ? ", warm" : "");
    if (!certificate.certified() && !certificate.reason.empty()) {
      std::printf("               %s\n", certificate.message().c_str());
    }
  });
  icp.setInputSource(prepared.source);
  icp.setInputTarget(prepared.target);
  icp.setMaximumIterations(options.max_iterations);
  icp.setMaxCorrespondenceDistance(options.max_distance);
  icp.setTransformationEpsilon(options.epsilon);
  icp.setTransformationEstimation(estimator);
  if (prepared.like_to_like) {
    auto matching = std::make_shared<
        CorrespondenceEstimationByPrimitive<pcl::PointNormal, pcl::PointNormal, float>>();
    matching->setSourcePrimitives(prepared.source_labels);
    matching->setTargetPrimitives(prepared.target_labels);
    icp.setCorrespondenceEstimation(matching);
  }
}

// Report: the summary, the moved source when asked for, and the JSON line.
int report(const IcpOptions& options, const IcpInputs& inputs, const PreparedClouds& prepared,
           const StepLog& log, const Estimator& estimator, bool converged, const char* reason,
           double fitness, double total_ms) {
  const Eigen::Matrix4d& T = log.T_target_source;
  std::cout << (converged ? "converged" : "did not converge") << " (" << reason << ") after "
            << log.iterations << " iterations (" << log.certified << " certified, " << log.warm
            << " warm), fitness " << fitness << ", " << total_ms << " ms\nT_target_source =\n";
  printMatrix(T);
  if (inputs.truth) {
    std::cout << "known T_target_source =\n";
    printMatrix(*inputs.truth);
    std::printf(
        "error against the known pose: rotation %.3e deg, translation %.3e\n",
        geodesicAngle(T.topLeftCorner<3, 3>(), inputs.truth->topLeftCorner<3, 3>()) * 180.0 / M_PI,
        (T.topRightCorner<3, 1>() - inputs.truth->topRightCorner<3, 1>()).norm());
  }
  if (!options.output.empty()) {
    Cloud moved;
    pcl::transformPointCloudWithNormals(*inputs.source.cloud, moved, T.cast<float>());
    const int status =
        inputs.source.has_normals ? pcl::io::savePCDFileBinary(options.output, moved) : [&] {
          pcl::PointCloud<pcl::PointXYZ> xyz;
          pcl::copyPointCloud(moved, xyz);
          return pcl::io::savePCDFileBinary(options.output, xyz);
        }();
    if (status < 0) return fail(options.output + ": cannot write file");
  }
  if (options.json) {
    nlohmann::json out = {{"transformation", matrixJson(T)},
                          {"converged", converged},
                          {"converged_reason", reason},
                          {"iterations", log.iterations},
                          {"fitness", fitness},
                          {"certified_steps", log.certified},
                          {"warm_steps", log.warm},
                          {"matching", prepared.like_to_like ? "like" : "nearest"},
                          {"final_certificate", certificateJson(estimator.lastCertificate())},
                          {"steps", log.steps}};
    if (inputs.truth) {
      out["rotation_error_deg"] =
          geodesicAngle(T.topLeftCorner<3, 3>(), inputs.truth->topLeftCorner<3, 3>()) * 180.0 /
          M_PI;
      out["translation_error"] =
          (T.topRightCorner<3, 1>() - inputs.truth->topRightCorner<3, 1>()).norm();
    }
    std::cout << jsonLine(out) << "\n";
  }
  return 0;
}

int runIcp(const IcpOptions& options) {
  // PCL's warnings (for example fields a file lacks) would drown the per-iteration lines; the
  // tool reports what matters itself.
  pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
  std::string failure;
  const std::optional<IcpInputs> inputs = loadInputs(options, failure);
  if (!inputs) return fail(failure);
  const PreparedClouds prepared = prepare(options, *inputs);
  auto estimator = std::make_shared<Estimator>();
  StepLog log;
  log.T_target_source = inputs->init;
  pcl::IterativeClosestPoint<pcl::PointNormal, pcl::PointNormal, float> icp;
  configure(options, prepared, estimator, log, icp);
  std::cout << "source " << options.source << ": " << prepared.source->size() << " points, target "
            << options.target << ": " << prepared.target->size() << " points, metric "
            << metricName(options.metric) << ", "
            << (prepared.like_to_like ? "like-to-like" : "nearest") << " correspondences\n";
  const auto start = std::chrono::steady_clock::now();
  Cloud aligned;
  icp.align(aligned, inputs->init.cast<float>());
  const double total_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  const double fitness = icp.getFitnessScore(options.max_distance * options.max_distance);
  return report(options, *inputs, prepared, log, *estimator, icp.hasConverged(),
                convergenceReason(icp.getConvergeCriteria()->getConvergenceState()), fitness,
                total_ms);
}

}  // namespace

Command addIcpCommand(CLI::App& app) {
  auto options = std::make_shared<IcpOptions>();
  CLI::App* command = app.add_subcommand("icp", kIcpSummary);
  command->add_option("source", options->source, "Cloud to move")->required();
  command->add_option("target", options->target, "Cloud to align to")->required();
  command->add_option("--metric", options->metric, "Distance to the target")
      ->transform(CLI::CheckedTransformer(kMetricNames).description(""))
      ->type_name("point|plane|mixed")
      ->default_str("plane");
  command
      ->add_option("--matching", options->matching,
                   "Correspondences: nearest target point, or like (the nearest of the same "
                   "primitive type, both clouds labelled); auto: like for mixed, else nearest")
      ->transform(CLI::CheckedTransformer(kMatchingNames).description(""))
      ->type_name("auto|nearest|like")
      ->default_str("auto");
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
