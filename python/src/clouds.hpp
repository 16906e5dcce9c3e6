#pragma once

// (N, 3) numpy arrays as PCL clouds, for certreg.icp and certreg.align.

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "arrays.hpp"

namespace certreg::python {

using Cloud = pcl::PointCloud<pcl::PointNormal>;

/// The (N, 3) points as a cloud in float; ValueError "name[k]: non-finite value" when a point is
/// not finite.
Cloud::Ptr cloudOf(const DoubleArray& points, const char* name);

}  // namespace certreg::python
