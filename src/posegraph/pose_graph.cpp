#include "certreg/posegraph/pose_graph.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "data_matrix.hpp"

namespace certreg {

namespace {

constexpr double kRotationTolerance = 1e-6;  // of |R^T R - I| and |det R - 1| for measured R_ij
constexpr double kWeightMatrixTolerance = 1e-12;  // relative, of Omega's symmetry and eigenvalues
// addWeightedEdge's products landing on one entry: X's columns of a pose's rotation appear in
// four of D's entries lists (one for each column of D), so a pair of them 4 x 4 times.
constexpr std::size_t kTermsAnEdgeAddsToAnEntry = 16;

// Whether every pose is reached from pose 0 by the edges `uses` accepts and the point pairs of
// positive weight (union-find).
template <typename Uses>
bool connected(const PoseGraph& graph, Uses uses) {
  std::vector<std::size_t> parent(graph.pose_count);
  std::iota(parent.begin(), parent.end(), std::size_t{0});
  auto root = [&](std::size_t k) {
    while (parent[k] != k) k = parent[k] = parent[parent[k]];
    return k;
  };
  std::size_t components = graph.pose_count;
  auto join = [&](std::size_t i, std::size_t j) {
    const std::size_t a = root(i), b = root(j);
    if (a != b) {
      parent[a] = b;
      --components;
    }
  };
  for (const PoseGraphEdge& edge : graph.edges) {
    if (uses(edge)) join(edge.i, edge.j);
  }
  for (const PosePointPair& pair : graph.point_pairs) {
    if (pair.weight > 0.0) join(pair.i, pair.j);
  }
  return components == 1;
}

// A_e Omega A_e^T for D = X A_e (A_e: 4n x 4, at most 17 non-zeros in 8 of X's columns): every
// product A_u Omega_(c_u c_v) A_v of two non-zeros once, in long double, summed per entry of the
// 8 x 8 block with the sum of the products' magnitudes, added to (p_u, p_v) and to (p_v, p_u)
// together so that the sums are symmetric to the bit; add(row, col, sum, magnitudes) then for
// each of the 64 entries.
template <typename Add>
void addWeightedEdge(const PoseGraphEdge& edge, Eigen::Index n, Add& add) {
  struct Entry {
    int local;   // X's column: R_j's three, R_i's three, t_j, t_i
    int column;  // of D
    double value;
  };
  std::vector<Entry> entries;
  entries.reserve(17);
  for (int c = 0; c < 3; ++c) {  // D's column c: (R_j)_c - sum_a (R_i)_a R_ij(a, c)
    entries.push_back({c, c, 1.0});
    for (int a = 0; a < 3; ++a) entries.push_back({3 + a, c, -edge.R_ij(a, c)});
  }
  entries.push_back({6, 3, 1.0});  // D's column 3: t_j - t_i - sum_a (R_i)_a t_ij(a)
  entries.push_back({7, 3, -1.0});
  for (int a = 0; a < 3; ++a) entries.push_back({3 + a, 3, -edge.t_ij(a)});
  const Eigen::Matrix4d omega = edge.omega();
  Eigen::Matrix<long double, 8, 8> sums = Eigen::Matrix<long double, 8, 8>::Zero();
  Eigen::Matrix<long double, 8, 8> magnitudes = Eigen::Matrix<long double, 8, 8>::Zero();
  for (std::size_t u = 0; u < entries.size(); ++u) {
    for (std::size_t v = u; v < entries.size(); ++v) {
      const long double value = static_cast<long double>(entries[u].value) *
                                omega(entries[u].column, entries[v].column) * entries[v].value;
      const int a = entries[u].local, b = entries[v].local;
      sums(a, b) += value;
      magnitudes(a, b) += std::abs(value);
      if (u != v) {
        sums(b, a) += value;
        magnitudes(b, a) += std::abs(value);
      }
    }
  }
  const Eigen::Index ti = static_cast<Eigen::Index>(edge.i);
  const Eigen::Index tj = static_cast<Eigen::Index>(edge.j);
  const Eigen::Index rows[8] = {
      n + 3 * tj, n + 3 * tj + 1, n + 3 * tj + 2, n + 3 * ti, n + 3 * ti + 1, n + 3 * ti + 2, tj,
      ti};
  for (int b = 0; b < 8; ++b) {
    for (int a = 0; a < 8; ++a) add(rows[a], rows[b], sums(a, b), magnitudes(a, b));
  }
}

// w a a^T for the residual X a = (R_i p_i + t_i) - (R_j p_j + t_j), a on the same 8 columns
// as addWeightedEdge's (R_j's, R_i's, t_j, t_i): one product w a_u a_v an entry.
template <typename Add>
void addPointPair(const PosePointPair& pair, Eigen::Index n, Add& add) {
  Eigen::Matrix<long double, 8, 1> a;
  a << -pair.point_j.cast<long double>(), pair.point_i.cast<long double>(), -1.0L, 1.0L;
  const Eigen::Index ti = static_cast<Eigen::Index>(pair.i);
  const Eigen::Index tj = static_cast<Eigen::Index>(pair.j);
  const Eigen::Index rows[8] = {
      n + 3 * tj, n + 3 * tj + 1, n + 3 * tj + 2, n + 3 * ti, n + 3 * ti + 1, n + 3 * ti + 2, tj,
      ti};
  for (int c = 0; c < 8; ++c) {
    for (int r = 0; r < 8; ++r) {
      const long double value = pair.weight * a(r) * a(c);
      add(rows[r], rows[c], value, std::abs(value));
    }
  }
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

Eigen::Matrix4d PoseGraphEdge::omega() const {
  if (weight_matrix) {
    // The upper triangle, mirrored: exactly symmetric.
    Eigen::Matrix4d omega = weight_matrix->triangularView<Eigen::Upper>();
    omega.triangularView<Eigen::StrictlyLower>() = omega.transpose();
    return omega;
  }
  return Eigen::Vector4d(kappa, kappa, kappa, tau).asDiagonal();
}

// Why poses i and j cannot be a term's, or "".
std::string posesError(std::size_t i, std::size_t j, std::size_t pose_count) {
  if (i >= pose_count || j >= pose_count) {
    return "pose index out of range (" + std::to_string(pose_count) + " poses)";
  }
  return i == j ? "from a pose to itself" : "";
}

std::string poseGraphError(const PoseGraph& graph) {
  if (graph.pose_count == 0) return "no poses";
  for (std::size_t k = 0; k < graph.edges.size(); ++k) {
    const PoseGraphEdge& edge = graph.edges[k];
    const std::string at = "edge " + std::to_string(k) + ": ";
    if (std::string error = posesError(edge.i, edge.j, graph.pose_count); !error.empty()) {
      return at + error;
    }
    if (!edge.R_ij.allFinite() || !edge.t_ij.allFinite() || !std::isfinite(edge.kappa) ||
        !std::isfinite(edge.tau)) {
      return at + "non-finite value";
    }
    if (edge.weight_matrix) {
      const Eigen::Matrix4d& omega = *edge.weight_matrix;
      if (!omega.allFinite()) return at + "non-finite value";
      const double largest = omega.cwiseAbs().maxCoeff();
      if ((omega - omega.transpose()).cwiseAbs().maxCoeff() > kWeightMatrixTolerance * largest) {
        return at + "weight matrix is not symmetric";
      }
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eigen(edge.omega(),
                                                                 Eigen::EigenvaluesOnly);
      if (eigen.eigenvalues()(0) < -kWeightMatrixTolerance * largest) {
        return at + "weight matrix is not positive semidefinite";
      }
    } else if (edge.kappa < 0.0 || edge.tau < 0.0) {
      return at + "negative weight";
    }
    const double orthogonality =
        (edge.R_ij.transpose() * edge.R_ij - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
    if (orthogonality > kRotationTolerance ||
        std::abs(edge.R_ij.determinant() - 1.0) > kRotationTolerance) {
      return at + "measured R_ij is not a rotation";
    }
  }
  for (std::size_t k = 0; k < graph.point_pairs.size(); ++k) {
    const PosePointPair& pair = graph.point_pairs[k];
    const std::string at = "point pair " + std::to_string(k) + ": ";
    if (std::string error = posesError(pair.i, pair.j, graph.pose_count); !error.empty()) {
      return at + error;
    }
    if (!pair.point_i.allFinite() || !pair.point_j.allFinite() || !std::isfinite(pair.weight)) {
      return at + "non-finite value";
    }
    if (pair.weight < 0.0) return at + "negative weight";
  }
  if (!connected(graph, [](const PoseGraphEdge& edge) { return edge.omega()(3, 3) > 0.0; })) {
    return "poses not connected by edges of positive translation weight";
  }
  if (!connected(graph, [](const PoseGraphEdge& edge) {
        return edge.omega().topLeftCorner<3, 3>().trace() > 0.0;
      })) {
    return "poses not connected by edges of positive rotation weight";
  }
  return "";
}

double edgeCost(const PoseGraphEdge& edge, const std::vector<Pose>& poses) {
  const Pose& from = poses[edge.i];
  const Pose& to = poses[edge.j];
  Eigen::Matrix<double, 3, 4> D;
  D.leftCols<3>() = to.R - from.R * edge.R_ij;
  D.col(3) = to.t - from.t - from.R * edge.t_ij;
  return (D * edge.omega() * D.transpose()).trace();
}

double pointPairCost(const PosePointPair& pair, const std::vector<Pose>& poses) {
  const Pose& a = poses[pair.i];
  const Pose& b = poses[pair.j];
  return pair.weight * ((a.R * pair.point_i + a.t) - (b.R * pair.point_j + b.t)).squaredNorm();
}

double poseGraphCost(const PoseGraph& graph, const std::vector<Pose>& poses) {
  double cost = 0.0;
  for (const PoseGraphEdge& edge : graph.edges) cost += edgeCost(edge, poses);
  for (const PosePointPair& pair : graph.point_pairs) cost += pointPairCost(pair, poses);
  return cost;
}

DataMatrixTerms dataMatrixTerms(const PoseGraph& graph) {
  const Eigen::Index n = static_cast<Eigen::Index>(graph.pose_count);
  std::vector<Eigen::Triplet<long double>> sums, magnitudes;
  sums.reserve((graph.edges.size() + graph.point_pairs.size()) * 64);
  magnitudes.reserve((graph.edges.size() + graph.point_pairs.size()) * 64);
  auto add = [&](Eigen::Index row, Eigen::Index col, long double sum, long double magnitude) {
    sums.emplace_back(row, col, sum);
    magnitudes.emplace_back(row, col, magnitude);
  };
  for (const PoseGraphEdge& edge : graph.edges) addWeightedEdge(edge, n, add);
  for (const PosePointPair& pair : graph.point_pairs) addPointPair(pair, n, add);
  DataMatrixTerms terms;
  terms.precise.resize(4 * n, 4 * n);
  terms.precise.setFromTriplets(sums.begin(), sums.end());  // duplicates summed in order
  terms.values = terms.precise.cast<double>();
  terms.magnitudes.resize(4 * n, 4 * n);
  terms.magnitudes.setFromTriplets(magnitudes.begin(), magnitudes.end());
  // An entry's terms come from the edges and point pairs of its rows' poses.
  std::vector<std::size_t> terms_of_pose(graph.pose_count, 0);
  for (const PoseGraphEdge& edge : graph.edges) {
    terms_of_pose[edge.i] += kTermsAnEdgeAddsToAnEntry;
    terms_of_pose[edge.j] += kTermsAnEdgeAddsToAnEntry;
  }
  for (const PosePointPair& pair : graph.point_pairs) {
    ++terms_of_pose[pair.i];
    ++terms_of_pose[pair.j];
  }
  terms.max_count = *std::max_element(terms_of_pose.begin(), terms_of_pose.end());
  return terms;
}

Eigen::SparseMatrix<double> poseGraphDataMatrix(const PoseGraph& graph) {
  return dataMatrixTerms(graph).values;
}

}  // namespace certreg
