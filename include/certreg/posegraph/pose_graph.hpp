#pragma once

// Pose graphs: poses T_i = (R_i, t_i) in one world frame, related by noisy relative-pose
// measurements, with the isotropic weights of SE-Sync (Rosen et al., IJRR 2019, eq. 10).

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

namespace certreg {

/// A rigid pose T_world_i: x_world = R x_i + t.
struct Pose {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
};

/// A measurement of T_i^-1 T_j, i.e. of pose j in the frame of pose i, with the cost
/// kappa ||R_j - R_i R_ij||_F^2 + tau ||t_j - t_i - R_i t_ij||^2, or, when weight_matrix is set,
/// tr(D Omega D^T) with D = [R_j - R_i R_ij, t_j - t_i - R_i t_ij] (3 x 4): both invariant under
/// a common rigid motion of the poses.
struct PoseGraphEdge {
  std::size_t i = 0;
  std::size_t j = 0;
  Eigen::Matrix3d R_ij = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t_ij = Eigen::Vector3d::Zero();
  double kappa = 1.0;  ///< rotation weight, >= 0
  double tau = 1.0;    ///< translation weight, >= 0
  /// Omega, symmetric PSD, on the columns of [R | t] (its upper triangle is read); replaces
  /// kappa and tau (which are Omega = diag(kappa, kappa, kappa, tau)).
  std::optional<Eigen::Matrix4d> weight_matrix;

  /// Omega: weight_matrix, or diag(kappa, kappa, kappa, tau).
  Eigen::Matrix4d omega() const;
};

/// A point seen in two scans: point_i in the frame of pose i, point_j in that of pose j, with
/// the cost weight ||(R_i point_i + t_i) - (R_j point_j + t_j)||^2, the two in the world frame.
/// Point pairs alone make the exact multi-view point-to-point objective; they mix freely with
/// edges.
struct PosePointPair {
  std::size_t i = 0;
  std::size_t j = 0;
  Eigen::Vector3d point_i = Eigen::Vector3d::Zero();
  Eigen::Vector3d point_j = Eigen::Vector3d::Zero();
  double weight = 1.0;  ///< >= 0
};

/// Poses 0 to pose_count - 1, the edges between them and point pairs. The cost, summed over
/// both, is invariant under a common rigid motion of all poses: solvers fix pose 0.
struct PoseGraph {
  std::size_t pose_count = 0;
  std::vector<PoseGraphEdge> edges;
  std::vector<PosePointPair> point_pairs;
};

/// The weights (kappa, tau) of a 6 x 6 information matrix on (translation, rotation), in g2o's
/// order: tau = 3 / tr(Omega_tt^-1), kappa = 3 / (2 tr(Omega_RR^-1)), the isotropic weights
/// closest to it in the information divergence (SE-Sync, as it reads g2o files). Zero where a
/// block is not positive definite.
struct IsotropicWeights {
  double kappa = 0.0;
  double tau = 0.0;
};
IsotropicWeights isotropicWeights(const Eigen::Matrix<double, 6, 6>& information);

/// Why a pose graph cannot be solved, or "" when it can: no poses, an edge's index out of range
/// or from a pose to itself, a non-finite value, a measured R_ij that is not a rotation (within
/// 1e-6), a negative weight, a weight matrix that is not symmetric PSD (within 1e-12 of its
/// largest entry), or poses not connected by edges of positive translation weight (Omega_33:
/// translations not fixed) and of positive rotation weight (Omega's rotation block: rotations
/// not fixed; point pairs of positive weight count for both). Edge k's problem is reported as
/// "edge k: reason", point pair k's as "point pair k: reason".
std::string poseGraphError(const PoseGraph& graph);

/// One edge's cost at poses (one a pose of the graph): tr(D Omega D^T).
double edgeCost(const PoseGraphEdge& edge, const std::vector<Pose>& poses);

/// One point pair's cost at poses.
double pointPairCost(const PosePointPair& pair, const std::vector<Pose>& poses);

/// The cost of poses (one a pose of the graph), summed over the edges and the point pairs.
double poseGraphCost(const PoseGraph& graph, const std::vector<Pose>& poses);

/// The cost as a quadratic form: cost = tr(X M X^T) for X = [t_0 ... t_(n-1) R_0 ... R_(n-1)]
/// (3 x 4n), M symmetric positive semidefinite (4n x 4n), the translations' block first.
Eigen::SparseMatrix<double> poseGraphDataMatrix(const PoseGraph& graph);

}  // namespace certreg
