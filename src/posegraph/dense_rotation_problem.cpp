#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "rotation_problem.hpp"

namespace certreg {

namespace {

using Matrix = Eigen::MatrixXd;

class DenseRotationProblem final : public RotationProblem {
 public:
  DenseRotationProblem(Matrix Q, Matrix translation_map)
      : Q_(std::move(Q)), translation_map_(std::move(translation_map)) {}

  Eigen::Index poseCount() const override { return Q_.cols() / 3; }
  double scale() const override { return Q_.norm(); }
  Matrix times(const Matrix& Y) const override { return Y * Q_; }

  Matrix chordalSolution() const override {
    const Eigen::Index n = poseCount();
    Matrix R = Matrix::Zero(3, 3 * n);
    R.leftCols<3>().setIdentity();
    if (n > 1) {
      const Eigen::Index rest = 3 * (n - 1);
      const Eigen::LDLT<Matrix> ldlt(Q_.bottomRightCorner(rest, rest));
      R.rightCols(rest) = -ldlt.solve(Q_.bottomLeftCorner(rest, 3)).transpose();
    }
    return R;
  }

  MultiplierTest testMultipliers(const std::vector<Eigen::Matrix3d>& Lambda,
                                 double tolerance) const override {
    Matrix S = Q_;
    for (Eigen::Index i = 0; i < poseCount(); ++i) {
      S.block<3, 3>(3 * i, 3 * i) -= Lambda[static_cast<std::size_t>(i)];
    }
    // The eigenvalues alone when the test passes: the eigenvectors cost twice as much.
    Eigen::SelfAdjointEigenSolver<Matrix> eigen(S, Eigen::EigenvaluesOnly);
    MultiplierTest test;
    test.min_eigenvalue = eigen.eigenvalues()(0);
    test.positive_semidefinite = test.min_eigenvalue >= -tolerance;
    if (!test.positive_semidefinite) {
      eigen.compute(S);
      test.direction = eigen.eigenvectors().col(0);
    }
    return test;
  }

  Matrix translations(const Matrix& R) const override { return -translation_map_ * R.transpose(); }

 private:
  Matrix Q_;                // 3n x 3n, symmetric positive semidefinite
  Matrix translation_map_;  // M_tt^-1 M_tR: the optimal translations are -(map R^T)
};

}  // namespace

std::unique_ptr<RotationProblem> denseRotationProblem(const Eigen::SparseMatrix<double>& M,
                                                      Eigen::Index pose_count) {
  const Eigen::Index n = pose_count;
  const Matrix dense(M);
  const Matrix M_tt = dense.block(1, 1, n - 1, n - 1);
  const Matrix M_tR = dense.block(1, n, n - 1, 3 * n);
  const Eigen::LLT<Matrix> llt(M_tt);
  if (llt.info() != Eigen::Success) return nullptr;
  Matrix translation_map = llt.solve(M_tR);
  Matrix Q = dense.bottomRightCorner(3 * n, 3 * n) - M_tR.transpose() * translation_map;
  Q = 0.5 * (Q + Q.transpose()).eval();
  if (!Q.allFinite()) return nullptr;
  return std::make_unique<DenseRotationProblem>(std::move(Q), std::move(translation_map));
}

}  // namespace certreg
