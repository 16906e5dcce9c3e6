#pragma once

#include <pcl/point_cloud.h>

#include <Eigen/Core>
#include <vector>

#include "certreg/correspondence.hpp"

namespace certreg {

/// The model primitive a target point stands for: a plane (with its unit normal), a line (with
/// its unit direction) or a point (direction unused).
struct PointPrimitive {
  PrimitiveType type = PrimitiveType::kPoint;
  Eigen::Vector3f direction = Eigen::Vector3f::Zero();
};

/// How classifyPrimitives reads a neighbourhood. With covariance eigenvalues l0 <= l1 <= l2:
/// a line when l1 <= line_ratio * l2 (one dominant direction, the direction of l2), else a plane
/// when l0 <= plane_ratio * l1 (the normal is the direction of l0), else a point.
/// The default plane_ratio makes a point only of a neighbourhood without a dominant normal
/// (clutter, l0 about l1): where two faces meet (l0 / l1 about 0.34 at 20 neighbours) or three
/// (about 0.47) the label is a plane, normal on the bisector, as PCL's normal estimation makes
/// it. Point-to-point terms at edges and corners pull harder towards wrong neighbours inside
/// ICP (the README's basin sweep); a plane_ratio of 0.05 labels them points.
struct ClassifySettings {
  int k_neighbours = 20;     ///< neighbourhood size, used when radius is 0
  double radius = 0.0;       ///< neighbourhood radius (> 0 overrides k_neighbours)
  double line_ratio = 0.05;  ///< l1 / l2 below this: a line
  double plane_ratio = 0.5;  ///< l0 / l1 below this: a plane
  int min_neighbours = 5;    ///< fewer (or a non-finite point): a point
};

/// Labels every point of `cloud` (same indexing) from the eigenvalues of its neighbourhood
/// covariance. Non-finite points are labelled points; the estimator skips them anyway.
template <typename PointT>
std::vector<PointPrimitive> classifyPrimitives(const pcl::PointCloud<PointT>& cloud,
                                               const ClassifySettings& settings = {});

}  // namespace certreg

#ifdef PCL_NO_PRECOMPILE
#include "certreg/pcl/impl/primitives.hpp"
#endif
