#include "align.hpp"

#include "clouds.hpp"

namespace certreg::python {

CloudAlignmentResult runAlign(const DoubleArray& source, const DoubleArray& target,
                              const CloudAlignmentSettings& settings) {
  const Cloud::Ptr source_cloud = cloudOf(source, "source");
  const Cloud::Ptr target_cloud = cloudOf(target, "target");
  CloudAlignmentResult result;
  {
    py::gil_scoped_release release;
    result = alignClouds(*source_cloud, *target_cloud, settings);
  }
  // Settings out of range or no extent: nothing was tried (diagonal 0).
  if (!(result.diagonal > 0.0)) throw py::value_error(result.reason);
  return result;
}

}  // namespace certreg::python
