#include "certificate.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "rounding.hpp"

namespace certreg {

namespace {

using Vector13ld = Eigen::Matrix<long double, 13, 1>;
using rounding::gamma;
using rounding::lowerToDouble;
using rounding::roundedUp;
using rounding::unitRoundoff;
using rounding::upperToDouble;

// Index in tau~ = [vec(R); t; 1] of entry i of r~ = [vec(R); 1].
constexpr int tauIndex(int i) { return i < 9 ? i : 12; }
constexpr int kTranslation = 9;  // t is tau~(9..11)
constexpr bool isTranslation(int tau_index) {
  return tau_index >= kTranslation && tau_index < kTranslation + 3;
}
// The margin on r~'s entries, a multiple of what the proof subtracts there: the first tried,
// its growth after a failed proof, and the tries in all.
constexpr long double kFirstMargin = 0.125L;
constexpr long double kMarginGrowth = 8.0L;
constexpr int kProofTries = 3;
// Roundings of an entry of T^T M T as decoupledForm computes it, at most.
constexpr int kProductRoundings = 18;
// Each of the form's two rank-one error terms may take this fraction of lambda_min(M_tt).
constexpr long double kTranslationShare = 8.0L;
// The permutations of {0, 1, 2}: the vertices of the doubly stochastic 3 x 3 matrices.
constexpr std::array<std::array<int, 3>, 6> kPermutations = {
    {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}}};

// Cholesky's backward error in long double on 13 x 13 matrices, relative to d_j d_k with
// d_j^2 = G_jj (Demmel 1989, Higham Thm. 10.3): theta = gamma_14 / (1 - gamma_14).
long double choleskyTheta() { return gamma<long double>(14) / (1.0L - gamma<long double>(14)); }

// T^T M T with T = I - X in the translation's rows (tau~'s translation t = t'' - X r~), which
// decouples the translation from r~: with C = M_tr - M_tt X, its blocks are M_tt, C and
// M_rr - M_rt X - X^T C (r~'s block read only below the diagonal, as the proof does). Each entry
// within 18 roundings of its magnitude, the same sums of absolute values, computed in double
// and rounded up.
void decoupledForm(const Matrix13d& M, const Eigen::Matrix<double, 3, 10>& X, Matrix13ld& product,
                   Matrix13ld& magnitude) {
  using Matrix3x10ld = Eigen::Matrix<long double, 3, 10>;
  Eigen::Matrix<double, 10, 10> M_rr;
  Eigen::Matrix<double, 3, 10> M_tr;
  for (int j = 0; j < 10; ++j) {
    for (int i = 0; i < 10; ++i) M_rr(i, j) = M(tauIndex(i), tauIndex(j));
    M_tr.col(j) = M.block<3, 1>(kTranslation, tauIndex(j));
  }
  const Eigen::Matrix3d M_tt = M.block<3, 3>(kTranslation, kTranslation);
  const Matrix3x10ld X_ld = X.cast<long double>();
  // Coefficient-wise products: Eigen's blocked kernel costs more at these sizes.
  const Matrix3x10ld C = M_tr.cast<long double>() - M_tt.cast<long double>().lazyProduct(X_ld);
  const Eigen::Matrix<long double, 10, 10> K_rr =
      M_rr.cast<long double>() - M_tr.cast<long double>().transpose().lazyProduct(X_ld) -
      X_ld.transpose().lazyProduct(C);
  const Eigen::Matrix<double, 3, 10> X_abs = X.cwiseAbs();
  const Eigen::Matrix<double, 3, 10> C_abs = M_tr.cwiseAbs() + M_tt.cwiseAbs() * X_abs;
  const Eigen::Matrix<double, 10, 10> K_rr_abs = M_rr.cwiseAbs() +
                                                 M_tr.cwiseAbs().transpose().lazyProduct(X_abs) +
                                                 X_abs.transpose().lazyProduct(C_abs);
  // Sums of at most 40 non-negative terms in double: within gamma_40 below the exact ones.
  const long double enlarge = 1.0L / (1.0L - gamma<double>(40));
  for (int j = 0; j < 10; ++j) {
    for (int i = 0; i < 10; ++i) {
      product(tauIndex(i), tauIndex(j)) = K_rr(i, j);
      magnitude(tauIndex(i), tauIndex(j)) = roundedUp(K_rr_abs(i, j) * enlarge);
    }
    for (int a = 0; a < 3; ++a) {
      product(kTranslation + a, tauIndex(j)) = product(tauIndex(j), kTranslation + a) = C(a, j);
      magnitude(kTranslation + a, tauIndex(j)) = magnitude(tauIndex(j), kTranslation + a) =
          roundedUp(C_abs(a, j) * enlarge);
    }
  }
  product.block<3, 3>(kTranslation, kTranslation) = M_tt.cast<long double>();
  magnitude.block<3, 3>(kTranslation, kTranslation) = M_tt.cwiseAbs().cast<long double>();
  // Symmetric, so that a row's sum bounds the errors of the entries the proof reads.
  magnitude = magnitude.cwiseMax(magnitude.transpose()).eval();
}

// |T|^T v for a vector of magnitudes indexed like tau~.
Vector13ld decoupledMagnitudes(const Eigen::Matrix<double, 13, 1>& v,
                               const Eigen::Matrix<double, 3, 10>& X) {
  Vector13ld result = v.cast<long double>();
  for (int j = 0; j < 10; ++j) {
    for (int a = 0; a < 3; ++a) {
      result(tauIndex(j)) += std::abs(static_cast<long double>(X(a, j))) * v(kTranslation + a);
    }
  }
  return result;
}

}  // namespace

bool provedPositiveSemidefinite(const Matrix13ld& G, const Vector13ld& shift) {
  // If Cholesky runs to completion on G', the computed factor has L L^T = G' + E with
  // |E_jk| <= theta d_j d_k, d_j^2 = G'_jj (choleskyTheta); and theta d d^T <=
  // theta (sum_k d_k) diag(d) in the PSD order.
  const long double theta = choleskyTheta();
  const long double u = unitRoundoff<long double>();
  Vector13ld diagonal_root;
  for (int j = 0; j < 13; ++j) diagonal_root(j) = std::sqrt(std::max(G(j, j), 0.0L));
  const long double root_sum = diagonal_root.sum();
  Matrix13ld L = G;
  for (int j = 0; j < 13; ++j) {
    // The subtraction's own rounding, u |G'_jj| <= u G_jj, is shifted too.
    const long double total =
        roundedUp(shift(j) + theta * root_sum * diagonal_root(j) + u * std::abs(G(j, j)));
    L(j, j) -= total;
  }
  for (int j = 0; j < 13; ++j) {
    long double pivot = L(j, j);
    for (int k = 0; k < j; ++k) pivot -= L(j, k) * L(j, k);
    if (!(pivot > 0.0L) || !std::isfinite(pivot)) return false;
    const long double root = std::sqrt(pivot);
    L(j, j) = root;
    for (int i = j + 1; i < 13; ++i) {
      long double entry = L(i, j);
      for (int k = 0; k < j; ++k) entry -= L(i, k) * L(j, k);
      L(i, j) = entry / root;
    }
  }
  return true;
}

long double provedLowerBound(const QuadraticForm& form, const MarginalForm& marginal,
                             const std::vector<SparseSymmetricMatrix>& constraints,
                             const Eigen::VectorXd& y, long double shift_estimate) {
  const long double minus_infinity = -std::numeric_limits<long double>::infinity();
  if (!marginal.translation_observable ||
      y.size() != static_cast<Eigen::Index>(constraints.size()) || y.size() == 0 ||
      !y.allFinite() || !form.M.allFinite() || !(shift_estimate >= 0.0L)) {
    return minus_infinity;
  }
  // K = T^T M T - P(y) (step 3): every entry's rounding counted, then bounded by
  // gamma_count times its magnitude (18 for the product of three matrices of T, M, T).
  Matrix13ld K, magnitude;
  decoupledForm(form.M, marginal.X, K, magnitude);
  for (std::size_t k = 0; k < constraints.size(); ++k) {
    const long double yk = y(static_cast<Eigen::Index>(k));
    for (const SparseSymmetricMatrix::Entry& e : constraints[k].entries) {
      const int r = tauIndex(e.row), c = tauIndex(e.col);
      const long double term = yk * e.value;  // exact: values are +-1 and +-1/2
      K(r, c) -= term;
      magnitude(r, c) += std::abs(term);
      if (r != c) {
        K(c, r) -= term;
        magnitude(c, r) += std::abs(term);
      }
    }
  }
  // Gershgorin: a symmetric error bounded by F entry by entry is >= -diag(row sums of F). An
  // entry takes at most 18 roundings in the product, one a constraint and one for sigma.
  const long double entry_gamma =
      gamma<long double>(static_cast<long double>(kProductRoundings + constraints.size() + 1));
  Vector13ld rounding_shift;
  for (int j = 0; j < 13; ++j) rounding_shift(j) = roundedUp(entry_gamma * magnitude.row(j).sum());
  // Step 1 in the decoupled basis: |T^T (M_exact - M) T| <= relative g g^T + c c^T with
  // g = |T|^T h, c = |T|^T b.
  const Vector13ld g = decoupledMagnitudes(form.error.h, marginal.X);
  const Vector13ld c = decoupledMagnitudes(form.error.b, marginal.X);
  const long double translation_room = marginal.M_tt_eigenvalues(0) / kTranslationShare;
  // v v^T <= (sum_k v_k^2 / d_k) diag(d) for any d > 0 in the PSD order: d = v on r~'s entries,
  // enlarged on the translation's, where M_tt has room, as far as a share of that room allows.
  auto rankOneShift = [&](const Vector13ld& v, long double relative) {
    long double rotation_sum = 0.0L, translation_sum = 0.0L, translation_max = 0.0L;
    for (int j = 0; j < 13; ++j) {
      if (isTranslation(j)) {
        translation_sum += v(j);
        translation_max = std::max(translation_max, v(j));
      } else {
        rotation_sum += v(j);
      }
    }
    const long double wanted = translation_room / (relative * rotation_sum * translation_max);
    const long double alpha = std::isfinite(wanted) ? std::max(1.0L, wanted) : 1.0L;
    const long double sum = roundedUp(rotation_sum + translation_sum / alpha);
    Vector13ld shift;
    for (int j = 0; j < 13; ++j) {
      shift(j) = roundedUp(relative * sum * v(j) * (isTranslation(j) ? alpha : 1.0L));
    }
    return shift;
  };
  const Vector13ld fixed_shift = rankOneShift(g, static_cast<long double>(form.error.relative)) +
                                 rankOneShift(c, 1.0L) + rounding_shift;
  // sigma on r~'s entries: the estimate, what the proof subtracts there (including Cholesky's
  // own allowance, step 4, estimated from K's diagonal), and a margin that grows on failure.
  const long double theta = choleskyTheta();
  Vector13ld diagonal_root;
  for (int j = 0; j < 13; ++j) {
    const long double added = isTranslation(j) ? 0.0L : shift_estimate;
    diagonal_root(j) = std::sqrt(std::max(K(j, j) + added, 0.0L));
  }
  Vector13ld needed = Vector13ld::Zero();
  for (int j = 0; j < 13; ++j) {
    if (isTranslation(j)) continue;
    needed(j) = fixed_shift(j) + entry_gamma * shift_estimate +
                theta * diagonal_root.sum() * diagonal_root(j) +
                unitRoundoff<long double>() * (std::abs(K(j, j)) + shift_estimate);
  }
  long double margin = kFirstMargin;
  for (int attempt = 0; attempt < kProofTries; ++attempt, margin *= kMarginGrowth) {
    Vector13ld sigma = Vector13ld::Zero();
    Matrix13ld K_sigma = K;
    Vector13ld shift = fixed_shift;
    for (int j = 0; j < 13; ++j) {
      if (isTranslation(j)) continue;
      sigma(j) = roundedUp(shift_estimate + (1.0L + margin) * needed(j) +
                           std::numeric_limits<long double>::min());
      K_sigma(j, j) += sigma(j);
      shift(j) += entry_gamma * sigma(j);
    }
    if (!provedPositiveSemidefinite(K_sigma, shift)) continue;
    // f(R, t) >= gamma - tau~^T diag(sigma) tau~ (step 2), and tau~^T diag(sigma) tau~ =
    // sigma_12 + sum_ab sigma_ab R_ab^2 is at most sigma_12 plus sigma's largest sum along a
    // permutation, as (R_ab^2) is doubly stochastic (Birkhoff).
    long double largest = 0.0L;
    for (const std::array<int, 3>& permutation : kPermutations) {
      long double along = 0.0L;
      for (int a = 0; a < 3; ++a) along += sigma(a + 3 * permutation[a]);
      largest = std::max(largest, along);
    }
    const long double bound =
        static_cast<long double>(y(y.size() - 1)) - roundedUp(sigma(12) + largest);
    return lowerToDouble(bound - 2.0L * unitRoundoff<long double>() * std::abs(bound));
  }
  return minus_infinity;
}

long double provedCostUpperBound(const QuadraticForm& form, const Eigen::Matrix3d& R,
                                 const Eigen::Vector3d& t) {
  using Vector3ld = Eigen::Matrix<long double, 3, 1>;
  if (!R.allFinite() || !t.allFinite() || !form.M.allFinite()) {
    return std::numeric_limits<long double>::infinity();
  }
  const long double u = unitRoundoff<long double>();
  // tau~ with t' = t + R source_centre - target_centre in long double, and a bound on the
  // rounding of t' (three products and three sums a component).
  Vector13ld tau;
  tau.head<9>() = Eigen::Map<const Eigen::Matrix<double, 9, 1>>(R.data()).cast<long double>();
  const Vector3ld rotated_centre = R.cast<long double>() * form.source_centre.cast<long double>();
  tau.segment<3>(9) =
      t.cast<long double>() + rotated_centre - form.target_centre.cast<long double>();
  tau(12) = 1.0L;
  const Vector3ld translation_error =
      gamma<long double>(6) *
      (t.cast<long double>().cwiseAbs() +
       R.cast<long double>().cwiseAbs() * form.source_centre.cast<long double>().cwiseAbs() +
       form.target_centre.cast<long double>().cwiseAbs());
  const Matrix13ld M = form.M.cast<long double>();
  const Vector13ld tau_abs = tau.cwiseAbs();
  // tau^T M_exact tau <= tau^T M tau + relative (h^T |tau|)^2 + (b^T |tau|)^2 (step 1), and the
  // evaluation's rounding, 15 operations deep, within gamma_15 |tau|^T |M| |tau|.
  const long double evaluated = tau.dot(M * tau);
  const long double h_tau = form.error.h.cast<long double>().dot(tau_abs);
  const long double b_tau = form.error.b.cast<long double>().dot(tau_abs);
  const long double rounding = gamma<long double>(15) * tau_abs.dot(M.cwiseAbs() * tau_abs);
  const long double at_tau =
      std::max(evaluated + static_cast<long double>(form.error.relative) * h_tau * h_tau +
                   b_tau * b_tau + rounding,
               0.0L);
  // The rounding of t': sqrt(tau^T M tau) is a norm (M_exact is PSD), and
  // e^T M_exact e <= (sum_a e_a sqrt(M_aa))^2 for an error e in t alone.
  long double translation_part = 0.0L;
  for (int a = 0; a < 3; ++a) {
    const int j = kTranslation + a;
    const long double diagonal = M(j, j) + static_cast<long double>(form.error.entry(j, j));
    translation_part += translation_error(a) * std::sqrt(std::max(diagonal, 0.0L));
  }
  const long double root = std::sqrt(at_tau) + translation_part;
  long double bound = roundedUp(root * root);
  bound += 2.0L * u * bound;
  return upperToDouble(bound);
}

}  // namespace certreg
