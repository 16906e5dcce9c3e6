#pragma once

// The rank-one polish (SdpSettings::rank_one_polish): Newton's method on
// F(v, y) = (A(v v^T) - b, Z(y) v), Z(y) = C - A^T y, from v v^T ~ X_0 and y_0. Its Jacobian
// [[2 W^T, 0], [Z, -W]], W = [A_1 v ... A_m v], is singular at a solution: W^T has a kernel T
// (directions along which A(v v^T) stays b to first order) and W one (the multipliers that leave
// Z v alone). The step is the least-norm one on those splits:
//   dv_N = -1/2 G^+ W F_p, G = W W^T: the part in range(W) that solves A(v v^T) = b;
//   dv_T = -U (U^T Z U)^-1 U^T Z (v + dv_N), U a basis of T: Z (v + dv) = 0 along T;
//   dy = W^T G^+ Z (v + dv): the least-norm change of y that zeroes the rest of Z v.
// It converges quadratically when v v^T is the solution and Z's other eigenvalues are positive
// (strict complementarity), and keeps y near where it started.

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <vector>

#include "sdp/constraint_tables.hpp"
#include "sdp/problem_data.hpp"
#include "sdp/schur_complement.hpp"
#include "sdp/small_dense.hpp"
#include "sdp_kernels.hpp"

namespace certreg::sdp {

template <int N>
class RankOnePolish {
 public:
  using Matrix = SquareMatrix<N>;

  // kPolished: it reached the tolerances with Z + tau I PSD, and X(), S(), y() hold its point
  // (from there it goes on while the merit exceeds polish_tolerance and still falls, and they
  // hold the last point that passed). kNotPositive: it met the tolerances with Z + tau I not PSD.
  // kStopped: it stopped short (a step gains less than half of the merit, max_polish_steps, a
  // factorisation fails).
  enum class Outcome { kPolished, kNotPositive, kStopped };

  void resize(int n, int m) {
    n_ = n;
    m_ = m;
    for (Matrix* M : {&Z_, &residual_, &L_, &hessian_, &U_, &factor_, &X_, &S_}) M->resize(n, n);
    for (Vector<N>* v : {&v_, &Zv_, &dv_, &trial_, &work_, &coefficients_}) v->resize(n);
    for (Eigen::VectorXd* v : {&y_, &F_, &y_work_, &accepted_y_}) v->resize(m);
    W_.resize(n, m);
    scaled_Wt_.resize(m, n);
    pivots_.resize(static_cast<std::size_t>(n));
    is_pivot_.resize(static_cast<std::size_t>(n));
  }

  // From X_0 = start_X, y_0 = start_y. iterate_y is the interior-point iterate's y, whose dual
  // matrix is positive definite (projectMultipliers); `schur` holds this iteration's factored
  // Schur complement. `steps` counts the Newton steps.
  Outcome run(const Matrix& start_X, const Eigen::VectorXd& start_y,
              const Eigen::VectorXd& iterate_y, const ProblemData<N>& data,
              const ConstraintTables<N>& tables, const SchurComplement<N>& schur, int& steps) {
    const SdpSettings& settings = data.settings;
    // v: X_0's leading eigenvector by power iteration from its largest column; the rest of its
    // trace must be small beside that eigenvalue.
    Eigen::Index largest = 0;
    const double trace = start_X.diagonal().maxCoeff(&largest) > 0.0 ? start_X.trace() : 0.0;
    if (!(trace > 0.0)) return Outcome::kStopped;
    v_ = start_X.col(largest).normalized();
    for (int i = 0; i < kPowerIterations; ++i) {
      work_.noalias() = start_X.lazyProduct(v_);
      v_ = work_.normalized();
    }
    work_.noalias() = start_X.lazyProduct(v_);
    const double leading = v_.dot(work_);
    if (!(trace - leading <= kRankOneTail * leading)) return Outcome::kStopped;
    v_ *= std::sqrt(leading);
    y_ = start_y;
    const double tau = settings.feasibility_tolerance * (1.0 + data.norm_C) / (2.0 * std::sqrt(n_));
    double previous_merit = std::numeric_limits<double>::infinity();
    bool not_positive = false;  // the tolerances met with Z + tau I not PSD
    bool accepted = false;      // X_, S_ and accepted_y_ hold a point that met the tolerances
    projected_ = false;
    for (int step = 0;; ++step) {
      tables.formDual(data.C, y_, Z_);
      Zv_.noalias() = Z_.lazyProduct(v_);
      formConstraintGradients(tables, data.b);
      work_.noalias() = data.C.lazyProduct(v_);
      const double primal_objective = v_.dot(work_);
      const double dual_objective = data.b.dot(y_);
      const double primal_infeasibility = F_.norm() / (1.0 + data.norm_b);
      const double relative_gap = relativeGap(primal_objective, dual_objective);
      if (!std::isfinite(primal_objective) || !std::isfinite(dual_objective)) {
        return Outcome::kStopped;
      }
      if (primal_infeasibility <= settings.feasibility_tolerance &&
          relative_gap <= settings.gap_tolerance) {
        residual_ = Z_;
        residual_.diagonal().array() += tau;
        bool positive = factorCholesky<N>(residual_, factor_, data.use_avx2);
        // The projection starts from the last accepted point's y, the iterate's before any.
        const Eigen::VectorXd& origin = accepted ? accepted_y_ : iterate_y;
        if (!positive && projectMultipliers(origin, primal_objective, tau, data, tables, schur)) {
          positive = true;
          projected_ = true;
        }
        if (positive) {
          X_.noalias() = v_ * v_.transpose();
          S_ = residual_;
          accepted_y_ = y_;
          accepted = true;
        } else {
          not_positive = true;
        }
      }
      const double complementarity = Zv_.norm() * v_.norm() / (1.0 + data.norm_C);
      const double merit = std::max({primal_infeasibility, relative_gap, complementarity});
      if (accepted && merit <= settings.polish_tolerance) return Outcome::kPolished;
      // Each step must halve the merit until the tolerances are met, and lower it from there on
      // (going on to polish_tolerance, a step can gain little in Z v before the next converges).
      const bool progress =
          accepted ? merit < previous_merit : merit <= kRequiredGain * previous_merit;
      if (!progress || step >= settings.max_polish_steps) {
        if (accepted) return Outcome::kPolished;
        return not_positive ? Outcome::kNotPositive : Outcome::kStopped;
      }
      previous_merit = merit;
      ++steps;
      if (!newtonStep(data.use_avx2)) return accepted ? Outcome::kPolished : Outcome::kStopped;
    }
  }

  const Matrix& X() const { return X_; }  // v v^T of the point taken
  const Matrix& S() const { return S_; }  // C - A^T y + tau I there
  const Eigen::VectorXd& y() const { return accepted_y_; }
  bool projected() const { return projected_; }  // the point taken has projected multipliers

 private:
  static constexpr int kPowerIterations = 3;      // X_0's leading eigenvector, enough for a start
  static constexpr double kRankOneTail = 0.3;     // trace - lambda_1 <= 0.3 lambda_1
  static constexpr double kRankThreshold = 1e-4;  // rank: diagonal above 1e-4 of its largest
  static constexpr double kRequiredGain = 0.5;    // each step at least halves the merit

  // The multipliers of a rank-one point v v^T are not unique when W has a kernel (redundant
  // constraints, as in the strengthened relaxation): every y with W y = C v has
  // (C - A^T y) v = 0 and, v v^T feasible, about the same dual objective. Newton's least-norm
  // steps can end at one whose C - A^T y is indefinite beside others that are PSD. This takes
  // `origin`, a y whose dual matrix is positive definite, to that set along the metric of this
  // iteration's Schur complement H (the barrier's local norm, which keeps S nearest the
  // interior; the polish runs after H's factorisation):
  //   y' = y + H^-1 W^T (W H^-1 W^T)^+ (C - A^T y) v,
  // and is true, with y_ = y' and residual_ = C - A^T y' + tau I, when y' meets the gap tolerance
  // and C - A^T y' + tau I is PSD by a Cholesky factorisation; otherwise false, leaving y_ alone.
  bool projectMultipliers(const Eigen::VectorXd& origin, double primal_objective, double tau,
                          const ProblemData<N>& data, const ConstraintTables<N>& tables,
                          const SchurComplement<N>& schur) {
    // With H = L L^T: K = L^-1 W^T, W H^-1 W^T = K^T K and H^-1 W^T x = L^-T (K x).
    const Eigen::MatrixXd& schur_factor = schur.factorMatrix();
    scaled_Wt_ = W_.transpose();
    schur_factor.triangularView<Eigen::Lower>().solveInPlace(scaled_Wt_);
    residual_.noalias() = scaled_Wt_.transpose() * scaled_Wt_;
    const int rank = factorPivoted(residual_);
    if (rank == 0) return false;
    tables.formDual(data.C, origin, residual_);
    work_.noalias() = residual_.lazyProduct(v_);
    solveOnPivots(rank, work_);
    y_work_.noalias() = scaled_Wt_ * work_;
    schur_factor.transpose().triangularView<Eigen::Upper>().solveInPlace(y_work_);
    y_work_ += origin;
    if (relativeGap(primal_objective, data.b.dot(y_work_)) > data.settings.gap_tolerance) {
      return false;
    }
    tables.formDual(data.C, y_work_, residual_);
    residual_.diagonal().array() += tau;
    if (!factorCholesky<N>(residual_, factor_, data.use_avx2)) return false;
    y_ = y_work_;
    return true;
  }

  // Pivoted Cholesky factorisation of a PSD M ~ L L^T, in place (M is overwritten): columns
  // while M's remaining diagonal exceeds kRankThreshold of its largest. L's rows at the pivots P
  // form a lower triangular L_P with M(P, P) = L_P L_P^T. Returns the rank, the number of
  // pivots (L_, pivots_).
  int factorPivoted(Matrix& M) {
    const double floor = kRankThreshold * M.diagonal().maxCoeff();
    int rank = 0;
    for (; rank < n_; ++rank) {
      Eigen::Index pivot = 0;
      const double largest = M.diagonal().maxCoeff(&pivot);
      if (!(largest > floor)) break;
      L_.col(rank) = M.col(pivot) / std::sqrt(largest);
      M.noalias() -= L_.col(rank) * L_.col(rank).transpose();
      M.row(pivot).setZero();
      M.col(pivot).setZero();
      pivots_[static_cast<std::size_t>(rank)] = static_cast<int>(pivot);
    }
    return rank;
  }

  double pivotedFactor(int k, int j) const {  // L_P(k, j)
    return L_(pivots_[static_cast<std::size_t>(k)], j);
  }

  // g = x, for the factor of factorPivoted: where only M's range matters (x solves M x = g up to
  // ker M), the solution that is zero off P, x_P = L_P^-T L_P^-1 g_P.
  void solveOnPivots(int rank, Vector<N>& g) {
    for (int k = 0; k < rank; ++k) {  // L_P z = g_P
      double sum = g(pivots_[static_cast<std::size_t>(k)]);
      for (int j = 0; j < k; ++j) sum -= pivotedFactor(k, j) * coefficients_(j);
      coefficients_(k) = sum / pivotedFactor(k, k);
    }
    for (int k = rank - 1; k >= 0; --k) {  // L_P^T x_P = z
      double sum = coefficients_(k);
      for (int j = k + 1; j < rank; ++j) sum -= pivotedFactor(j, k) * coefficients_(j);
      coefficients_(k) = sum / pivotedFactor(k, k);
    }
    g.setZero();
    for (int k = 0; k < rank; ++k) g(pivots_[static_cast<std::size_t>(k)]) = coefficients_(k);
  }

  // G = W W^T = sum_k (A_k v) (A_k v)^T into residual_. At the fixed size a column of G at a
  // time, summed in registers (a multiple of a column of W per k), as in multiply.
  void formGram(bool use_avx2) {
    if constexpr (N == Eigen::Dynamic) {
      static_cast<void>(use_avx2);
      residual_.noalias() = W_.lazyProduct(W_.transpose());
    } else {
#if CERTREG_HAVE_AVX2_KERNELS
      if (use_avx2) {
        sdp_kernels::gramAvx2(W_.data(), m_, residual_.data());
        return;
      }
#endif
      for (int j = 0; j < N; ++j) {
        Vector<N> sum = W_.col(0) * W_(j, 0);
        for (int k = 1; k < m_; ++k) sum += W_.col(k) * W_(j, k);
        residual_.col(j) = sum;
      }
    }
  }

  // W = [A_1 v ... A_m v] and F_k = v^T A_k v - b_k at v_.
  void formConstraintGradients(const ConstraintTables<N>& tables, const Eigen::VectorXd& b) {
    W_.setZero();
    const bool padded =
        tables.withPaddedCount([&](auto count) { addConstraintGradients<count>(tables); });
    for (int k = 0; k < m_; ++k) {
      if (!padded) {
        for (const Term& e : tables.full(k)) W_(e.row, k) += e.value * v_(e.col);
      }
      F_(k) = W_.col(k).dot(v_) - b(k);  // v^T A_k v - b_k
    }
  }

  // W's columns over kCount padded terms each, in the order of the terms: a padding term adds
  // 0 * v_0 to W(0, k), which leaves it unchanged for a finite v (a sum from 0.0 is never -0).
  template <int kCount>
  void addConstraintGradients(const ConstraintTables<N>& tables) {
    const auto& padded = tables.padded();
    for (int k = 0; k < m_; ++k) {
      const std::size_t first = static_cast<std::size_t>(k) * kCount;
      double* gradient = W_.col(k).data();
      for (std::size_t q = first; q < first + kCount; ++q) {
        gradient[padded.rows[q]] += padded.values[q] * v_(padded.cols[q]);
      }
    }
  }

  // One step of the Newton iteration at (v_, y_), with Z_, W_ and F_ formed there. G's pivoted
  // Cholesky factorisation (factorPivoted) gives its rank and, where only W^T x matters (x
  // solves G x = g up to ker G = ker W^T = T), x zero off the pivots P (solveOnPivots). That
  // leaves dv_N with a part in T, which the T equation then fixes, so dv is the least-norm
  // split's step; and dy = W^T x is the least-norm one. False when U^T Z U is not numerically
  // positive definite.
  bool newtonStep(bool use_avx2) {
    formGram(use_avx2);  // G = W W^T into residual_
    const int rank = factorPivoted(residual_);
    if (rank == 0) return false;
    dv_.setZero();  // W F, and below W^T x, a column at a time at the fixed size
    for (int k = 0; k < m_; ++k) dv_ += F_(k) * W_.col(k);
    solveOnPivots(rank, dv_);
    dv_ *= -0.5;
    const int tangent = n_ - rank;
    if (tangent > 0 && !correctAlongTangent(rank, tangent)) return false;
    v_ += dv_;
    work_.noalias() = Z_.lazyProduct(v_);
    solveOnPivots(rank, work_);
    for (int k = 0; k < m_; ++k) y_(k) += W_.col(k).dot(work_);
    return true;
  }

  // dv_T: Z (v + dv) = 0 along T = ker(L^T), whose basis U has, for each index q off P,
  // u_q = 1 at q, 0 at the other indices off P, and on P the solution of L_P^T u_P = -L(q, :)^T.
  // False when U^T Z U is not numerically positive definite.
  bool correctAlongTangent(int rank, int tangent) {
    std::fill(is_pivot_.begin(), is_pivot_.end(), 0);
    for (int k = 0; k < rank; ++k) is_pivot_[static_cast<std::size_t>(pivots_[k])] = 1;
    int next = 0;
    for (int q = 0; q < n_; ++q) {
      if (is_pivot_[static_cast<std::size_t>(q)] != 0) continue;
      auto u = U_.col(next++);
      u.setZero();
      u(q) = 1.0;
      for (int k = rank - 1; k >= 0; --k) {
        double sum = -L_(q, k);
        for (int j = k + 1; j < rank; ++j) {
          sum -= pivotedFactor(j, k) * u(pivots_[static_cast<std::size_t>(j)]);
        }
        u(pivots_[static_cast<std::size_t>(k)]) = sum / pivotedFactor(k, k);
      }
    }
    const auto U = U_.leftCols(tangent);
    L_.rightCols(tangent).noalias() = Z_.lazyProduct(U);  // L's columns past its rank
    Eigen::Ref<Eigen::MatrixXd> hessian_block = hessian_.topLeftCorner(tangent, tangent);
    hessian_block.noalias() = U.transpose().lazyProduct(L_.rightCols(tangent));
    const Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>> hessian(hessian_block);  // in place
    if (hessian.info() != Eigen::Success) return false;
    trial_ = v_ + dv_;
    work_.noalias() = Z_.lazyProduct(trial_);
    auto coefficients = coefficients_.head(tangent);
    coefficients.noalias() = U.transpose() * work_;
    hessian.solveInPlace(coefficients);
    dv_.noalias() -= U * coefficients;
    return true;
  }

  int n_ = 0;
  int m_ = 0;
  Matrix Z_, residual_, L_, hessian_, U_, factor_;
  Vector<N> v_, Zv_, dv_, trial_, work_, coefficients_;
  Eigen::VectorXd y_, F_, y_work_;
  Eigen::Matrix<double, N, Eigen::Dynamic> W_;
  Eigen::Matrix<double, Eigen::Dynamic, N> scaled_Wt_;  // L^-1 W^T, H = L L^T
  std::vector<int> pivots_;
  std::vector<char> is_pivot_;
  Matrix X_, S_;  // the point taken
  Eigen::VectorXd accepted_y_;
  bool projected_ = false;
};

}  // namespace certreg::sdp
