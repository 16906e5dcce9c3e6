#pragma once

#include <Eigen/Core>
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include "certreg/posegraph/pose_graph.hpp"

namespace certreg {

/// A 3D pose graph in g2o's text format, one record a line ('#' starts a comment):
///   VERTEX_SE3:QUAT id x y z qx qy qz qw          an initial pose T_world_id
///   EDGE_SE3:QUAT i j x y z qx qy qz qw I11 I12 ... I16 I22 ... I66
/// an edge measuring T_i^-1 T_j with the upper triangle, row by row, of its 6 x 6 information
/// matrix on (translation, rotation), which must be positive definite; its weights are
/// isotropicWeights of it. FIX lines are read and ignored (solvers fix pose 0; the cost does
/// not depend on which pose is fixed). Poses are numbered from 0; pose_count is one more than
/// the largest index of a vertex or an edge.
struct G2oFile {
  PoseGraph graph;
  /// One a pose: the vertex's, or the identity where the file has no vertex for the pose.
  std::vector<Pose> initial_poses;
  /// Edge k's information matrix as read (symmetric).
  std::vector<Eigen::Matrix<double, 6, 6>> information;
  std::optional<int> error_line;  ///< 1-based, set when the text is malformed
  std::string error;              ///< the reason without the location; empty when read whole

  bool ok() const { return error.empty(); }
};

G2oFile parseG2o(std::istream& input);
/// Reads a file; one that cannot be opened gets an error without a line.
G2oFile readG2oFile(const std::string& path);
/// "PATH:LINE: reason", or "PATH: reason" for a file that could not be read.
std::string describeError(const std::string& path, const G2oFile& file);

/// The graph's edges (measurements and information as read) with the given poses as vertices,
/// 17 significant digits.
void writeG2o(std::ostream& output, const G2oFile& file, const std::vector<Pose>& poses);

}  // namespace certreg
