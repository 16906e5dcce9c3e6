// Explicit instantiations for the common point types with FPFH features; other types: define
// PCL_NO_PRECOMPILE or include certreg/pcl/impl/feature_registration.hpp.
#include "certreg/pcl/impl/feature_registration.hpp"

#include <pcl/point_types.h>

namespace certreg {

template class FeatureRegistration<pcl::PointXYZ, pcl::PointXYZ, pcl::FPFHSignature33>;
template class FeatureRegistration<pcl::PointNormal, pcl::PointNormal, pcl::FPFHSignature33>;

}  // namespace certreg
