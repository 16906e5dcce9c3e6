#include <Spectra/SymEigsSolver.h>

#include <cmath>
#include <limits>

#include "rotation_problem.hpp"
#include "sparse_cholesky.hpp"

namespace certreg {

namespace {

using Matrix = Eigen::MatrixXd;
using Sparse = Eigen::SparseMatrix<double>;

constexpr int kLanczosVectors = 30;
constexpr int kLanczosIterations = 2000;
constexpr double kLanczosTolerance = 1e-8;
constexpr double kPreconditionerRegularisation = 1e-6;

// Q = M_RR - M_Rt M_tt^-1 M_tR applied through M_tt's factorisation, never formed.
class SparseRotationProblem final : public RotationProblem {
 public:
  SparseRotationProblem(const PoseGraph& graph, const Sparse& M, Eigen::Index n) : n_(n) {
    M_tt_ = M.block(1, 1, n - 1, n - 1);
    M_tR_ = M.block(1, n, n - 1, 3 * n);
    M_Rt_ = M_tR_.transpose();
    M_RR_ = M.block(n, n, 3 * n, 3 * n);
    free_ = dropRows(M, {0, n, n + 1, n + 2});  // t_0 and R_0 fixed
    free_column_R0_ = Matrix(M.block(0, n, 4 * n, 3));
    shifted_ = M.block(1, 1, 4 * n - 1, 4 * n - 1);
    valid_ = translations_.factorize(M_tt_) && factorPreconditioner(graph);
  }

  bool valid() const { return valid_; }
  Eigen::Index poseCount() const override { return n_; }
  double scale() const override { return M_RR_.norm(); }

  // Y Q = Y M_RR - (M_tt^-1 M_tR Y^T)^T M_tR, every product a dense row block times a
  // column-major sparse matrix (Y's columns contiguous).
  Matrix times(const Matrix& Y) const override {
    const Matrix translations = translations_.solve((Y * M_Rt_).transpose());  // (n - 1) x r
    return Y * M_RR_ - translations.transpose() * M_tR_;
  }

  // (L + lambda I)^-1 scaled by L's mean diagonal (so that P is about the identity on
  // average), L the rotations' connection Laplacian, lambda 1e-6 of that mean: Q >= L, and
  // Q's ill conditioning is L's (SE-Sync's regularised Cholesky preconditioner).
  Matrix precondition(const Matrix& V) const override {
    return preconditioner_scale_ * preconditioner_.solve(V.transpose()).transpose();
  }

  // The minimiser over X_f with X_0 = [t_0 R_0] = [0 I]: M_ff X_f^T = -M_f0 X_0^T.
  Matrix chordalSolution() const override {
    Matrix R = Matrix::Constant(3, 3 * n_, std::numeric_limits<double>::quiet_NaN());
    R.leftCols<3>().setIdentity();
    SparseCholesky free_factor;
    if (!free_factor.factorize(free_)) return R;
    Matrix right(4 * n_ - 4, 3);
    for (Eigen::Index k = 0, row = 0; k < 4 * n_; ++k) {
      if (k == 0 || (k >= n_ && k < n_ + 3)) continue;
      right.row(row++) = -free_column_R0_.row(k);
    }
    const Matrix X_free = free_factor.solve(right);  // rows: t_1..t_(n-1), then R_1..R_(n-1)
    for (Eigen::Index i = 1; i < n_; ++i) {
      R.middleCols<3>(3 * i) = X_free.middleRows<3>(n_ - 1 + 3 * (i - 1)).transpose();
    }
    return R;
  }

  MultiplierTest testMultipliers(const std::vector<Eigen::Matrix3d>& Lambda,
                                 double tolerance) const override {
    // Q - Lambda + tolerance I >= 0 iff M - diag(0, Lambda - tolerance I) >= 0 (pose 0's
    // translation dropped; M_tt > 0): a sparse Cholesky, no eigenvalue computed.
    Sparse K = shifted_;
    for (Eigen::Index i = 0; i < n_; ++i) {
      const Eigen::Index first = n_ - 1 + 3 * i;
      for (Eigen::Index a = 0; a < 3; ++a) {
        for (Eigen::Index b = 0; b < 3; ++b) {
          K.coeffRef(first + a, first + b) -=
              Lambda[static_cast<std::size_t>(i)](a, b) - (a == b ? tolerance : 0.0);
        }
      }
    }
    MultiplierTest test;
    if (test_factor_.factorize(K)) {
      test.positive_semidefinite = true;
      test.min_eigenvalue = -tolerance;
      return test;
    }
    smallestEigenpair(Lambda, test);
    return test;
  }

  Matrix translations(const Matrix& R) const override {
    return -translations_.solve(M_tR_ * R.transpose());
  }

 private:
  // The rotations' connection Laplacian L: the cost's rotation part tr(D_R Omega_RR D_R^T),
  // D_R = R_j - R_i R_ij, and the point pairs' w ||R_i p_i - R_j p_j||^2, as tr(R L R^T);
  // Q = L + (the translations' part, marginalised) >= L.
  bool factorPreconditioner(const PoseGraph& graph) {
    std::vector<Eigen::Triplet<double>> triplets;
    triplets.reserve((graph.edges.size() + graph.point_pairs.size()) * 36);
    auto addBlock = [&](std::size_t row_pose, std::size_t col_pose, const Eigen::Matrix3d& block) {
      for (int a = 0; a < 3; ++a) {
        for (int b = 0; b < 3; ++b) {
          triplets.emplace_back(3 * row_pose + a, 3 * col_pose + b, block(a, b));
        }
      }
    };
    for (const PoseGraphEdge& edge : graph.edges) {
      const Eigen::Matrix3d omega = edge.omega().topLeftCorner<3, 3>();
      const Eigen::Matrix3d coupling = -edge.R_ij * omega;
      addBlock(edge.j, edge.j, omega);
      addBlock(edge.i, edge.i, edge.R_ij * omega * edge.R_ij.transpose());
      addBlock(edge.i, edge.j, coupling);
      addBlock(edge.j, edge.i, coupling.transpose());
    }
    for (const PosePointPair& pair : graph.point_pairs) {  // w ||R_i p_i - R_j p_j||^2's part
      const Eigen::Vector3d& p_i = pair.point_i;
      const Eigen::Vector3d& p_j = pair.point_j;
      addBlock(pair.i, pair.i, pair.weight * p_i * p_i.transpose());
      addBlock(pair.j, pair.j, pair.weight * p_j * p_j.transpose());
      addBlock(pair.i, pair.j, -pair.weight * p_i * p_j.transpose());
      addBlock(pair.j, pair.i, -pair.weight * p_j * p_i.transpose());
    }
    Sparse laplacian(3 * n_, 3 * n_);
    laplacian.setFromTriplets(triplets.begin(), triplets.end());
    preconditioner_scale_ = laplacian.diagonal().mean();
    // L's null space holds the common rotation: lambda regularises it.
    const double lambda = kPreconditionerRegularisation * preconditioner_scale_;
    for (Eigen::Index k = 0; k < 3 * n_; ++k) laplacian.coeffRef(k, k) += lambda;
    return preconditioner_.factorize(laplacian);
  }

  // y = shift x + sign (Q - Lambda) x, for Spectra.
  struct Operator {
    using Scalar = double;
    const SparseRotationProblem* problem;
    const std::vector<Eigen::Matrix3d>* Lambda;
    double shift;
    double sign;
    Eigen::Index rows() const { return 3 * problem->n_; }
    Eigen::Index cols() const { return 3 * problem->n_; }
    void perform_op(const double* in, double* out) const {
      const Eigen::Map<const Eigen::VectorXd> x(in, rows());
      Eigen::Map<Eigen::VectorXd> y(out, rows());
      Eigen::VectorXd Sx = problem->times(x.transpose()).transpose();
      for (Eigen::Index i = 0; i < problem->n_; ++i) {
        Sx.segment<3>(3 * i) -= (*Lambda)[static_cast<std::size_t>(i)] * x.segment<3>(3 * i);
      }
      y = shift * x + sign * Sx;
    }
  };

  // lambda_min(S) as lambda_max(S) - lambda_max(lambda_max(S) I - S): both ends of the spectrum
  // by Lanczos where it converges fastest (SE-Sync sec. 4.2).
  void smallestEigenpair(const std::vector<Eigen::Matrix3d>& Lambda, MultiplierTest& test) const {
    const Eigen::Index size = 3 * n_;
    const Eigen::Index vectors = std::min<Eigen::Index>(kLanczosVectors, size);
    Operator top{this, &Lambda, 0.0, 1.0};
    Spectra::SymEigsSolver<Operator> top_solver(top, 1, vectors);
    top_solver.init();
    top_solver.compute(Spectra::SortRule::LargestAlge, kLanczosIterations, kLanczosTolerance);
    if (top_solver.info() != Spectra::CompInfo::Successful) return;
    const double largest = top_solver.eigenvalues()(0);
    Operator reflected{this, &Lambda, largest, -1.0};
    Spectra::SymEigsSolver<Operator> solver(reflected, 1, vectors);
    solver.init();
    solver.compute(Spectra::SortRule::LargestAlge, kLanczosIterations, kLanczosTolerance);
    if (solver.info() != Spectra::CompInfo::Successful) return;
    test.min_eigenvalue = largest - solver.eigenvalues()(0);
    test.direction = solver.eigenvectors().col(0);
  }

  // M without the rows and columns of `dropped` (ascending).
  static Sparse dropRows(const Sparse& M, const std::vector<Eigen::Index>& dropped) {
    std::vector<Eigen::Index> index(static_cast<std::size_t>(M.rows()), -1);
    Eigen::Index kept = 0;
    for (Eigen::Index k = 0, d = 0; k < M.rows(); ++k) {
      if (d < static_cast<Eigen::Index>(dropped.size()) &&
          dropped[static_cast<std::size_t>(d)] == k) {
        ++d;
        continue;
      }
      index[static_cast<std::size_t>(k)] = kept++;
    }
    std::vector<Eigen::Triplet<double>> triplets;
    triplets.reserve(static_cast<std::size_t>(M.nonZeros()));
    for (Eigen::Index col = 0; col < M.outerSize(); ++col) {
      for (Sparse::InnerIterator it(M, col); it; ++it) {
        const Eigen::Index row = index[static_cast<std::size_t>(it.row())];
        const Eigen::Index column = index[static_cast<std::size_t>(it.col())];
        if (row >= 0 && column >= 0) triplets.emplace_back(row, column, it.value());
      }
    }
    Sparse kept_matrix(kept, kept);
    kept_matrix.setFromTriplets(triplets.begin(), triplets.end());
    return kept_matrix;
  }

  Eigen::Index n_;
  Sparse M_tt_, M_tR_, M_Rt_, M_RR_;
  Sparse free_;            // M without t_0 and R_0
  Matrix free_column_R0_;  // M's columns of R_0
  Sparse shifted_;         // M without t_0: the test's pattern
  SparseCholesky translations_;
  SparseCholesky preconditioner_;
  double preconditioner_scale_ = 1.0;
  mutable SparseCholesky test_factor_;
  bool valid_ = false;
};

}  // namespace

std::unique_ptr<RotationProblem> sparseRotationProblem(const PoseGraph& graph,
                                                       const Eigen::SparseMatrix<double>& M) {
  auto problem = std::make_unique<SparseRotationProblem>(
      graph, M, static_cast<Eigen::Index>(graph.pose_count));
  if (!problem->valid()) return nullptr;
  return problem;
}

}  // namespace certreg
