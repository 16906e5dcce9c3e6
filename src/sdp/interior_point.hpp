#pragma once

// The primal-dual path-following interior-point method (SdpSolver): HKM direction, Mehrotra
// predictor-corrector, infeasible start, and the rank-one polish. One iteration is
// measure -> stopping tests -> factorise -> direction -> polish attempt -> step.

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <optional>

#include "certreg/sdp_solver.hpp"
#include "sdp/constraint_tables.hpp"
#include "sdp/problem_data.hpp"
#include "sdp/rank_one_polish.hpp"
#include "sdp/schur_complement.hpp"
#include "sdp/small_dense.hpp"
#include "sdp/step_lengths.hpp"
#include "sdp_kernels.hpp"

namespace certreg::sdp {

template <int N>
class InteriorPoint {
 public:
  using Matrix = SquareMatrix<N>;

  // Solves a problem SdpSolver::solve has checked to be readable.
  SdpSolution solve(const SdpProblem& problem, const SdpSettings& settings) {
    const auto n = static_cast<int>(problem.C.rows());
    resize(n, static_cast<int>(problem.A.size()));
    tables_.set(problem.A, n);
    C_ = problem.C;
    const ProblemData<N> data{
        C_,        problem.b, problem.b.norm(),
        C_.norm(), settings,  settings.kernels == SdpKernels::kFastest && sdp_kernels::haveAvx2()};
    progress_ = Progress{};
    SdpSolution solution;
    progress_.given_start = startFromGiven(problem, data);
    if (!progress_.given_start) startOwn(data);
    for (int iteration = 0;;) {  // counts the steps taken
      const Residuals residuals = measureResiduals(data);
      if (const std::optional<Stop> stop = stoppingTest(residuals, data)) {
        return finish(*stop, iteration, data, solution);
      }
      recordProgress(residuals.merit);
      if (progress_.given_start && settings.start_stall_iterations > 0 &&
          progress_.iterations_without_progress >= settings.start_stall_iterations) {
        // The given start led nowhere (steps cut short at the boundary of the cone, poorly
        // centred): from the solver's own, as if it had none; the iterations go on counting.
        solution.start_abandoned = true;
        progress_ = Progress{};
        startOwn(data);
        continue;
      }
      if (progress_.iterations_without_progress >= settings.stall_iterations) {
        return finish({SdpStatus::kStalled, true}, iteration, data, solution);
      }
      if (iteration >= settings.max_iterations) {
        return finish({SdpStatus::kIterationLimit, true}, iteration, data, solution);
      }
      if (!factorize(data)) return finish({failureStatus(), true}, iteration, data, solution);
      searchDirection(residuals.relative_gap, data);
      if (settings.rank_one_polish && residuals.merit <= progress_.next_polish_merit &&
          polishSucceeds(residuals.merit, data, solution)) {
        return finish({SdpStatus::kOptimal, false}, iteration + 1, data, solution);
      }
      if (!step(residuals.relative_gap, data)) {
        return finish({SdpStatus::kNumericalFailure, true}, iteration, data, solution);
      }
      ++iteration;
    }
  }

 private:
  // A merit no larger than this is the precision floor: a factorisation that fails there ends
  // the solve as stalled, not as a numerical failure.
  static constexpr double kPrecisionFloor = 1e-8;
  // An iteration makes progress when it lowers the best merit to this fraction of it
  // (SdpSettings::stall_iterations: a 10% gain).
  static constexpr double kProgressRatio = 0.9;
  // After a polish attempt the next waits for the merit to fall to this fraction: a rank-one
  // point with C - A^T y not PSD is a stationary point that is not optimal (an early attempt may
  // reach one on a tight SDP too); a relaxation that is not tight leads there again and again, at
  // several Newton steps an attempt.
  static constexpr double kPolishRetryRatio = 0.5;
  static constexpr double kPolishRetryRatioNotPositive = 1e-4;

  struct Residuals {
    double primal_objective;
    double dual_objective;
    double primal_infeasibility;  // ||A(X) - b|| / (1 + ||b||)
    double dual_infeasibility;    // ||C - S - A^T y|| / (1 + ||C||)
    double relative_gap;
    double merit;  // the largest of the three
  };
  struct Stop {
    SdpStatus status;
    bool use_best;  // return the best iterate rather than the last
  };
  // What one solve carries from iteration to iteration.
  struct Progress {
    bool given_start = false;      // the iterates come from problem.start_X and start_y
    bool factors_current = false;  // L_X_ and L_S_ hold the factors of X_ and S_
    double previous_alpha_p = 1.0;
    double previous_alpha_d = 1.0;
    double best_merit = std::numeric_limits<double>::infinity();
    double next_polish_merit = std::numeric_limits<double>::infinity();
    int iterations_without_progress = 0;
  };

  void resize(int n, int m) {
    if (n == n_ && m == m_) return;
    n_ = n;
    m_ = m;
    for (Matrix* M :
         {&C_, &X_,  &S_,  &S_inv_,  &U_X_,    &U_S_, &L_X_, &L_S_,    &Rd_,     &G_,
          &K_, &dX_, &dS_, &dX_aff_, &dS_aff_, &T1_,  &T2_,  &best_X_, &best_S_, &polish_X_}) {
      M->resize(n, n);
    }
    for (Eigen::VectorXd* v :
         {&y_, &dy_, &rp_, &base_, &A_S_inv_, &rhs_, &Av_, &best_y_, &polish_y_}) {
      v->resize(m);
    }
    column_.resize(n);
    schur_.resize(n, m);
    step_lengths_.resize(n);
    polish_.resize(n, m);
  }

  // The given start (SdpProblem::start_X, start_y), when it is valid; false otherwise.
  bool startFromGiven(const SdpProblem& problem, const ProblemData<N>& data) {
    if (problem.start_X.rows() != n_ || problem.start_X.cols() != n_ ||
        problem.start_y.size() != m_ || !problem.start_X.allFinite() ||
        !problem.start_y.allFinite() || problem.start_X != problem.start_X.transpose()) {
      return false;
    }
    tables_.formDual(data.C, problem.start_y, T1_);
    T2_ = problem.start_X;
    if (!factorCholesky<N>(T2_, L_X_, data.use_avx2) ||
        !factorCholesky<N>(T1_, L_S_, data.use_avx2)) {
      return false;
    }
    X_ = T2_;
    S_ = T1_;
    y_ = problem.start_y;
    progress_.factors_current = true;
    return true;
  }

  // The solver's own start, an infeasible X = xi I, S = eta I, y = 0 scaled to the data (as in
  // SDPT3).
  void startOwn(const ProblemData<N>& data) {
    const double sqrt_n = std::sqrt(static_cast<double>(n_));
    double xi = 1.0;
    double eta = 1.0 + data.norm_C;
    for (int k = 0; k < m_; ++k) {
      double norm_A = 0.0;
      for (const Term& e : tables_.full(k)) norm_A += e.value * e.value;
      norm_A = std::sqrt(norm_A);
      xi = std::max(xi, sqrt_n * (1.0 + std::abs(data.b(k))) / (1.0 + norm_A));
      eta = std::max(eta, 1.0 + norm_A);
    }
    eta /= sqrt_n;
    X_ = xi * Matrix::Identity(n_, n_);
    S_ = eta * Matrix::Identity(n_, n_);
    y_.setZero();
    progress_.factors_current = false;
  }

  // rp = b - A(X), Rd = C - S - A^T y and the measures of the stopping test.
  Residuals measureResiduals(const ProblemData<N>& data) {
    tables_.applyA(X_, Av_);
    rp_ = data.b - Av_;
    tables_.applyAdjoint(y_, Rd_);
    Rd_ = data.C - S_ - Rd_;
    Residuals r;
    r.primal_objective = data.C.cwiseProduct(X_).sum();
    r.dual_objective = data.b.dot(y_);
    r.primal_infeasibility = rp_.norm() / (1.0 + data.norm_b);
    r.dual_infeasibility = Rd_.norm() / (1.0 + data.norm_C);
    r.relative_gap = relativeGap(r.primal_objective, r.dual_objective);
    r.merit = std::max({r.relative_gap, r.primal_infeasibility, r.dual_infeasibility});
    return r;
  }

  // Optimal, not finite, or a ray: b^T y growing while A^T y + S = C - Rd stays bounded proves
  // primal infeasibility; <C, X> falling while A(X) stays bounded proves dual infeasibility.
  std::optional<Stop> stoppingTest(const Residuals& r, const ProblemData<N>& data) const {
    const SdpSettings& settings = data.settings;
    if (!std::isfinite(r.primal_objective) || !std::isfinite(r.dual_objective)) {
      return Stop{SdpStatus::kNumericalFailure, true};
    }
    if (r.relative_gap <= settings.gap_tolerance &&
        r.primal_infeasibility <= settings.feasibility_tolerance &&
        r.dual_infeasibility <= settings.feasibility_tolerance) {
      return Stop{SdpStatus::kOptimal, false};
    }
    if (r.dual_objective > 0.0 &&
        r.dual_objective > settings.infeasibility_ratio * (data.C - Rd_).norm()) {
      return Stop{SdpStatus::kPrimalInfeasible, false};
    }
    if (r.primal_objective < 0.0 &&
        -r.primal_objective > settings.infeasibility_ratio * Av_.norm()) {
      return Stop{SdpStatus::kDualInfeasible, false};
    }
    return std::nullopt;
  }

  // Counts the iterations without progress and keeps the best iterate.
  void recordProgress(double merit) {
    if (merit < kProgressRatio * progress_.best_merit) {
      progress_.iterations_without_progress = 0;
    } else {
      ++progress_.iterations_without_progress;
    }
    if (merit < progress_.best_merit) {
      progress_.best_merit = merit;
      best_X_ = X_;
      best_S_ = S_;
      best_y_ = y_;
    }
  }

  SdpStatus failureStatus() const {
    return progress_.best_merit <= kPrecisionFloor ? SdpStatus::kStalled
                                                   : SdpStatus::kNumericalFailure;
  }

  // The factors of X and S, U = L^-T of both, S^-1 = U_S U_S^T and the factored Schur
  // complement; false when a factorisation fails.
  bool factorize(const ProblemData<N>& data) {
    if (!progress_.factors_current) {
      if (!factorCholesky<N>(S_, L_S_, data.use_avx2) ||
          !factorCholesky<N>(X_, L_X_, data.use_avx2)) {
        return false;
      }
    }
    progress_.factors_current = false;
    invertTransposedLower<N>(L_S_, U_S_, column_);
    invertTransposedLower<N>(L_X_, U_X_, column_);
    // S^-1 = U_S U_S^T, its factors as matrices (a transposed expression would be evaluated
    // into a temporary at every call).
    T2_ = U_S_.transpose();
    multiply<N, Shape::kLowerTriangular>(U_S_, T2_, S_inv_, data.use_avx2);
    schur_.form(tables_, X_, S_inv_, data.use_avx2);
    return schur_.factor(data.use_avx2);
  }

  // The predictor (sigma = 0), then Mehrotra's centring sigma = (mu_aff / mu)^3 with the
  // corrector, into dX_, dy_, dS_. Near the optimum the steps of registration SDPs stop at about
  // 0.87 of the way to the boundary, held there by poorly centred iterates (lambda(X S) / mu from
  // 0.03 to 5), not by sigma: there sigma = mu_aff / mu, more centring, gains more per step (on
  // 400 random registration SDPs 0.6 iterations fewer to 1e-9 and 1e-10, 0.04 more to 1e-4).
  // mu_aff is evaluated at the previous iteration's step lengths (without the step fraction)
  // rather than at the predictor's own: two eigenvalue bounds fewer per iteration, which costs
  // no iteration at moderate accuracy and about one at 1e-9 (certreg_bench).
  void searchDirection(double relative_gap, const ProblemData<N>& data) {
    const SdpSettings& settings = data.settings;
    const double mu = X_.cwiseProduct(S_).sum() / n_;
    // HKM: dX = sigma mu S^-1 - X - X dS S^-1 (- dX_aff dS_aff S^-1), dS = Rd - A^T dy, and
    // A(dX) = rp gives H dy = b + A(X Rd S^-1) - sigma mu A(S^-1) (+ A(dX_aff dS_aff S^-1)).
    multiply<N>(X_, Rd_, T1_, data.use_avx2);
    multiply<N>(T1_, S_inv_, G_, data.use_avx2);
    tables_.applyA(G_, base_);
    base_ += data.b;
    tables_.applyA(S_inv_, A_S_inv_);
    newtonDirection(0.0, false, data);
    const double alpha_p_aff = std::min(1.0, progress_.previous_alpha_p / settings.step_fraction);
    const double alpha_d_aff = std::min(1.0, progress_.previous_alpha_d / settings.step_fraction);
    const double mu_aff = (X_ + alpha_p_aff * dX_).cwiseProduct(S_ + alpha_d_aff * dS_).sum() / n_;
    const double centring_power = relative_gap < settings.linear_centring_gap ? 1.0 : 3.0;
    const double sigma = std::clamp(std::pow(mu_aff / mu, centring_power), 0.0, 1.0);
    dX_aff_ = dX_;
    dS_aff_ = dS_;
    newtonDirection(sigma * mu, true, data);
  }

  // The HKM direction for centring sigma_mu, with the corrector's second-order term or without.
  void newtonDirection(double sigma_mu, bool corrector, const ProblemData<N>& data) {
    rhs_ = base_ - sigma_mu * A_S_inv_;
    if (corrector) {
      multiply<N>(dX_aff_, dS_aff_, T1_, data.use_avx2);
      multiply<N>(T1_, S_inv_, K_, data.use_avx2);
      tables_.applyA(K_, Av_);
      rhs_ += Av_;
    }
    schur_.solve(rhs_, dy_, data.use_avx2);
    tables_.applyAdjoint(dy_, dS_);
    dS_ = Rd_ - dS_;
    multiply<N>(X_, dS_, T1_, data.use_avx2);
    multiply<N>(T1_, S_inv_, T2_, data.use_avx2);
    dX_ = sigma_mu * S_inv_ - X_ - T2_;
    if (corrector) dX_ -= K_;
    T1_ = 0.5 * (dX_ + dX_.transpose());
    dX_ = T1_;
  }

  // The rank-one polish from the corrector's full step X + dX, y + dy, an extrapolation toward
  // the optimum much nearer rank one than X: on half of the benchmark's SDPs that of the first
  // iteration is within the polish's rank-one test (its trace outside the leading eigenvalue
  // 0.002 to 0.3 of it, X's 0.5 to 2). From it rather than from the predictor's full step once
  // the merit is small: on the benchmark's SDPs 3.84 -> 3.66 iterations from the default start,
  // 1.97 -> 1.94 from the relaxation's; on 3200 random SDPs 4.92 -> 4.74. True, with the
  // iterates at the polished point, when it succeeds.
  bool polishSucceeds(double merit, const ProblemData<N>& data, SdpSolution& solution) {
    polish_X_ = X_ + dX_;
    polish_y_ = y_ + dy_;
    using Outcome = typename RankOnePolish<N>::Outcome;
    const Outcome outcome =
        polish_.run(polish_X_, polish_y_, y_, data, tables_, schur_, solution.polish_steps);
    if (outcome == Outcome::kPolished) {
      X_ = polish_.X();
      S_ = polish_.S();
      y_ = polish_.y();
      solution.polished = true;
      solution.multipliers_projected = polish_.projected();
      return true;
    }
    const bool not_positive = outcome == Outcome::kNotPositive;
    progress_.next_polish_merit =
        merit * (not_positive ? kPolishRetryRatioNotPositive : kPolishRetryRatio);
    return false;
  }

  // X += alpha_p dX, (y, S) += alpha_d (dy, dS); false when a step length is not finite.
  bool step(double relative_gap, const ProblemData<N>& data) {
    auto [alpha_p, alpha_d] =
        step_lengths_.compute(U_X_, dX_, U_S_, dS_, data.settings.step_fraction, data.use_avx2);
    if (!std::isfinite(alpha_p) || !std::isfinite(alpha_d)) return false;
    // Near the optimum a full dual step beside a shortened primal one drives the small
    // eigenvalues of S below mu / lambda(X), and the next primal steps shorten further: there
    // both take the shorter step.
    if (relative_gap < data.settings.equal_steps_gap) {
      alpha_p = alpha_d = std::min(alpha_p, alpha_d);
    }
    progress_.previous_alpha_p = alpha_p;
    progress_.previous_alpha_d = alpha_d;
    X_ += alpha_p * dX_;
    y_ += alpha_d * dy_;
    S_ += alpha_d * dS_;
    return true;
  }

  SdpSolution finish(Stop stop, int iterations, const ProblemData<N>& data, SdpSolution& solution) {
    solution.status = stop.status;
    solution.iterations = iterations;
    if (stop.use_best && std::isfinite(progress_.best_merit)) {
      X_ = best_X_;
      S_ = best_S_;
      y_ = best_y_;
    }
    solution.X = X_;
    solution.S = S_;
    solution.y = y_;
    tables_.applyA(X_, Av_);
    tables_.applyAdjoint(y_, Rd_);
    solution.primal_objective = data.C.cwiseProduct(X_).sum();
    solution.dual_objective = data.b.dot(y_);
    solution.primal_infeasibility = (Av_ - data.b).norm() / (1.0 + data.norm_b);
    solution.dual_infeasibility = (data.C - S_ - Rd_).norm() / (1.0 + data.norm_C);
    solution.relative_gap = relativeGap(solution.primal_objective, solution.dual_objective);
    return solution;
  }

  int n_ = -1;
  int m_ = -1;
  ConstraintTables<N> tables_;
  SchurComplement<N> schur_;
  StepLengths<N> step_lengths_;
  RankOnePolish<N> polish_;
  Progress progress_;
  Matrix C_;
  Matrix X_, S_, S_inv_, U_X_, U_S_, L_X_, L_S_;  // L: Cholesky factors; U = L^-T
  Matrix Rd_, G_, K_, dX_, dS_, dX_aff_, dS_aff_, T1_, T2_, best_X_, best_S_;
  Matrix polish_X_;  // the polish's start, X + dX, and its multipliers y + dy
  Eigen::VectorXd polish_y_;
  Eigen::VectorXd y_, dy_, rp_, base_, A_S_inv_, rhs_, Av_, best_y_;
  Vector<N> column_;  // workspace of invertTransposedLower
};

}  // namespace certreg::sdp
