#pragma once

#include <Eigen/Core>
#include <limits>
#include <memory>
#include <vector>

namespace certreg {

/// A symmetric matrix given by its upper-triangle nonzeros (row <= col); each off-diagonal
/// entry stands for both (row, col) and (col, row).
struct SparseSymmetricMatrix {
  struct Entry {
    int row;
    int col;
    double value;
  };
  std::vector<Entry> entries;

  /// <A, X> = trace(A X) for a symmetric X.
  double dot(const Eigen::MatrixXd& X) const;
  /// Y += alpha * A.
  void addTo(Eigen::MatrixXd& Y, double alpha) const;
  Eigen::MatrixXd toDense(int n) const;
};

/// A dense SDP in standard form:
///   primal  min <C, X>  s.t. <A_k, X> = b_k (k = 1..m), X PSD (n x n)
///   dual    max b^T y   s.t. S = C - sum_k y_k A_k PSD.
/// The A_k must be linearly independent.
struct SdpProblem {
  Eigen::MatrixXd C;
  std::vector<SparseSymmetricMatrix> A;
  Eigen::VectorXd b;
  /// Optional start (X, y), for example a strictly feasible point the problem's author knows.
  /// Used when its sizes match, X is symmetric and both X and C - sum_k y_k A_k are positive
  /// definite (the factorisation reads one triangle only, so symmetry is checked apart);
  /// otherwise (or when empty) the solver starts from scaled identities. A start that makes no
  /// progress is abandoned for those (SdpSettings::start_stall_iterations).
  Eigen::MatrixXd start_X;
  Eigen::VectorXd start_y;
};

/// The solver's arithmetic kernels. kFastest uses AVX2 and FMA where the CPU has them (chosen
/// at run time) for the Schur complement's factorisation and solves at every size and, at
/// 10 x 10, its products and Cholesky factorisations (about 18% faster on registration SDPs);
/// that rounds differently from kPortable, the same baseline x86-64 code on every CPU.
enum class SdpKernels { kFastest, kPortable };

struct SdpSettings {
  /// The default settings with both tolerances set to `tolerance`.
  static SdpSettings withTolerance(double tolerance) {
    SdpSettings settings;
    settings.gap_tolerance = tolerance;
    settings.feasibility_tolerance = tolerance;
    return settings;
  }

  double gap_tolerance = 1e-10;          ///< |pobj - dobj| / (1 + |pobj| + |dobj|)
  double feasibility_tolerance = 1e-10;  ///< relative primal and dual residuals
  int max_iterations = 60;               ///< interior-point iterations at most
  double step_fraction = 0.98;           ///< fraction of the step to the boundary of the cone
  double equal_steps_gap = 1e-3;      ///< below this relative gap, primal and dual steps are equal
  double linear_centring_gap = 1e-3;  ///< below it, Mehrotra's sigma = mu_aff / mu, not its cube
  int stall_iterations = 8;           ///< iterations without a 10% gain before giving up
  /// From a given start (SdpProblem::start_X), after this many iterations without a 10% gain
  /// the solver starts again, once, from its own (0: never).
  int start_stall_iterations = 3;
  double infeasibility_ratio = 1e8;  ///< ray detection threshold for infeasibility
  SdpKernels kernels = SdpKernels::kFastest;
  /// Rank-one polish: Newton's method on the optimality conditions at rank one, X = v v^T:
  /// A(v v^T) = b and (C - A^T y) v = 0, from an iteration's full step X + dX, y + dy when that
  /// is about rank one. Its point
  /// is taken only when it meets the tolerances with S = C - A^T y + tau I proved PSD by a Cholesky
  /// factorisation, tau = feasibility_tolerance (1 + ||C||) / (2 sqrt(n)) (a dual infeasibility of
  /// half the tolerance); otherwise the interior-point iterations go on from where they were, and
  /// it is tried again once the merit (the largest of the three) has halved since the last attempt,
  /// or fallen by 1e4 when that attempt ended at a rank-one point whose C - A^T y is not PSD (not
  /// optimal). The multipliers of a rank-one point are not unique when the constraints are
  /// redundant there (as in the strengthened relaxation), and Newton's least-norm steps can end at
  /// ones whose C - A^T y is indefinite beside PSD ones: then the interior-point iterate's y is
  /// projected onto the multipliers of the polished point in the metric of the iteration's Schur
  /// complement, and that point is taken when the projection passes the same tests.
  bool rank_one_polish = true;
  int max_polish_steps = 7;
  /// Once the tolerances are met, the polish goes on while its merit exceeds polish_tolerance
  /// and each step still lowers it (within max_polish_steps): C - A^T y then accurate to
  /// rounding rather than to the tolerances, as a certificate at a cost about zero needs. By
  /// default it stops at the tolerances.
  double polish_tolerance = std::numeric_limits<double>::infinity();
};

enum class SdpStatus {
  kOptimal,
  kIterationLimit,
  kStalled,
  kNumericalFailure,
  kPrimalInfeasible,  // y is a ray: b^T y > 0, A^T y <= 0
  kDualInfeasible,    // X is a ray: <C, X> < 0, A(X) = 0
  kInvalidProblem,    // not an SDP the solver can read (SdpSolver::solve); nothing solved
};

const char* toString(SdpStatus status);

struct SdpSolution {
  SdpStatus status = SdpStatus::kNumericalFailure;
  Eigen::MatrixXd X;
  Eigen::VectorXd y;
  Eigen::MatrixXd S;
  double primal_objective = 0.0;
  double dual_objective = 0.0;
  double relative_gap = 0.0;
  double primal_infeasibility = 0.0;   ///< ||A(X) - b|| / (1 + ||b||)
  double dual_infeasibility = 0.0;     ///< ||C - S - A^T y|| / (1 + ||C||)
  int iterations = 0;                  ///< interior-point iterations
  int polish_steps = 0;                ///< Newton steps of the rank-one polish, all attempts
  bool polished = false;               ///< the solution is the rank-one polish's
  bool multipliers_projected = false;  ///< the polish projected y (SdpSettings::rank_one_polish)
  bool start_abandoned = false;  ///< the given start, for the solver's own (start_stall_iterations)
};

/// Primal-dual path-following interior-point method for small dense SDPs: HKM search direction,
/// Mehrotra predictor-corrector, infeasible start, and a rank-one polish (SdpSettings). The Schur
/// complement H_kl = trace(A_k X A_l S^-1) is formed from the nonzeros of the A_k only. The solver
/// owns its workspace: the iterations do not allocate, nor do repeated solves of one problem size
/// beyond the returned solution. One instance per thread.
class SdpSolver {
 public:
  explicit SdpSolver(SdpSettings settings = {});
  ~SdpSolver();
  SdpSolver(SdpSolver&&) noexcept;
  SdpSolver& operator=(SdpSolver&&) noexcept;

  /// kInvalidProblem, with empty X, y and S, unless C is square (n >= 1) and finite, b has one
  /// finite value per A_k, and every entry of every A_k is finite and inside C.
  SdpSolution solve(const SdpProblem& problem) { return solve(problem, settings_); }
  /// With other settings for this solve only.
  SdpSolution solve(const SdpProblem& problem, const SdpSettings& settings);
  const SdpSettings& settings() const { return settings_; }

 private:
  struct Workspace;
  SdpSettings settings_;
  std::unique_ptr<Workspace> workspace_;
};

}  // namespace certreg
