// certreg align: global registration of two clouds with no initial guess: voxel downsampling,
// normals, FPFH features, matching, the robust certified estimate (certreg::FeatureRegistration),
// ICP with the certified step.
#include <pcl/common/common.h>
#include <pcl/common/transforms.h>
#include <pcl/console/print.h>
#include <pcl/features/fpfh_omp.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/filters/filter.h>
#include <pcl/filters/voxel_grid.h>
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
#include "certreg/pcl/feature_registration.hpp"
#include "certreg/so3.hpp"
#include "cloud_io.hpp"
#include "commands.hpp"
#include "validators.hpp"

namespace certreg::app {

namespace {

using Cloud = pcl::PointCloud<pcl::PointNormal>;
using Features = pcl::PointCloud<pcl::FPFHSignature33>;

// Defaults in voxels, the voxel in the clouds' own scale: the larger bounding-box diagonal
// over kVoxelsPerDiagonal.
constexpr double kVoxelsPerDiagonal = 40.0;
constexpr double kNormalRadiusVoxels = 2.0;
constexpr double kFeatureRadiusVoxels = 5.0;
constexpr double kNoiseBoundVoxels = 1.5;  // independently sampled points: up to ~1.7 voxels
constexpr double kIcpDistanceVoxels = 1.5;

struct AlignOptions {
  std::string source;
  std::string target;
  double voxel = 0.0;  // 0: derived (the other lengths too)
  double normal_radius = 0.0;
  double feature_radius = 0.0;
  double noise_bound = 0.0;
  FeatureMatching matching = FeatureMatching::kMutual;
  int k_best = 3;
  int icp_iterations = 30;
  double icp_distance = 0.0;
  std::string truth;
  std::string output;
  bool json = false;
};

int fail(const std::string& message) {
  std::cerr << "certreg align: " << message << "\n";
  return 2;
}

double diagonal(const Cloud& cloud) {
  pcl::PointNormal low, high;
  pcl::getMinMax3D(cloud, low, high);
  return (high.getVector3fMap() - low.getVector3fMap()).cast<double>().norm();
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

Cloud::Ptr downsampled(const Cloud& cloud, double voxel) {
  auto finite = std::make_shared<Cloud>();
  for (const pcl::PointNormal& point : cloud) {
    if (pcl::isXYZFinite(point)) finite->push_back(point);
  }
  pcl::VoxelGrid<pcl::PointNormal> grid;
  grid.setInputCloud(finite);
  const auto leaf = static_cast<float>(voxel);
  grid.setLeafSize(leaf, leaf, leaf);
  auto out = std::make_shared<Cloud>();
  grid.filter(*out);
  return out;
}

// The cloud's normals, and only the points that have one: fewer than three neighbours within the
// radius leave a NaN normal, whose FPFH pair angles would be NaN (cast to a histogram bin).
Cloud::Ptr withNormals(const Cloud::Ptr& cloud, double radius) {
  pcl::NormalEstimationOMP<pcl::PointNormal, pcl::PointNormal> normals;
  normals.setInputCloud(cloud);
  normals.setRadiusSearch(radius);
  normals.compute(*cloud);
  auto out = std::make_shared<Cloud>();
  pcl::Indices kept;
  pcl::removeNaNNormalsFromPointCloud(*cloud, *out, kept);
  return out;
}

Features::Ptr fpfh(const Cloud::Ptr& cloud, double radius) {
  pcl::FPFHEstimationOMP<pcl::PointNormal, pcl::PointNormal, pcl::FPFHSignature33> estimation;
  estimation.setInputCloud(cloud);
  estimation.setInputNormals(cloud);
  estimation.setRadiusSearch(radius);
  auto features = std::make_shared<Features>();
  estimation.compute(*features);
  return features;
}

int runAlign(AlignOptions options) {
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
  const double size = std::max(diagonal(*source->cloud), diagonal(*target->cloud));
  if (!(size > 0.0)) return fail("the clouds have no extent");
  if (options.voxel == 0.0) options.voxel = size / kVoxelsPerDiagonal;
  const double voxel = options.voxel;
  if (options.normal_radius == 0.0) options.normal_radius = kNormalRadiusVoxels * voxel;
  if (options.feature_radius == 0.0) options.feature_radius = kFeatureRadiusVoxels * voxel;
  if (options.noise_bound == 0.0) options.noise_bound = kNoiseBoundVoxels * voxel;
  if (options.icp_distance == 0.0) options.icp_distance = kIcpDistanceVoxels * voxel;

  Cloud::Ptr source_down, target_down;
  stages.run("downsample", [&] {
    source_down = downsampled(*source->cloud, voxel);
    target_down = downsampled(*target->cloud, voxel);
    return format("voxel %.4g: source %.0f points, target %.0f", voxel,
                  static_cast<double>(source_down->size()),
                  static_cast<double>(target_down->size()));
  });
  stages.run("normals", [&] {
    source_down = withNormals(source_down, options.normal_radius);
    target_down = withNormals(target_down, options.normal_radius);
    return format("radius %.4g: source %.0f points with one, target %.0f", options.normal_radius,
                  static_cast<double>(source_down->size()),
                  static_cast<double>(target_down->size()));
  });
  Features::Ptr source_features, target_features;
  stages.run("features", [&] {
    source_features = fpfh(source_down, options.feature_radius);
    target_features = fpfh(target_down, options.feature_radius);
    return format("FPFH, radius %.4g", options.feature_radius);
  });

  FeatureRegistration<pcl::PointNormal, pcl::PointNormal, pcl::FPFHSignature33> registration;
  registration.setInputSource(source_down);
  registration.setInputTarget(target_down);
  registration.setSourceFeatures(source_features);
  registration.setTargetFeatures(target_features);
  registration.setMatching(options.matching);
  registration.setKBest(options.k_best);
  registration.setNoiseBound(options.noise_bound);
  registration.setRefinement(options.icp_iterations, options.icp_distance);
  Cloud aligned;
  registration.align(aligned);
  const FeatureRegistrationTimes& times = registration.lastTimes();
  const RobustResult& robust = registration.lastRobustResult();
  stages.record("matching", times.matching_ms,
                format("%.0f matches", static_cast<double>(registration.lastMatchCount())) +
                    (options.matching == FeatureMatching::kMutual ? ", mutual" : ", k best"));
  stages.record("robust", times.robust_ms,
                format("%.0f inliers, noise bound %.4g", static_cast<double>(robust.inliers.size()),
                       options.noise_bound) +
                    ", " + toString(robust.status));
  if (robust.status == RegistrationStatus::kInvalidInput) {
    return fail("no robust estimate: " + registration.lastReason());
  }
  const RegistrationResult final_certificate = options.icp_iterations > 0
                                                   ? registration.lastRefinementResult()
                                                   : robust.asRegistrationResult();
  if (options.icp_iterations > 0) {
    stages.record("icp", times.refinement_ms,
                  format("at most %.0f iterations, distance %.4g", options.icp_iterations,
                         options.icp_distance) +
                      ", last step " + toString(final_certificate.status));
  }
  const Eigen::Matrix4d T = registration.lastTransformation();
  const bool converged = registration.hasConverged();
  std::cout << (converged ? "converged" : "did not converge: " + registration.lastReason())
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
        rotation_error, translation_error, 100.0 * translation_error / size, size);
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
                          {"correspondences", registration.lastMatchCount()},
                          {"robust_certificate", certificateJson(robust.asRegistrationResult())},
                          {"final_certificate", certificateJson(final_certificate)},
                          {"voxel", voxel},
                          {"noise_bound", options.noise_bound},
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
      ->add_option("--voxel", options->voxel,
                   "Downsampling voxel; default: the larger bounding-box diagonal / 40")
      ->check(positiveFinite());
  command->add_option("--normal-radius", options->normal_radius, "Default: 2 voxels")
      ->check(positiveFinite());
  command->add_option("--feature-radius", options->feature_radius, "FPFH radius; default: 5 voxels")
      ->check(positiveFinite());
  command
      ->add_option("--noise-bound", options->noise_bound,
                   "Largest distance of an inlier match; default: 1.5 voxels")
      ->check(positiveFinite());
  const std::map<std::string, FeatureMatching> matchings = {{"mutual", FeatureMatching::kMutual},
                                                            {"kbest", FeatureMatching::kKBest}};
  command
      ->add_option("--matching", options->matching,
                   "Feature matches: mutual nearest neighbours, or each source feature's k best")
      ->transform(CLI::CheckedTransformer(matchings).description(""))
      ->type_name("mutual|kbest")
      ->default_str("mutual");
  command->add_option("--k", options->k_best, "Target features per source one with kbest")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  command
      ->add_option("--icp-iterations", options->icp_iterations,
                   "ICP iterations with the certified step after the robust estimate (0: none)")
      ->check(CLI::Range(0, 100000))
      ->capture_default_str();
  command
      ->add_option("--icp-distance", options->icp_distance,
                   "ICP correspondence distance at most; default: 1.5 voxels")
      ->check(positiveFinite());
  command->add_option("--truth", options->truth, "Known 4x4 T_target_source, to report the error");
  command->add_option("--output", options->output, "Write the source moved onto the target (PCD)");
  command->add_flag("--json", options->json, "End with one JSON object");
  return {command, [options] { return runAlign(*options); }};
}

}  // namespace certreg::app
