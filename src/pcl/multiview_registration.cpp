// Explicit instantiations for the common point types; other types: define PCL_NO_PRECOMPILE or
// include certreg/pcl/impl/multiview_registration.hpp.
#include "certreg/pcl/impl/multiview_registration.hpp"

#include <pcl/point_types.h>

namespace certreg {

const char* toString(MultiViewStatus status) {
  switch (status) {
    case MultiViewStatus::kConverged:
      return "converged";
    case MultiViewStatus::kNotConverged:
      return "not_converged";
    case MultiViewStatus::kNotCertified:
      return "not_certified";
    case MultiViewStatus::kInvalidInput:
      return "invalid_input";
  }
  return "invalid_input";
}

template class MultiViewRegistration<pcl::PointXYZ>;
template class MultiViewRegistration<pcl::PointNormal>;

}  // namespace certreg
