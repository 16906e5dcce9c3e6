// Explicit instantiations for the common point types; other types: define PCL_NO_PRECOMPILE or
// include certreg/pcl/impl/correspondence_estimation_by_primitive.hpp.
#include "certreg/pcl/impl/correspondence_estimation_by_primitive.hpp"

#include <pcl/point_types.h>

namespace certreg {

#define CERTREG_INSTANTIATE(Source, Target)                                  \
  template class CorrespondenceEstimationByPrimitive<Source, Target, float>; \
  template class CorrespondenceEstimationByPrimitive<Source, Target, double>;

CERTREG_INSTANTIATE(pcl::PointXYZ, pcl::PointXYZ)
CERTREG_INSTANTIATE(pcl::PointNormal, pcl::PointNormal)
CERTREG_INSTANTIATE(pcl::PointXYZINormal, pcl::PointXYZINormal)
CERTREG_INSTANTIATE(pcl::PointXYZRGBNormal, pcl::PointXYZRGBNormal)

#undef CERTREG_INSTANTIATE

}  // namespace certreg
