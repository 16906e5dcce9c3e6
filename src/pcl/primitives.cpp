// Explicit instantiations of classifyPrimitives for the common point types.
#include "certreg/pcl/impl/primitives.hpp"

#include <pcl/point_types.h>

namespace certreg {

template std::vector<PointPrimitive> classifyPrimitives(const pcl::PointCloud<pcl::PointXYZ>&,
                                                        const ClassifySettings&);
template std::vector<PointPrimitive> classifyPrimitives(const pcl::PointCloud<pcl::PointNormal>&,
                                                        const ClassifySettings&);
template std::vector<PointPrimitive> classifyPrimitives(
    const pcl::PointCloud<pcl::PointXYZINormal>&, const ClassifySettings&);
template std::vector<PointPrimitive> classifyPrimitives(
    const pcl::PointCloud<pcl::PointXYZRGBNormal>&, const ClassifySettings&);

}  // namespace certreg
