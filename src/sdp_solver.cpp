#include "certreg/sdp_solver.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

namespace certreg {

double SparseSymmetricMatrix::dot(const Eigen::MatrixXd& X) const {
  double sum = 0.0;
  for (const Entry& e : entries) {
    sum += e.row == e.col ? e.value * X(e.row, e.row) : 2.0 * e.value * X(e.row, e.col);
  }
  return sum;
}

void SparseSymmetricMatrix::addTo(Eigen::MatrixXd& Y, double alpha) const {
  for (const Entry& e : entries) {
    Y(e.row, e.col) += alpha * e.value;
    if (e.row != e.col) Y(e.col, e.row) += alpha * e.value;
  }
}

Eigen::MatrixXd SparseSymmetricMatrix::toDense(int n) const {
  Eigen::MatrixXd Y = Eigen::MatrixXd::Zero(n, n);
  addTo(Y, 1.0);
  return Y;
}

const char* toString(SdpStatus status) {
  switch (status) {
    case SdpStatus::kOptimal:
      return "optimal";
    case SdpStatus::kIterationLimit:
      return "iteration_limit";
    case SdpStatus::kStalled:
      return "stalled";
    case SdpStatus::kNumericalFailure:
      return "numerical_failure";
    case SdpStatus::kPrimalInfeasible:
      return "primal_infeasible";
    case SdpStatus::kDualInfeasible:
      return "dual_infeasible";
  }
  return "unknown";
}

struct SdpSolver::Workspace {
  struct FullEntry {
    int row;
    int col;
    double value;
  };

  void resize(int n, int m) {
    if (n == n_ && m == m_) return;
    n_ = n;
    m_ = m;
    for (Eigen::MatrixXd* M : {&X, &S, &S_inv, &Rd, &G, &K, &dX, &dS, &dX_aff, &dS_aff, &T1, &T2,
                               &trial, &best_X, &best_S}) {
      M->resize(n, n);
    }
    for (Eigen::VectorXd* v : {&y, &dy, &rp, &base, &A_S_inv, &rhs, &Av, &best_y}) v->resize(m);
    schur.resize(m, m);
    llt_X = Eigen::LLT<Eigen::MatrixXd>(n);
    llt_S = Eigen::LLT<Eigen::MatrixXd>(n);
    llt_H = Eigen::LLT<Eigen::MatrixXd>(m);
    eigen = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(n);
  }

  void setConstraints(const std::vector<SparseSymmetricMatrix>& A) {
    full.resize(A.size());
    for (std::size_t k = 0; k < A.size(); ++k) {
      full[k].clear();
      for (const SparseSymmetricMatrix::Entry& e : A[k].entries) {
        full[k].push_back({e.row, e.col, e.value});
        if (e.row != e.col) full[k].push_back({e.col, e.row, e.value});
      }
    }
  }

  // out_k = <A_k, M> = trace(A_k M), for any square M.
  void applyA(const Eigen::MatrixXd& M, Eigen::VectorXd& out) const {
    for (int k = 0; k < m_; ++k) {
      double sum = 0.0;
      for (const FullEntry& e : full[k]) sum += e.value * M(e.col, e.row);
      out(k) = sum;
    }
  }

  // Y = sum_k v_k A_k.
  void applyAdjoint(const Eigen::VectorXd& v, Eigen::MatrixXd& Y) const {
    Y.setZero();
    for (int k = 0; k < m_; ++k) {
      for (const FullEntry& e : full[k]) Y(e.row, e.col) += v(k) * e.value;
    }
  }

  // H_kl = trace(A_k X A_l S^-1) = sum over nonzeros A_k(p,q) A_l(r,s) X(q,r) S^-1(s,p).
  void formSchurComplement() {
    for (int k = 0; k < m_; ++k) {
      for (int l = k; l < m_; ++l) {
        double sum = 0.0;
        for (const FullEntry& a : full[k]) {
          for (const FullEntry& b : full[l]) sum += a.value * b.value * X(a.col, b.row) * S_inv(b.col, a.row);
        }
        schur(k, l) = sum;
        schur(l, k) = sum;
      }
    }
  }

  // Largest alpha with L L^T + alpha D PSD (infinity when D is PSD), L the Cholesky factor.
  double maxStep(const Eigen::LLT<Eigen::MatrixXd>& llt, const Eigen::MatrixXd& D) {
    T1 = llt.matrixL().solve(D);
    T2 = llt.matrixL().solve(T1.transpose());
    eigen.compute(T2, Eigen::EigenvaluesOnly);
    const double smallest = eigen.eigenvalues()(0);
    return smallest >= 0.0 ? std::numeric_limits<double>::infinity() : -1.0 / smallest;
  }

  int n_ = -1;
  int m_ = -1;
  std::vector<std::vector<FullEntry>> full;
  Eigen::MatrixXd X, S, S_inv, Rd, G, K, dX, dS, dX_aff, dS_aff, T1, T2, trial, best_X, best_S;
  Eigen::VectorXd y, dy, rp, base, A_S_inv, rhs, Av, best_y;
  Eigen::MatrixXd schur;
  Eigen::LLT<Eigen::MatrixXd> llt_X, llt_S, llt_H;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen;
};

SdpSolver::SdpSolver(SdpSettings settings)
    : settings_(settings), workspace_(std::make_unique<Workspace>()) {}
SdpSolver::~SdpSolver() = default;
SdpSolver::SdpSolver(SdpSolver&&) noexcept = default;
SdpSolver& SdpSolver::operator=(SdpSolver&&) noexcept = default;

SdpSolution SdpSolver::solve(const SdpProblem& problem) {
  Workspace& w = *workspace_;
  const int n = static_cast<int>(problem.C.rows());
  const int m = static_cast<int>(problem.A.size());
  w.resize(n, m);
  w.setConstraints(problem.A);
  const Eigen::MatrixXd& C = problem.C;
  const Eigen::VectorXd& b = problem.b;
  const double norm_b = b.norm();
  const double norm_C = C.norm();
  const double sqrt_n = std::sqrt(static_cast<double>(n));

  // Infeasible start X = xi I, S = eta I, y = 0, scaled to the data (as in SDPT3).
  double xi = 1.0;
  double eta = 1.0 + norm_C;
  for (int k = 0; k < m; ++k) {
    double norm_A = 0.0;
    for (const auto& e : w.full[k]) norm_A += e.value * e.value;
    norm_A = std::sqrt(norm_A);
    xi = std::max(xi, sqrt_n * (1.0 + std::abs(b(k))) / (1.0 + norm_A));
    eta = std::max(eta, 1.0 + norm_A);
  }
  eta /= sqrt_n;
  w.X = xi * Eigen::MatrixXd::Identity(n, n);
  w.S = eta * Eigen::MatrixXd::Identity(n, n);
  w.y.setZero();

  SdpSolution solution;
  double best_merit = std::numeric_limits<double>::infinity();
  int iterations_without_progress = 0;
  auto keepBest = [&](double merit) {
    if (merit < 0.5 * best_merit) {
      iterations_without_progress = 0;
    } else {
      ++iterations_without_progress;
    }
    if (merit < best_merit) {
      best_merit = merit;
      w.best_X = w.X;
      w.best_S = w.S;
      w.best_y = w.y;
    }
  };
  auto finish = [&](SdpStatus status, int iterations, bool use_best) {
    solution.status = status;
    solution.iterations = iterations;
    if (use_best && std::isfinite(best_merit)) {
      w.X = w.best_X;
      w.S = w.best_S;
      w.y = w.best_y;
    }
    solution.X = w.X;
    solution.S = w.S;
    solution.y = w.y;
    w.applyA(w.X, w.Av);
    w.applyAdjoint(w.y, w.Rd);
    solution.primal_objective = C.cwiseProduct(w.X).sum();
    solution.dual_objective = b.dot(w.y);
    solution.primal_infeasibility = (w.Av - b).norm() / (1.0 + norm_b);
    solution.dual_infeasibility = (C - w.S - w.Rd).norm() / (1.0 + norm_C);
    solution.relative_gap = std::abs(solution.primal_objective - solution.dual_objective) /
                            (1.0 + std::abs(solution.primal_objective) +
                             std::abs(solution.dual_objective));
    return solution;
  };

  for (int iteration = 0;; ++iteration) {
    // Residuals and the stopping test.
    w.applyA(w.X, w.Av);
    w.rp = b - w.Av;
    w.applyAdjoint(w.y, w.Rd);
    w.Rd = C - w.S - w.Rd;
    const double primal_objective = C.cwiseProduct(w.X).sum();
    const double dual_objective = b.dot(w.y);
    const double primal_infeasibility = w.rp.norm() / (1.0 + norm_b);
    const double dual_infeasibility = w.Rd.norm() / (1.0 + norm_C);
    const double relative_gap = std::abs(primal_objective - dual_objective) /
                                (1.0 + std::abs(primal_objective) + std::abs(dual_objective));
    if (!std::isfinite(primal_objective) || !std::isfinite(dual_objective)) {
      return finish(SdpStatus::kNumericalFailure, iteration, true);
    }
    if (relative_gap <= settings_.gap_tolerance &&
        primal_infeasibility <= settings_.feasibility_tolerance &&
        dual_infeasibility <= settings_.feasibility_tolerance) {
      return finish(SdpStatus::kOptimal, iteration, false);
    }
    // Rays: b^T y growing while A^T y + S = C - Rd stays bounded proves primal infeasibility;
    // <C, X> falling while A(X) stays bounded proves dual infeasibility.
    if (dual_objective > 0.0 &&
        dual_objective > settings_.infeasibility_ratio * (C - w.Rd).norm()) {
      return finish(SdpStatus::kPrimalInfeasible, iteration, false);
    }
    if (primal_objective < 0.0 &&
        -primal_objective > settings_.infeasibility_ratio * w.Av.norm()) {
      return finish(SdpStatus::kDualInfeasible, iteration, false);
    }
    keepBest(std::max({relative_gap, primal_infeasibility, dual_infeasibility}));
    if (iterations_without_progress >= settings_.stall_iterations) {
      return finish(SdpStatus::kStalled, iteration, true);
    }
    if (iteration >= settings_.max_iterations) {
      return finish(SdpStatus::kIterationLimit, iteration, true);
    }

    w.llt_S.compute(w.S);
    w.llt_X.compute(w.X);
    if (w.llt_S.info() != Eigen::Success || w.llt_X.info() != Eigen::Success) {
      return finish(SdpStatus::kNumericalFailure, iteration, true);
    }
    w.S_inv.setIdentity();
    w.llt_S.solveInPlace(w.S_inv);
    w.formSchurComplement();
    w.llt_H.compute(w.schur);
    if (w.llt_H.info() != Eigen::Success) {
      return finish(SdpStatus::kNumericalFailure, iteration, true);
    }
    const double mu = w.X.cwiseProduct(w.S).sum() / n;

    // HKM: dX = sigma mu S^-1 - X - X dS S^-1 (- dX_aff dS_aff S^-1), dS = Rd - A^T dy, and
    // A(dX) = rp gives H dy = b + A(X Rd S^-1) - sigma mu A(S^-1) (+ A(dX_aff dS_aff S^-1)).
    w.T1.noalias() = w.X * w.Rd;
    w.G.noalias() = w.T1 * w.S_inv;
    w.applyA(w.G, w.base);
    w.base += b;
    w.applyA(w.S_inv, w.A_S_inv);

    auto direction = [&](double sigma_mu, bool corrector) {
      w.rhs = w.base - sigma_mu * w.A_S_inv;
      if (corrector) {
        w.T1.noalias() = w.dX_aff * w.dS_aff;
        w.K.noalias() = w.T1 * w.S_inv;
        w.applyA(w.K, w.Av);
        w.rhs += w.Av;
      }
      w.dy = w.llt_H.solve(w.rhs);
      w.applyAdjoint(w.dy, w.dS);
      w.dS = w.Rd - w.dS;
      w.T1.noalias() = w.X * w.dS;
      w.T2.noalias() = w.T1 * w.S_inv;
      w.dX = sigma_mu * w.S_inv - w.X - w.T2;
      if (corrector) w.dX -= w.K;
      w.T1 = 0.5 * (w.dX + w.dX.transpose());
      w.dX = w.T1;
    };

    // Predictor (sigma = 0), then Mehrotra's centring sigma = (mu_aff / mu)^3 with the corrector.
    direction(0.0, false);
    const double alpha_p_aff = std::min(1.0, w.maxStep(w.llt_X, w.dX));
    const double alpha_d_aff = std::min(1.0, w.maxStep(w.llt_S, w.dS));
    const double mu_aff =
        (w.X + alpha_p_aff * w.dX).cwiseProduct(w.S + alpha_d_aff * w.dS).sum() / n;
    const double sigma = std::clamp(std::pow(mu_aff / mu, 3.0), 0.0, 1.0);
    w.dX_aff = w.dX;
    w.dS_aff = w.dS;
    direction(sigma * mu, true);
    const double alpha_p = std::min(1.0, settings_.step_fraction * w.maxStep(w.llt_X, w.dX));
    const double alpha_d = std::min(1.0, settings_.step_fraction * w.maxStep(w.llt_S, w.dS));
    if (!std::isfinite(alpha_p) || !std::isfinite(alpha_d)) {
      return finish(SdpStatus::kNumericalFailure, iteration, true);
    }
    w.X += alpha_p * w.dX;
    w.y += alpha_d * w.dy;
    w.S += alpha_d * w.dS;
  }
}

}  // namespace certreg
