// alignClouds: downsampling, normals, FPFH, FeatureRegistration.
#include "certreg/pcl/cloud_alignment.hpp"

#include <pcl/common/common.h>
#include <pcl/features/fpfh_omp.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/filters/filter.h>
#include <pcl/filters/voxel_grid.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>

namespace certreg {

namespace {

using Cloud = pcl::PointCloud<pcl::PointNormal>;
using Features = pcl::PointCloud<pcl::FPFHSignature33>;

constexpr double kVoxelsPerDiagonal = 40.0;
constexpr double kNormalRadiusVoxels = 2.0;
constexpr double kFeatureRadiusVoxels = 5.0;
constexpr double kNoiseBoundVoxels = 1.5;  // independently sampled points: up to ~1.7 voxels
constexpr double kIcpDistanceVoxels = 1.5;

// The finite points' bounding-box diagonal; 0 without any.
double finiteDiagonal(const Cloud& cloud) {
  Eigen::Vector3f low = Eigen::Vector3f::Constant(std::numeric_limits<float>::infinity());
  Eigen::Vector3f high = -low;
  for (const pcl::PointNormal& point : cloud) {
    if (!pcl::isXYZFinite(point)) continue;
    low = low.cwiseMin(point.getVector3fMap());
    high = high.cwiseMax(point.getVector3fMap());
  }
  return (high.array() >= low.array()).all() ? (high - low).cast<double>().norm() : 0.0;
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

class Stopwatch {
 public:
  double lap() {
    const auto now = std::chrono::steady_clock::now();
    const double ms = std::chrono::duration<double, std::milli>(now - start_).count();
    start_ = now;
    return ms;
  }

 private:
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

CloudAlignmentSettings resolved(CloudAlignmentSettings settings, double diagonal) {
  if (settings.voxel == 0.0) settings.voxel = diagonal / kVoxelsPerDiagonal;
  const double voxel = settings.voxel;
  if (settings.normal_radius == 0.0) settings.normal_radius = kNormalRadiusVoxels * voxel;
  if (settings.feature_radius == 0.0) settings.feature_radius = kFeatureRadiusVoxels * voxel;
  if (settings.noise_bound == 0.0) settings.noise_bound = kNoiseBoundVoxels * voxel;
  if (settings.icp_distance == 0.0) settings.icp_distance = kIcpDistanceVoxels * voxel;
  return settings;
}

bool validLength(double length) { return length >= 0.0 && std::isfinite(length); }

}  // namespace

CloudAlignmentResult alignClouds(const Cloud& source, const Cloud& target,
                                 const CloudAlignmentSettings& settings) {
  CloudAlignmentResult result;
  result.settings = settings;
  result.robust.status = RegistrationStatus::kInvalidInput;
  result.final_certificate.status = RegistrationStatus::kInvalidInput;
  if (!validLength(settings.voxel) || !validLength(settings.normal_radius) ||
      !validLength(settings.feature_radius) || !validLength(settings.noise_bound) ||
      !validLength(settings.icp_distance) || settings.k_best < 1 || settings.icp_iterations < 0) {
    result.reason =
        "invalid settings: lengths must be 0 or positive and finite, k_best >= 1, "
        "icp_iterations >= 0";
    return result;
  }
  result.diagonal = std::max(finiteDiagonal(source), finiteDiagonal(target));
  if (!(result.diagonal > 0.0)) {
    result.reason = "the clouds have no extent";
    return result;
  }
  result.settings = resolved(settings, result.diagonal);
  const CloudAlignmentSettings& used = result.settings;

  Stopwatch stopwatch;
  Cloud::Ptr source_down = downsampled(source, used.voxel);
  Cloud::Ptr target_down = downsampled(target, used.voxel);
  result.downsampled_source_points = source_down->size();
  result.downsampled_target_points = target_down->size();
  result.times.downsample_ms = stopwatch.lap();
  source_down = withNormals(source_down, used.normal_radius);
  target_down = withNormals(target_down, used.normal_radius);
  result.source_points = source_down->size();
  result.target_points = target_down->size();
  result.times.normals_ms = stopwatch.lap();
  const Features::Ptr source_features = fpfh(source_down, used.feature_radius);
  const Features::Ptr target_features = fpfh(target_down, used.feature_radius);
  result.times.features_ms = stopwatch.lap();

  FeatureRegistration<pcl::PointNormal, pcl::PointNormal, pcl::FPFHSignature33> registration;
  registration.setInputSource(source_down);
  registration.setInputTarget(target_down);
  registration.setSourceFeatures(source_features);
  registration.setTargetFeatures(target_features);
  registration.setMatching(used.matching);
  registration.setKBest(used.k_best);
  registration.setNoiseBound(used.noise_bound);
  registration.setRefinement(used.icp_iterations, used.icp_distance);
  Cloud aligned;
  registration.align(aligned);
  result.times.matching_ms = registration.lastTimes().matching_ms;
  result.times.robust_ms = registration.lastTimes().robust_ms;
  result.times.icp_ms = registration.lastTimes().refinement_ms;
  result.matches = registration.lastMatchCount();
  result.robust = registration.lastRobustResult();
  result.final_certificate = used.icp_iterations > 0 ? registration.lastRefinementResult()
                                                     : result.robust.asRegistrationResult();
  result.T_target_source = registration.lastTransformation();
  result.converged = registration.hasConverged();
  result.reason = registration.lastReason();
  return result;
}

}  // namespace certreg
