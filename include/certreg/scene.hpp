#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <random>
#include <vector>

namespace certreg {

/// A sampled point of a synthetic scene, with the surface it was drawn from.
struct ScenePoint {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // of the surface sampled
};

/// A building-like scene: a ground plane with boxes (walls and roofs) of random sizes and
/// headings, so that it has planes, edges and corners, and vertical poles (lines), sampled on a
/// regular grid of the given spacing (poles at a quarter of it) with Gaussian noise of standard
/// deviation `noise` along each axis.
struct SceneSettings {
  double extent = 20.0;   // the ground is [-extent/2, extent/2]^2
  int boxes = 6;          // number of buildings
  int poles = 8;          // number of poles, 3 to 6 high
  double spacing = 0.25;  // sampling step on every surface
  double noise = 0.005;   // standard deviation of the sampling noise
};

std::vector<ScenePoint> makeBuildingScene(const SceneSettings& settings, std::mt19937_64& rng);

/// Two partly overlapping scans of a scene: the points within `radius` of two viewpoints, the
/// source expressed in its own frame, T_target_source mapping it onto the target.
struct ScanPair {
  std::vector<ScenePoint> source;
  std::vector<ScenePoint> target;
  Eigen::Isometry3d T_target_source = Eigen::Isometry3d::Identity();
};

ScanPair makeScanPair(const std::vector<ScenePoint>& scene, const Eigen::Vector3d& target_view,
                      const Eigen::Vector3d& source_view, double radius,
                      const Eigen::Isometry3d& T_target_source);

}  // namespace certreg
