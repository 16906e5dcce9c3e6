#pragma once

// Pruning of point-to-point correspondences before GNC: the pairwise consistency graph of their
// distances (an invariant of rigid motions), its cliques, and the clique whose rigid fit has the
// largest consensus. Internal to the library.

#include <cstddef>
#include <limits>
#include <vector>

#include "certreg/correspondence.hpp"
#include "consistency_graph.hpp"

namespace certreg {

/// consensusPoints' vertices and bounds on its work (RobustSettings has their meaning).
struct CliqueSearchSettings {
  GraphSettings graph;
  double seconds = std::numeric_limits<double>::infinity();
};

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

/// The consensus set (the vertices within their bound) of the best rigid fit to a clique of the
/// consistency graph (settings.graph says which correspondences are its vertices). A maximum clique
/// need not be rigid: pairwise distances can agree by chance among many outliers, and when inliers
/// are few such cliques outgrow theirs (at 99% outliers of 1000, cliques of 14 to 16 against 10
/// inliers). So cliques are scored by the truncated least-squares cost of their fit (Umeyama),
/// refitted once on its consensus: the consensus counted, ties broken by the residuals. In order,
/// until the best consensus holds at least 0.9 of the largest clique scored (it is rigid):
///  1. a maximum clique through a seed: of the 64 vertices of highest degree, the 8 adjacent to
///     most of the others (the inliers among them are a clique), and of those the one with the
///     largest greedy clique. Only the core of its neighbours that can hold a clique larger than
///     the greedy one is searched (each needs that many neighbours among the others), which at
///     80-95% outliers leaves little but the inliers;
///  2. a maximum clique of the whole graph;
///  3. for each vertex, a maximum clique of it with its later neighbours (the largest clique it is
///     the first vertex of), unless those neighbours are too few to beat the best consensus.
/// Ascending; empty as consistentPoints, and when the graph is denser than
/// settings.graph.max_density. After settings.seconds, the best so far.
std::vector<std::size_t> consensusPoints(const std::vector<Correspondence>& correspondences,
                                         const std::vector<double>& c2,
                                         const CliqueSearchSettings& settings);

}  // namespace certreg
