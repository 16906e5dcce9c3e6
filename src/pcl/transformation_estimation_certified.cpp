// Explicit instantiations for the common point types; other types: define PCL_NO_PRECOMPILE or
// include certreg/pcl/impl/transformation_estimation_certified.hpp.
#include "certreg/pcl/impl/transformation_estimation_certified.hpp"

#include <pcl/point_types.h>

namespace certreg {

const char* toString(Metric metric) {
  switch (metric) {
    case Metric::kDefault:
      return "default";
    case Metric::kPointToPoint:
      return "point";
    case Metric::kPointToPlane:
      return "plane";
    case Metric::kMixed:
      return "mixed";
  }
  return "unknown";
}

const char* convergenceReason(
    pcl::registration::DefaultConvergenceCriteria<float>::ConvergenceState state) {
  using State = pcl::registration::DefaultConvergenceCriteria<float>::ConvergenceState;
  switch (state) {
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

#define CERTREG_INSTANTIATE(Source, Target)                                \
  template class TransformationEstimationCertified<Source, Target, float>; \
  template class TransformationEstimationCertified<Source, Target, double>;

CERTREG_INSTANTIATE(pcl::PointXYZ, pcl::PointXYZ)
CERTREG_INSTANTIATE(pcl::PointXYZ, pcl::PointNormal)
CERTREG_INSTANTIATE(pcl::PointNormal, pcl::PointNormal)
CERTREG_INSTANTIATE(pcl::PointXYZINormal, pcl::PointXYZINormal)
CERTREG_INSTANTIATE(pcl::PointXYZRGBNormal, pcl::PointXYZRGBNormal)

#undef CERTREG_INSTANTIATE

}  // namespace certreg
