#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <random>
#include <vector>

#include "certreg/correspondence.hpp"

namespace certreg {

/// How many correspondences of each kind a problem has; m_hat = 3 points + 2 lines + planes.
struct PrimitiveMix {
  int points = 0;
  int lines = 0;
  int planes = 0;
  int effectiveCount() const { return 3 * points + 2 * lines + planes; }
};

/// A random mix adding up to exactly m_hat (m_hat >= 1), each kind equally likely at each draw.
PrimitiveMix randomMix(int m_hat, std::mt19937_64& rng);

/// The synthetic generator of the paper (sec. 5.1): each primitive through a random point in a
/// ball of radius `radius` (lines and planes with a random unit direction); the measured point is
/// a random point of the primitive (within `radius` of its anchor) moved by Gaussian noise of
/// standard deviation sigma, then expressed in the source frame of a random pose.
struct SyntheticSettings {
  PrimitiveMix mix;
  double sigma = 0.0;
  double radius = 10.0;
  double translation_range = 10.0;  ///< |t| components uniform in [-range, range]
  /// This fraction of the correspondences (rounded), drawn at random, get a target point uniform
  /// in the cube [-radius, radius]^3 instead: outliers.
  double outlier_fraction = 0.0;
};

struct SyntheticProblem {
  std::vector<Correspondence> correspondences;
  Eigen::Matrix3d R_target_source = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t_target_source = Eigen::Vector3d::Zero();
  std::vector<std::size_t> outliers;  ///< indices of the outliers, ascending
};

SyntheticProblem generateProblem(const SyntheticSettings& settings, std::mt19937_64& rng);

/// A rotation uniformly distributed on SO(3).
Eigen::Matrix3d randomRotation(std::mt19937_64& rng);

}  // namespace certreg
