#pragma once

// Helpers of the quadratic form's stage that other stages of the library share: the running
// centroid and the homogeneous rotation vector r~. Internal to the library.

#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "certreg/correspondence.hpp"
#include "certreg/quadratic_form.hpp"

namespace certreg {

/// The centroids of `count` correspondences, summed as they are added: each point enters
/// divided by the count, so that no partial sum exceeds the largest |coordinate| and none
/// overflows. After all `count` are added, `source` and `target` are the means.
class CentroidSum {
 public:
  explicit CentroidSum(std::size_t count)
      : inverse_count_(count == 0 ? 0.0 : 1.0 / static_cast<double>(count)) {}
  void add(const Correspondence& c) {
    source += inverse_count_ * c.source_point;
    target += inverse_count_ * c.target_point;
  }

  Eigen::Vector3d source = Eigen::Vector3d::Zero();  ///< mean of the source points
  Eigen::Vector3d target = Eigen::Vector3d::Zero();  ///< mean of the target points

 private:
  double inverse_count_;
};

/// Mean of the source points and of the target points (computed without overflow, CentroidSum).
void centroids(const std::vector<Correspondence>& correspondences, Eigen::Vector3d& source_centroid,
               Eigen::Vector3d& target_centroid);

/// The index of the homogeneous entry y in r~ = [vec(R); y].
constexpr int kHomogeneousIndex = 9;

/// r~ = [vec(R); 1], vec column-major.
Vector10d homogeneousRotation(const Eigen::Matrix3d& R);

}  // namespace certreg
