#pragma once

// Pruning of point-to-point correspondences before GNC: the pairwise consistency graph of their
// distances (an invariant of rigid motions) and its maximum clique. Internal to the library.

#include <cstddef>
#include <vector>

#include "certreg/correspondence.hpp"

namespace certreg {

/// Whether a correspondence is a plain point-to-point one (no information matrix, weight > 0).
bool isPlainPoint(const Correspondence& correspondence);

/// Whether the library was built with Cliquer (CERTREG_WITH_CLIQUER); without it
/// consistentPoints finds nothing.
bool haveCliqueSearch();

/// The indices of the plain point-to-point correspondences that form a maximum clique of their
/// consistency graph: i ~ j when
///   | ||x_i - x_j|| - ||y_i - y_j|| | <= c_i / sqrt(w_i) + c_j / sqrt(w_j),
/// which holds whenever both are inliers (r = sqrt(w) ||R x + t - y|| <= c), by the triangle
/// inequality. c2 holds each correspondence's squared bound. Ascending; empty when there are
/// fewer than three such correspondences.
std::vector<std::size_t> consistentPoints(const std::vector<Correspondence>& correspondences,
                                          const std::vector<double>& c2);

}  // namespace certreg
