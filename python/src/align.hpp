#pragma once

// certreg.align: global registration of two numpy clouds with no initial guess.

#include <optional>

#include "arrays.hpp"
#include "certreg/pcl/cloud_alignment.hpp"

namespace certreg::python {

/// The source (N, 3) registered onto the target (M, 3) by certreg::alignClouds; ValueError for
/// a non-finite point, bad settings or clouds without extent. The GIL is released while aligning.
CloudAlignmentResult runAlign(const DoubleArray& source, const DoubleArray& target,
                              const CloudAlignmentSettings& settings);

}  // namespace certreg::python
