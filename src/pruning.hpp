#pragma once

// Pruning of point-to-point correspondences before GNC: the pairwise consistency graph of their
// distances (an invariant of rigid motions), its cliques, and the clique whose rigid fit has the
// largest consensus. Internal to the library.

#include <cstddef>
#include <limits>
#include <vector>

#include "certreg/correspondence.hpp"

namespace certreg {

/// Bounds on consensusPoints' work (RobustSettings has their meaning).
struct CliqueSearchLimits {
  double seconds = std::numeric_limits<double>::infinity();
  double max_density = 1.0;
};

/// Whether a correspondence is a plain point-to-point one (no information matrix, weight > 0).
bool isPlainPoint(const Correspondence& correspondence);

/// Whether the library was built with Cliquer (CERTREG_WITH_CLIQUER); without it
/// consistentPoints and consensusPoints find nothing.
bool haveCliqueSearch();

/// The indices of the plain point-to-point correspondences that form a maximum clique of their
/// consistency graph: i ~ j when
///   | ||x_i - x_j|| - ||y_i - y_j|| | <= c_i / sqrt(w_i) + c_j / sqrt(w_j),
/// which holds whenever both are inliers (r = sqrt(w) ||R x + t - y|| <= c), by the triangle
/// inequality. c2 holds each correspondence's squared bound. Ascending; empty when there are
/// fewer than three such correspondences.
std::vector<std::size_t> consistentPoints(const std::vector<Correspondence>& correspondences,
                                          const std::vector<double>& c2);

/// The consensus set (the plain points within their bound) of the best rigid fit to a clique
/// of the consistency graph. A maximum clique need not be rigid: pairwise distances can agree by
/// chance among many outliers, and when inliers are few such cliques outgrow theirs (at 99%
/// outliers of 1000, cliques of 14 to 16 against 10 inliers). So cliques are scored by the
/// truncated least-squares cost of their fit (Umeyama), refitted once on its consensus: the
/// consensus counted, ties broken by the residuals. The maximum
/// clique is scored first; when its consensus holds less than 0.9 of its vertices (it is not
/// rigid), so is, for each vertex, a maximum clique of it with its later neighbours (the
/// largest clique it is the first vertex of), unless those neighbours are too few to beat the
/// best consensus. Ascending; empty as consistentPoints, and when the graph is denser than
/// limits.max_density or the maximum clique is not found in time.
std::vector<std::size_t> consensusPoints(const std::vector<Correspondence>& correspondences,
                                         const std::vector<double>& c2,
                                         const CliqueSearchLimits& limits);

}  // namespace certreg
