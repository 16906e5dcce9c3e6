#pragma once

#include <Eigen/Core>
#include <random>
#include <vector>

#include "certreg/correspondence.hpp"

namespace certreg::oracle {

/// A local minimum found by the oracle.
struct LocalMinimum {
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  double cost;
};

/// Independent reference: Levenberg-Marquardt on the 6-DoF pose with residuals computed directly
/// from the correspondences (no quadratic form, no marginalisation), started from many random
/// rotations. Returns every local minimum reached, cheapest first.
std::vector<LocalMinimum> multiStartLocalSearch(const std::vector<Correspondence>& correspondences,
                                                int starts, std::mt19937_64& rng);

/// Summed squared distances, recomputed directly.
double directCost(const std::vector<Correspondence>& correspondences, const Eigen::Matrix3d& R,
                  const Eigen::Vector3d& t);

}  // namespace certreg::oracle
