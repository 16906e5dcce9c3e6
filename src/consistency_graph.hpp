#pragma once

// The consistency graph of point-to-point correspondences: i ~ j when
//   | ||x_i - x_j|| - ||y_i - y_j|| | <= c_i / sqrt(w_i) + c_j / sqrt(w_j),
// which holds whenever both are inliers (r = sqrt(w) ||R x + t - y|| <= c), by the triangle
// inequality, as rigid motions keep distances. Internal to the library.

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "certreg/correspondence.hpp"

namespace certreg {

/// Whether a correspondence is a plain point-to-point one (no information matrix, weight > 0).
bool isPlainPoint(const Correspondence& correspondence);

/// Which correspondences are the graph's vertices, and when its rows are built.
struct GraphSettings {
  /// When positive, point-to-line and point-to-plane correspondences (weight > 0) join the plain
  /// points with their target point (the anchor) and this bound on ||R x + t - anchor||: true
  /// when the line or plane was fitted around the point matched to x.
  double anchor_bound = 0.0;
  /// The rows are left empty when the density estimated from 32 evenly spaced rows is above
  /// this: building them costs as much as the rest of a robust solve, and dense graphs prune
  /// little.
  double max_density = 1.0;
};

/// Whether a correspondence is a vertex of the graph under these settings.
bool isGraphVertex(const Correspondence& correspondence, const GraphSettings& settings);

/// The plain points and their consistency graph as bit rows: vertex a's row is `words` 64-bit
/// words, bit b % 64 of word b / 64 set when a ~ b (never a ~ a); symmetric.
struct ConsistencyGraph {
  std::vector<std::size_t> points;  ///< vertex -> correspondence, ascending
  Eigen::Matrix3Xd x, y;            ///< source and target points, a column a vertex
  /// The bound on ||R x_i + t - y_i||: c_i / sqrt(w_i) for plain points, the anchor bound for
  /// lines and planes.
  Eigen::VectorXd slack;
  int words = 0;
  std::vector<std::uint64_t> rows;  ///< empty when not built (consistencyGraph)

  int vertices() const { return static_cast<int>(points.size()); }
  const std::uint64_t* row(int v) const {
    return rows.data() + static_cast<std::size_t>(v) * static_cast<std::size_t>(words);
  }
  std::int64_t edges() const;  ///< ordered pairs a ~ b, so twice the edges
  double density() const;      ///< edges() over the n (n - 1) ordered pairs
};

inline bool hasEdge(const std::uint64_t* row, int w) { return (row[w / 64] >> (w % 64)) & 1u; }
inline void setBit(std::uint64_t* row, int w) { row[w / 64] |= std::uint64_t{1} << (w % 64); }
inline void clearBit(std::uint64_t* row, int w) { row[w / 64] &= ~(std::uint64_t{1} << (w % 64)); }
/// The set bits of `words` words at a; of a AND b. With the CPU's popcount instruction where it
/// has one (chosen at load time), as these counts dominate the clique search's own work.
int countBits(const std::uint64_t* a, int words);
int countCommon(const std::uint64_t* a, const std::uint64_t* b, int words);

/// The graph of the vertices among the correspondences (c2: each one's squared bound).
ConsistencyGraph consistencyGraph(const std::vector<Correspondence>& correspondences,
                                  const std::vector<double>& c2,
                                  const GraphSettings& settings = {});

/// The vertices in decreasing order of degree (stable).
std::vector<int> verticesByDegree(const ConsistencyGraph& graph);

}  // namespace certreg
