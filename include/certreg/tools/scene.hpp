#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <random>
#include <vector>

namespace certreg {

/// A sampled point of a synthetic scene, with the surface it was drawn from.
struct ScenePoint {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  ///< of the surface sampled
};

/// The two building-like layouts:
/// - kBlocks: an open square, a ground plane with boxes (walls and roofs) of random sizes and
///   headings, and poles at random places: planes of many headings fix every direction.
/// - kStreet: a straight street along x, a ground strip between two continuous facades, and
///   lamp posts (vertical lines) along both pavements: the planes fix every direction but the
///   one along the street, which only the posts fix.
enum class SceneLayout { kBlocks, kStreet };

/// A scene of the given layout, sampled on a regular grid of the given spacing (poles at a
/// quarter of it) with Gaussian noise of standard deviation `noise` along each axis. It has
/// planes, edges where they meet, corners (kBlocks) and lines (the poles).
struct SceneSettings {
  SceneLayout layout = SceneLayout::kBlocks;
  double extent = 20.0;         ///< kBlocks: the ground is [-extent/2, extent/2]^2
  int boxes = 6;                ///< kBlocks: number of buildings
  double street_length = 40.0;  ///< kStreet: x in [-length/2, length/2]
  double street_width = 12.0;   ///< kStreet: facade to facade, y in [-width/2, width/2]
  double facade_height = 10.0;  ///< kStreet
  int poles = 8;                ///< number of poles, 3 to 6 high
  double spacing = 0.25;        ///< sampling step on every surface
  double noise = 0.005;         ///< standard deviation of the sampling noise
};

const char* toString(SceneLayout layout);

/// The scene of `settings.layout`.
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
