#pragma once

// Pruning of point-to-point correspondences before GNC: the pairwise consistency graph of their
// distances (an invariant of rigid motions) and its maximum clique. Internal to the library.

#include <cstddef>
#include <vector>

#include "certreg/correspondence.hpp"

namespace certreg {

/// Whether a correspondence is a plain point-to-point one (no information matrix, weight > 0).
bool isPlainPoint(const Correspondence& correspondence);

/// The indices of plain point-to-point correspondences that form a clique of at least
/// `at_least` members (a maximum clique when at_least is 0) of the consistency graph: i ~ j when
///   | ||x_i - x_j|| - ||y_i - y_j|| | <= c_i / sqrt(w_i) + c_j / sqrt(w_j),
/// which holds whenever both are inliers (r = sqrt(w) ||R x + t - y|| <= c), by the triangle
/// inequality. c2 holds each correspondence's squared bound. Ascending; empty when there is no
/// such clique or fewer than three such correspondences.
std::vector<std::size_t> consistentPoints(const std::vector<Correspondence>& correspondences,
                                          const std::vector<double>& c2, std::size_t at_least);

}  // namespace certreg
