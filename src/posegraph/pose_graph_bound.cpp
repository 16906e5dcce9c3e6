#include "pose_graph_bound.hpp"

#include <Eigen/Cholesky>
#include <cmath>
#include <limits>

#include "data_matrix.hpp"
#include "rounding.hpp"

namespace certreg {

namespace {

using rounding::gamma;
using rounding::roundedUp;
using rounding::unitRoundoff;
using MatrixXld = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;
using VectorXld = Eigen::Matrix<long double, Eigen::Dynamic, 1>;

constexpr long double kFirstMargin = 0.125L;
constexpr long double kMarginGrowth = 8.0L;
constexpr int kProofTries = 4;

long double lowerToDouble(long double value) {
  double rounded = static_cast<double>(value);
  if (static_cast<long double>(rounded) > value) {
    rounded = std::nextafter(rounded, -std::numeric_limits<double>::infinity());
  }
  return rounded;
}

// `value` rounded to a double toward plus infinity.
double upToDouble(long double value) {
  double rounded = static_cast<double>(value);
  if (static_cast<long double>(rounded) < value) {
    rounded = std::nextafter(rounded, std::numeric_limits<double>::infinity());
  }
  return rounded;
}

// Whether G - diag(shift) is PSD: Cholesky in double on it less its own allowance runs to
// completion. If Cholesky completes on G', L L^T = G' + E with |E_jk| <= theta d_j d_k,
// d_j^2 = G'_jj, theta = gamma_(N+1) / (1 - gamma_(N+1)) (Demmel 1989, Higham Thm. 10.3; for
// any order of the sums, so for Eigen's blocked factorisation), and theta d d^T <=
// theta (sum_k d_k) diag(d) in the PSD order; the diagonal's subtraction adds u |G_jj|.
bool provedPositiveSemidefinite(Eigen::MatrixXd G, const VectorXld& shift) {
  const Eigen::Index N = G.rows();
  const long double g = gamma<double>(static_cast<long double>(N + 1));
  const long double theta = g / (1.0L - g);
  const long double u = unitRoundoff<double>();
  VectorXld diagonal_root(N);
  for (Eigen::Index j = 0; j < N; ++j) {
    diagonal_root(j) = std::sqrt(std::max(static_cast<long double>(G(j, j)), 0.0L));
  }
  const long double root_sum = diagonal_root.sum();
  for (Eigen::Index j = 0; j < N; ++j) {
    G(j, j) -= upToDouble(roundedUp(shift(j) + theta * root_sum * diagonal_root(j) +
                                    u * std::abs(static_cast<long double>(G(j, j)))));
  }
  const Eigen::LLT<Eigen::MatrixXd> llt(G);
  if (llt.info() != Eigen::Success) return false;
  const Eigen::VectorXd pivots = llt.matrixLLT().diagonal();
  return pivots.allFinite() && (pivots.array() > 0.0).all();
}

}  // namespace

long double provedPoseGraphBound(const PoseGraph& graph, const std::vector<Eigen::Matrix3d>& Lambda,
                                 long double shift_estimate) {
  const long double minus_infinity = -std::numeric_limits<long double>::infinity();
  const Eigen::Index n = static_cast<Eigen::Index>(graph.pose_count);
  if (static_cast<Eigen::Index>(Lambda.size()) != n || !(shift_estimate >= 0.0L)) {
    return minus_infinity;
  }
  const Eigen::MatrixXd M(dataMatrixTerms(graph, DataMatrixTerms::kValues));
  const Eigen::MatrixXd magnitudes(dataMatrixTerms(graph, DataMatrixTerms::kMagnitudes));
  const Eigen::MatrixXd counts(dataMatrixTerms(graph, DataMatrixTerms::kCounts));
  // K over the unknowns but pose 0's translation (M's index 0), and F, the bound on each
  // entry's distance from the exact one: gamma_(count + 1) of the magnitudes for M's rounding
  // (data_matrix.hpp), u' (|M| + |Lambda|) for the subtraction of Lambda.
  const Eigen::Index N = 4 * n - 1;
  Eigen::MatrixXd K(N, N);
  MatrixXld F(N, N);
  for (Eigen::Index col = 0; col < N; ++col) {
    for (Eigen::Index row = 0; row < N; ++row) {
      K(row, col) = M(row + 1, col + 1);
      F(row, col) = gamma<double>(counts(row + 1, col + 1) + 1.0) * magnitudes(row + 1, col + 1);
    }
  }
  const long double u = unitRoundoff<double>();
  long double trace = 0.0L, trace_magnitude = 0.0L;
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Matrix3d& block = Lambda[static_cast<std::size_t>(i)];
    if (!block.allFinite()) return minus_infinity;
    const Eigen::Index first = n - 1 + 3 * i;
    for (Eigen::Index a = 0; a < 3; ++a) {
      for (Eigen::Index b = 0; b < 3; ++b) {
        K(first + a, first + b) -= block(a, b);
        F(first + a, first + b) +=
            u * (std::abs(M(first + a + 1, first + b + 1)) + std::abs(block(a, b)));
      }
      trace += block(a, a);
      trace_magnitude += std::abs(block(a, a));
    }
  }
  if (!K.allFinite()) return minus_infinity;
  // A symmetric error bounded by F entry by entry is >= -diag(row sums of F) (Gershgorin).
  VectorXld shift(N);
  for (Eigen::Index j = 0; j < N; ++j) shift(j) = roundedUp(F.row(j).sum());
  // sigma: the estimate and, a margin on, what the proof subtracts on the rotations' diagonal.
  const long double g = gamma<double>(static_cast<long double>(N + 1));
  long double root_sum = 0.0L, largest_needed = 0.0L;
  for (Eigen::Index j = 0; j < N; ++j) {
    root_sum += std::sqrt(std::max(static_cast<long double>(K(j, j)), 0.0L));
  }
  for (Eigen::Index j = n - 1; j < N; ++j) {
    const long double diagonal = K(j, j);
    const long double root = std::sqrt(std::max(diagonal + shift_estimate, 0.0L));
    largest_needed =
        std::max(largest_needed, shift(j) + 2.0L * g * root_sum * root + u * std::abs(diagonal));
  }
  long double margin = kFirstMargin;
  for (int attempt = 0; attempt < kProofTries; ++attempt, margin *= kMarginGrowth) {
    const long double sigma = roundedUp((1.0L + margin) * (shift_estimate + largest_needed) +
                                        std::numeric_limits<long double>::min());
    const double sigma_up = upToDouble(sigma);
    Eigen::MatrixXd G = K;
    VectorXld allowance = shift;
    for (Eigen::Index j = n - 1; j < N; ++j) {
      // The addition's rounding.
      allowance(j) += roundedUp(u * (std::abs(static_cast<long double>(G(j, j))) + sigma_up));
      G(j, j) += sigma_up;
    }
    if (!provedPositiveSemidefinite(G, allowance)) continue;
    // cost(R, t) >= tr(Lambda) - sigma sum_j |X col j|^2 over the rotations' 3n columns, each
    // a column of a rotation, of norm 1; the sums' roundings within gamma_(3n + 2) of their
    // magnitudes.
    const long double total_shift = 3.0L * static_cast<long double>(n) * sigma_up;
    const long double rounding =
        roundedUp(gamma<long double>(3.0L * static_cast<long double>(n) + 2.0L) *
                  (trace_magnitude + total_shift));
    const long double bound = trace - roundedUp(total_shift) - rounding;
    return lowerToDouble(bound - 2.0L * u * std::abs(bound));
  }
  return minus_infinity;
}

long double provedPoseGraphCost(const PoseGraph& graph, const std::vector<Pose>& poses) {
  using Matrix3ld = Eigen::Matrix<long double, 3, 3>;
  using Matrix34ld = Eigen::Matrix<long double, 3, 4>;
  using Matrix4ld = Eigen::Matrix<long double, 4, 4>;
  // D_exact within e = gamma_5 |terms| of the computed D (three products and three sums an
  // entry); tr(D Omega D^T) computed within gamma_8 tr(|D| |Omega| |D|^T); so an edge's exact
  // cost is at most its computed one plus that, plus 2 tr(e |Omega| |D|^T) + tr(e |Omega| e^T).
  // The edges' sum of these non-negative bounds within gamma_edges.
  const long double entry_gamma = gamma<long double>(5.0L);
  const long double form_gamma = gamma<long double>(8.0L);
  long double total = 0.0L;
  for (const PoseGraphEdge& edge : graph.edges) {
    const Matrix3ld R_i = poses[edge.i].R.cast<long double>();
    const Matrix3ld R_ij = edge.R_ij.cast<long double>();
    const Eigen::Matrix<long double, 3, 1> t_ij = edge.t_ij.cast<long double>();
    Matrix34ld D, terms;
    D.leftCols<3>() = poses[edge.j].R.cast<long double>() - R_i * R_ij;
    D.col(3) =
        poses[edge.j].t.cast<long double>() - poses[edge.i].t.cast<long double>() - R_i * t_ij;
    terms.leftCols<3>() =
        poses[edge.j].R.cast<long double>().cwiseAbs() + R_i.cwiseAbs() * R_ij.cwiseAbs();
    terms.col(3) = poses[edge.j].t.cast<long double>().cwiseAbs() +
                   poses[edge.i].t.cast<long double>().cwiseAbs() +
                   R_i.cwiseAbs() * t_ij.cwiseAbs();
    const Matrix34ld e = entry_gamma * terms;
    const Matrix4ld omega = edge.omega().cast<long double>();
    const Matrix4ld omega_abs = omega.cwiseAbs();
    const Matrix34ld D_abs = D.cwiseAbs();
    const long double cost = (D * omega * D.transpose()).trace();
    total += std::max(cost, 0.0L) + form_gamma * (D_abs * omega_abs * D_abs.transpose()).trace() +
             2.0L * (e * omega_abs * D_abs.transpose()).trace() +
             (e * omega_abs * e.transpose()).trace();
  }
  const long double sum_gamma = gamma<long double>(static_cast<long double>(graph.edges.size()));
  return roundedUp(total * (1.0L + sum_gamma));
}

}  // namespace certreg
