#include "clouds.hpp"

#include <Eigen/Core>
#include <memory>
#include <string>

namespace certreg::python {

Cloud::Ptr cloudOf(const DoubleArray& points, const char* name) {
  auto cloud = std::make_shared<Cloud>();
  cloud->resize(static_cast<std::size_t>(points.shape(0)));
  for (py::ssize_t k = 0; k < points.shape(0); ++k) {
    const Eigen::Map<const Eigen::Vector3d> point(points.data() + 3 * k);
    if (!point.allFinite()) {
      throw py::value_error(std::string(name) + "[" + std::to_string(k) + "]: non-finite value");
    }
    (*cloud)[static_cast<std::size_t>(k)].getVector3fMap() = point.cast<float>();
  }
  return cloud;
}

}  // namespace certreg::python
