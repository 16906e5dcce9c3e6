#include "pose_graph_bound.hpp"

#include <Eigen/OrderingMethods>
#include <Eigen/SparseCholesky>
#include <cmath>
#include <cstdlib>
#include <limits>

#include "rounding.hpp"
#include "sparse_cholesky.hpp"

namespace certreg {

namespace {

using rounding::gamma;
using rounding::lowerToDouble;
using rounding::roundedUp;
using rounding::unitRoundoff;
using Sparse = Eigen::SparseMatrix<double>;
using SparseLd = Eigen::SparseMatrix<long double>;
using LongDoubleCholesky =
    Eigen::SimplicialLLT<SparseLd, Eigen::Lower, Eigen::NaturalOrdering<int>>;
using VectorXld = Eigen::Matrix<long double, Eigen::Dynamic, 1>;

// sigma = (1 + margin) (estimate + allowances); a factorisation that fails doubles the margin.
constexpr long double kFirstMargin = 0.125L;
constexpr long double kMarginGrowth = 2.0L;
constexpr int kProofTries = 8;
// The long double factor's error bound estimated from the double factor of nearly the same
// matrix (the same order, |L| within rounding), with this much to spare.
constexpr long double kEstimateSpare = 1.25L;
constexpr int kDoubleProofTries = 2;
// Gershgorin's weight of the translations' rows against the rotations' (choleskyErrorRowSums):
// moves the factorisation's error bound from the translations' rows, where the Schur complement
// amplifies it, to the rotations'. Measured on the g2o benchmarks: 16 certifies parking-garage
// within 6.8e-7, 1 leaves 3.0e-6.
constexpr long double kTranslationWeight = 16.0L;

// K = M - diag(0, Lambda) in long double over the unknowns but pose 0's translation (M's index
// 0), and shift_j >= sum_k |K_exact - K|_jk: K_exact - K >= -diag(shift) (Gershgorin), the
// entries' distances bounded by gamma_(max_count + 2) of the magnitudes for M's rounding
// (data_matrix.hpp) and u (|M| + |Lambda|) for the subtraction of Lambda.
struct ShiftedData {
  SparseLd K;
  VectorXld shift;
  long double trace = 0.0L;  // tr(Lambda)
  long double trace_magnitude = 0.0L;
  bool valid = false;
};

ShiftedData shiftedData(const DataMatrixTerms& M, const std::vector<Eigen::Matrix3d>& Lambda,
                        Eigen::Index n) {
  ShiftedData data;
  const Eigen::Index N = 4 * n - 1;
  const long double u = unitRoundoff<long double>();
  data.K = M.precise.block(1, 1, N, N);
  const SparseLd magnitudes = M.magnitudes.block(1, 1, N, N);
  const long double data_gamma = gamma<long double>(static_cast<long double>(M.max_count) + 2);
  data.shift = VectorXld::Zero(N);
  for (Eigen::Index col = 0; col < N; ++col) {
    for (SparseLd::InnerIterator it(magnitudes, col); it; ++it) {
      data.shift(it.row()) += data_gamma * it.value();
    }
  }
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Matrix3d& block = Lambda[static_cast<std::size_t>(i)];
    if (!block.allFinite()) return data;
    const Eigen::Index first = n - 1 + 3 * i;
    for (Eigen::Index a = 0; a < 3; ++a) {
      for (Eigen::Index b = 0; b < 3; ++b) {
        long double& entry = data.K.coeffRef(first + a, first + b);
        data.shift(first + a) += u * (std::abs(entry) + std::abs(block(a, b)));
        entry -= block(a, b);
      }
      data.trace += block(a, a);
      data.trace_magnitude += std::abs(block(a, a));
    }
  }
  for (Eigen::Index j = 0; j < N; ++j) data.shift(j) = roundedUp(data.shift(j));
  for (Eigen::Index col = 0; col < N; ++col) {
    for (SparseLd::InnerIterator it(data.K, col); it; ++it) {
      if (!std::isfinite(it.value())) return data;
    }
  }
  data.valid = true;
  return data;
}

// cost(R, t) >= tr(Lambda) - sigma sum_j |X col j|^2 over the rotations' 3n columns, each a
// column of a rotation, of norm 1, once K + diag(0, sigma I) is proved PSD; the sums' roundings
// within gamma_(3n + 2) of their magnitudes.
long double boundOf(const ShiftedData& data, Eigen::Index n, long double sigma) {
  const long double u = unitRoundoff<double>();
  const long double total_shift = 3.0L * static_cast<long double>(n) * sigma;
  const long double rounding =
      roundedUp(gamma<long double>(3.0L * static_cast<long double>(n) + 2.0L) *
                (data.trace_magnitude + total_shift));
  const long double bound = data.trace - roundedUp(total_shift) - rounding;
  return lowerToDouble(bound - 2.0L * u * std::abs(bound));
}

// gamma_(c + 1) (|L| |L|^T w)_j / w_j in Arithmetic's rounding (a double factor bounded in long
// double's is an estimate for a long double factor of the same matrix), c the longest row of L, j
// in the unpermuted rows (row_of(j) its row in L): with P G P^T = L L^T - E, |E| <= gamma_(c + 1)
// |L| |L|^T (Demmel 1989, Higham Thm. 10.3: each entry an inner product of at most c terms), so
// E <= diag of these weighted row sums (Gershgorin's, with weights w > 0).
template <typename Arithmetic, typename Scalar>
VectorXld choleskyErrorRowSums(const Eigen::SparseMatrix<Scalar>& L, const Eigen::VectorXi& row_of,
                               const VectorXld& weights) {
  const Eigen::Index N = L.rows();
  VectorXld row_weights(N);
  for (Eigen::Index j = 0; j < N; ++j) row_weights(row_of(j)) = weights(j);
  Eigen::VectorXi row_counts = Eigen::VectorXi::Zero(N);
  VectorXld column_sums = VectorXld::Zero(N);
  for (Eigen::Index col = 0; col < N; ++col) {
    for (typename Eigen::SparseMatrix<Scalar>::InnerIterator it(L, col); it; ++it) {
      ++row_counts(it.row());
      column_sums(col) += std::abs(static_cast<long double>(it.value())) * row_weights(it.row());
    }
  }
  VectorXld rows = VectorXld::Zero(N);
  for (Eigen::Index col = 0; col < N; ++col) {
    for (typename Eigen::SparseMatrix<Scalar>::InnerIterator it(L, col); it; ++it) {
      rows(it.row()) += std::abs(static_cast<long double>(it.value())) * column_sums(col);
    }
  }
  const long double g = gamma<Arithmetic>(static_cast<long double>(row_counts.maxCoeff()) + 1);
  // Each sum has at most N terms, each term at most two roundings, and the division one.
  const long double growth = 1.0L + gamma<long double>(static_cast<long double>(N) + 3);
  VectorXld bound(N);
  for (Eigen::Index j = 0; j < N; ++j) {
    bound(j) = roundedUp(g * rows(row_of(j)) * growth / weights(j));
  }
  return bound;
}

// G = K + diag(0, sigma I) - diag(a), a_j = shift_j + c_j + the roundings, in long double.
SparseLd shiftedMatrix(const ShiftedData& data, Eigen::Index n, long double sigma,
                       const VectorXld& cholesky_allowance) {
  const long double u = unitRoundoff<long double>();
  SparseLd G = data.K;
  for (Eigen::Index j = 0; j < G.rows(); ++j) {
    long double& diagonal = G.coeffRef(j, j);
    if (j >= n - 1) diagonal += sigma;
    // G_jj's own rounding and that of subtracting a_j, within u |G_jj| + u |G_jj - a_j|.
    diagonal -= roundedUp((data.shift(j) + cholesky_allowance(j) + 2.0L * u * std::abs(diagonal)) *
                          (1.0L + 4.0L * u));
  }
  return G;
}

// (|G - double(G)| w)_j / w_j, the rounding of G to double (exact differences in long double).
VectorXld conversionErrorRowSums(const SparseLd& G, const VectorXld& weights) {
  VectorXld rows = VectorXld::Zero(G.rows());
  for (Eigen::Index col = 0; col < G.outerSize(); ++col) {
    for (SparseLd::InnerIterator it(G, col); it; ++it) {
      const long double error = std::abs(it.value() - static_cast<double>(it.value()));
      rows(it.row()) += error * weights(col);
      if (it.row() != col) rows(col) += error * weights(it.row());  // the upper triangle's
    }
  }
  const long double growth = 1.0L + gamma<long double>(static_cast<long double>(G.rows()) + 3);
  for (Eigen::Index j = 0; j < G.rows(); ++j) rows(j) = roundedUp(rows(j) * growth / weights(j));
  return rows;
}

// G's proof: the lower triangle of G (long double, G's own allowance for its factor within c
// subtracted) factored in double by CHOLMOD, or in long double by Eigen in CHOLMOD's order (the
// factorisation's error on the translations' rows is amplified by the Schur complement, by
// about the squared distances of the poses from pose 0: double's is too coarse for a tight
// bound on some graphs). Proved once the bound on the factor's error, and for double the
// rounding of G to double, is within c; c starts from the bound of a first double factor and
// each try that falls short allows twice what its factor needed. Double first, two tries.
long double provedBound(const ShiftedData& data, Eigen::Index n, long double shift_estimate) {
  const Eigen::Index N = data.K.rows();
  const long double u = unitRoundoff<long double>();
  VectorXld weights = VectorXld::Ones(N);
  weights.head(n - 1).setConstant(kTranslationWeight);
  VectorXld cholesky_allowance = VectorXld::Zero(N);
  auto sigmaFor = [&](long double margin) {
    long double largest_needed = 0.0L;
    for (Eigen::Index j = n - 1; j < N; ++j) {
      largest_needed =
          std::max(largest_needed, data.shift(j) + cholesky_allowance(j) +
                                       4.0L * u * (std::abs(data.K.coeff(j, j)) + shift_estimate));
    }
    return roundedUp((1.0L + margin) * (shift_estimate + largest_needed)) +
           std::numeric_limits<long double>::min();
  };
  long double margin = kFirstMargin;
  SparseCholesky ordering;  // CHOLMOD: the double factors and the fill-reducing order
  Eigen::VectorXi row_of;   // G's row j is row row_of(j) of L
  VectorXld long_double_estimate = VectorXld::Zero(N);
  for (int attempt = 0; attempt < kDoubleProofTries; ++attempt) {
    const long double sigma = sigmaFor(margin);
    const SparseLd G = shiftedMatrix(data, n, sigma, cholesky_allowance);
    const bool factored = ordering.factorize(G.cast<double>());
    const Eigen::VectorXi permutation = ordering.permutation();
    if (permutation.size() != N) return -std::numeric_limits<long double>::infinity();
    row_of.resize(N);
    for (Eigen::Index k = 0; k < N; ++k) row_of(permutation(k)) = static_cast<int>(k);
    if (!factored) break;
    const SparseCholesky::Factor factor = ordering.factor();
    const VectorXld needed = choleskyErrorRowSums<double>(factor.L, row_of, weights) +
                             conversionErrorRowSums(G, weights);
    if ((needed.array() <= cholesky_allowance.array()).all()) return boundOf(data, n, sigma);
    if (attempt == 0) {
      long_double_estimate =
          kEstimateSpare * choleskyErrorRowSums<long double>(factor.L, row_of, weights);
    }
    cholesky_allowance = cholesky_allowance.cwiseMax(2.0L * needed);
  }
  cholesky_allowance = long_double_estimate;
  Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> order(N);
  order.indices() = row_of;
  LongDoubleCholesky cholesky;
  for (int attempt = 0; attempt < kProofTries; ++attempt) {
    const long double sigma = sigmaFor(margin);
    const SparseLd G = shiftedMatrix(data, n, sigma, cholesky_allowance);
    SparseLd permuted(N, N);
    permuted.selfadjointView<Eigen::Lower>() = G.selfadjointView<Eigen::Lower>().twistedBy(order);
    if (attempt == 0) cholesky.analyzePattern(permuted);
    cholesky.factorize(permuted);
    if (cholesky.info() != Eigen::Success) {
      margin *= kMarginGrowth;
      continue;
    }
    const VectorXld needed =
        choleskyErrorRowSums<long double>(SparseLd(cholesky.matrixL()), row_of, weights);
    if ((needed.array() <= cholesky_allowance.array()).all()) return boundOf(data, n, sigma);
    cholesky_allowance = cholesky_allowance.cwiseMax(2.0L * needed);
  }
  return -std::numeric_limits<long double>::infinity();
}

}  // namespace

long double provedPoseGraphBound(const DataMatrixTerms& M,
                                 const std::vector<Eigen::Matrix3d>& Lambda,
                                 long double shift_estimate) {
  const long double minus_infinity = -std::numeric_limits<long double>::infinity();
  const Eigen::Index n = M.values.rows() / 4;
  if (static_cast<Eigen::Index>(Lambda.size()) != n || !(shift_estimate >= 0.0L)) {
    return minus_infinity;
  }
  const ShiftedData data = shiftedData(M, Lambda, n);
  if (!data.valid) return minus_infinity;
  return provedBound(data, n, shift_estimate);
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
  // A point pair's residual r = (R_i p_i + t_i) - (R_j p_j + t_j) within e = gamma_8 of its
  // terms' magnitudes (six products and seven sums an entry); its exact cost at most
  // w (|r| + e)^2, computed within gamma_4 (squares, sums, the weight).
  const long double residual_gamma = gamma<long double>(8.0L);
  const long double square_gamma = gamma<long double>(4.0L);
  for (const PosePointPair& pair : graph.point_pairs) {
    const Pose& a = poses[pair.i];
    const Pose& b = poses[pair.j];
    const Eigen::Matrix<long double, 3, 1> p_i = pair.point_i.cast<long double>();
    const Eigen::Matrix<long double, 3, 1> p_j = pair.point_j.cast<long double>();
    const Matrix3ld R_i = a.R.cast<long double>(), R_j = b.R.cast<long double>();
    const Eigen::Matrix<long double, 3, 1> r =
        (R_i * p_i + a.t.cast<long double>()) - (R_j * p_j + b.t.cast<long double>());
    const Eigen::Matrix<long double, 3, 1> magnitude =
        R_i.cwiseAbs() * p_i.cwiseAbs() + a.t.cast<long double>().cwiseAbs() +
        R_j.cwiseAbs() * p_j.cwiseAbs() + b.t.cast<long double>().cwiseAbs();
    const Eigen::Matrix<long double, 3, 1> bound = r.cwiseAbs() + residual_gamma * magnitude;
    total += static_cast<long double>(pair.weight) * bound.squaredNorm() * (1.0L + square_gamma);
  }
  const long double sum_gamma =
      gamma<long double>(static_cast<long double>(graph.edges.size() + graph.point_pairs.size()));
  return roundedUp(total * (1.0L + sum_gamma));
}

}  // namespace certreg
