#include "certreg/posegraph/pose_graph.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <cmath>
#include <limits>
#include <numeric>

#include "data_matrix.hpp"

namespace certreg {

namespace {

constexpr double kRotationTolerance = 1e-6;  // of |R^T R - I| and |det R - 1| for measured R_ij

// Whether every pose is reached from pose 0 by the edges `uses` accepts (union-find).
template <typename Uses>
bool connected(const PoseGraph& graph, Uses uses) {
  std::vector<std::size_t> parent(graph.pose_count);
  std::iota(parent.begin(), parent.end(), std::size_t{0});
  auto root = [&](std::size_t k) {
    while (parent[k] != k) k = parent[k] = parent[parent[k]];
    return k;
  };
  std::size_t components = graph.pose_count;
  for (const PoseGraphEdge& edge : graph.edges) {
    if (!uses(edge)) continue;
    const std::size_t a = root(edge.i), b = root(edge.j);
    if (a != b) {
      parent[a] = b;
      --components;
    }
  }
  return components == 1;
}

// tr(B^-1) of a symmetric block, or infinity when it is not positive definite.
double inverseTrace(const Eigen::Matrix3d& block) {
  const Eigen::LLT<Eigen::Matrix3d> llt(block);
  if (llt.info() != Eigen::Success) return std::numeric_limits<double>::infinity();
  return llt.solve(Eigen::Matrix3d::Identity()).trace();
}

}  // namespace

IsotropicWeights isotropicWeights(const Eigen::Matrix<double, 6, 6>& information) {
  const double translation_trace = inverseTrace(information.topLeftCorner<3, 3>());
  const double rotation_trace = inverseTrace(information.bottomRightCorner<3, 3>());
  IsotropicWeights weights;
  if (std::isfinite(translation_trace) && translation_trace > 0.0) {
    weights.tau = 3.0 / translation_trace;
  }
  if (std::isfinite(rotation_trace) && rotation_trace > 0.0) {
    weights.kappa = 3.0 / (2.0 * rotation_trace);
  }
  return weights;
}

std::string poseGraphError(const PoseGraph& graph) {
  if (graph.pose_count == 0) return "no poses";
  for (std::size_t k = 0; k < graph.edges.size(); ++k) {
    const PoseGraphEdge& edge = graph.edges[k];
    const std::string at = "edge " + std::to_string(k) + ": ";
    if (edge.i >= graph.pose_count || edge.j >= graph.pose_count) {
      return at + "pose index out of range (" + std::to_string(graph.pose_count) + " poses)";
    }
    if (edge.i == edge.j) return at + "from a pose to itself";
    if (!edge.R_ij.allFinite() || !edge.t_ij.allFinite() || !std::isfinite(edge.kappa) ||
        !std::isfinite(edge.tau)) {
      return at + "non-finite value";
    }
    if (edge.kappa < 0.0 || edge.tau < 0.0) return at + "negative weight";
    const double orthogonality =
        (edge.R_ij.transpose() * edge.R_ij - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
    if (orthogonality > kRotationTolerance ||
        std::abs(edge.R_ij.determinant() - 1.0) > kRotationTolerance) {
      return at + "measured R_ij is not a rotation";
    }
  }
  if (!connected(graph, [](const PoseGraphEdge& edge) { return edge.tau > 0.0; })) {
    return "poses not connected by edges of positive translation weight";
  }
  if (!connected(graph, [](const PoseGraphEdge& edge) { return edge.kappa > 0.0; })) {
    return "poses not connected by edges of positive rotation weight";
  }
  return "";
}

double poseGraphCost(const PoseGraph& graph, const std::vector<Pose>& poses) {
  double cost = 0.0;
  for (const PoseGraphEdge& edge : graph.edges) {
    const Pose& from = poses[edge.i];
    const Pose& to = poses[edge.j];
    cost += edge.kappa * (to.R - from.R * edge.R_ij).squaredNorm() +
            edge.tau * (to.t - from.t - from.R * edge.t_ij).squaredNorm();
  }
  return cost;
}

Eigen::SparseMatrix<double> dataMatrixTerms(const PoseGraph& graph, DataMatrixTerms terms) {
  const Eigen::Index n = static_cast<Eigen::Index>(graph.pose_count);
  std::vector<Eigen::Triplet<double>> triplets;
  triplets.reserve(graph.edges.size() * 64);
  auto add = [&](Eigen::Index row, Eigen::Index col, double value) {
    triplets.emplace_back(row, col,
                          terms == DataMatrixTerms::kValues       ? value
                          : terms == DataMatrixTerms::kMagnitudes ? std::abs(value)
                                                                  : 1.0);
  };
  auto rotationIndex = [n](std::size_t pose) { return n + 3 * static_cast<Eigen::Index>(pose); };
  for (const PoseGraphEdge& edge : graph.edges) {
    const Eigen::Index ti = static_cast<Eigen::Index>(edge.i);
    const Eigen::Index tj = static_cast<Eigen::Index>(edge.j);
    const Eigen::Index ri = rotationIndex(edge.i), rj = rotationIndex(edge.j);
    // kappa ||X a||_F^2 with X a = R_j - R_i R_ij: a = I on R_j's rows, -R_ij on R_i's.
    for (Eigen::Index a = 0; a < 3; ++a) {
      add(ri + a, ri + a, edge.kappa);  // R_ij R_ij^T = I
      add(rj + a, rj + a, edge.kappa);
      for (Eigen::Index b = 0; b < 3; ++b) {
        add(ri + a, rj + b, -edge.kappa * edge.R_ij(a, b));
        add(rj + b, ri + a, -edge.kappa * edge.R_ij(a, b));
      }
    }
    // tau |X b|^2 with X b = t_j - t_i - R_i t_ij: b = 1 at t_j, -1 at t_i, -t_ij on R_i's rows.
    add(ti, ti, edge.tau);
    add(tj, tj, edge.tau);
    add(ti, tj, -edge.tau);
    add(tj, ti, -edge.tau);
    for (Eigen::Index a = 0; a < 3; ++a) {
      const double product = edge.tau * edge.t_ij(a);
      add(tj, ri + a, -product);
      add(ri + a, tj, -product);
      add(ti, ri + a, product);
      add(ri + a, ti, product);
      for (Eigen::Index b = a; b < 3; ++b) {  // the same rounding on both sides
        add(ri + a, ri + b, product * edge.t_ij(b));
        if (b != a) add(ri + b, ri + a, product * edge.t_ij(b));
      }
    }
  }
  Eigen::SparseMatrix<double> M(4 * n, 4 * n);
  M.setFromTriplets(triplets.begin(), triplets.end());  // duplicates summed in order
  return M;
}

Eigen::SparseMatrix<double> poseGraphDataMatrix(const PoseGraph& graph) {
  return dataMatrixTerms(graph, DataMatrixTerms::kValues);
}

}  // namespace certreg
