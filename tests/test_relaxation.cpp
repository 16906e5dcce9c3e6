#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "certreg/quadratic_form.hpp"
#include "certreg/relaxation.hpp"
#include "certreg/sdp_solver.hpp"
#include "certreg/tools/synthetic.hpp"
#include "form_internals.hpp"
#include "test_utils.hpp"

namespace certreg {
namespace {

Eigen::VectorXd flatten(const Eigen::MatrixXd& A) {
  return Eigen::Map<const Eigen::VectorXd>(A.data(), A.size());
}

int rank(const std::vector<Eigen::MatrixXd>& matrices) {
  Eigen::MatrixXd stacked(100, static_cast<Eigen::Index>(matrices.size()));
  for (std::size_t k = 0; k < matrices.size(); ++k)
    stacked.col(static_cast<Eigen::Index>(k)) = flatten(matrices[k]);
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(stacked);
  qr.setThreshold(1e-10);
  return static_cast<int>(qr.rank());
}

// The symmetric matrix of a quadratic function of r~ = [vec(R); y], by polarisation.
template <typename F>
Eigen::MatrixXd quadraticMatrix(F f) {
  Eigen::MatrixXd A(10, 10);
  for (int i = 0; i < 10; ++i) {
    for (int j = 0; j < 10; ++j) {
      const Eigen::VectorXd ei = Eigen::VectorXd::Unit(10, i);
      const Eigen::VectorXd ej = Eigen::VectorXd::Unit(10, j);
      A(i, j) = 0.25 * (f(ei + ej) - f(ei - ej));
    }
  }
  return A;
}

Eigen::Matrix3d rotationPart(const Eigen::VectorXd& r) {
  return Eigen::Map<const Eigen::Matrix3d>(r.data());
}

// Each test of this suite holds for both relaxations.
class EitherRelaxation : public ::testing::TestWithParam<RelaxationType> {};

TEST_P(EitherRelaxation, ConstraintsVanishOnRotations) {
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 50; ++trial) {
    Eigen::VectorXd r = homogeneousRotation(randomRotation(rng));
    for (const SparseSymmetricMatrix& A : rotationConstraints(GetParam())) {
      EXPECT_NEAR(r.dot(A.toDense(10) * r), 0.0, 1e-14);
    }
  }
}

TEST(Relaxation, HandednessRejectsReflections) {
  std::mt19937_64 rng(8);
  const Eigen::Matrix3d reflection = -randomRotation(rng);  // orthogonal, determinant -1
  const Eigen::VectorXd r = homogeneousRotation(reflection);
  double largest_violation = 0.0;
  for (const SparseSymmetricMatrix& A : rotationConstraints(RelaxationType::kStrengthened)) {
    largest_violation = std::max(largest_violation, std::abs(r.dot(A.toDense(10) * r)));
  }
  EXPECT_GT(largest_violation, 0.1);
  for (const SparseSymmetricMatrix& A : rotationConstraints(RelaxationType::kOlsson)) {
    EXPECT_NEAR(r.dot(A.toDense(10) * r), 0.0, 1e-14);  // O(3) only
  }
}

TEST(Relaxation, StrengthenedSetHasRank21WithTheDroppedRowConstraint) {
  // All 22 constraints of the paper, built independently from their definitions.
  std::vector<Eigen::MatrixXd> all;
  for (int j = 0; j < 3; ++j) {
    for (int k = j; k < 3; ++k) {
      all.push_back(quadraticMatrix([&](const Eigen::VectorXd& r) {
        const Eigen::Matrix3d R = rotationPart(r);
        return (R.transpose() * R)(j, k) - (j == k ? r(9) * r(9) : 0.0);
      }));
      all.push_back(quadraticMatrix([&](const Eigen::VectorXd& r) {
        const Eigen::Matrix3d R = rotationPart(r);
        return (R * R.transpose())(j, k) - (j == k ? r(9) * r(9) : 0.0);
      }));
    }
  }
  for (int i = 0; i < 3; ++i) {
    for (int l = 0; l < 3; ++l) {
      all.push_back(quadraticMatrix([&](const Eigen::VectorXd& r) {
        const Eigen::Matrix3d R = rotationPart(r);
        return (R.col(i).cross(R.col((i + 1) % 3)) - r(9) * R.col((i + 2) % 3))(l);
      }));
    }
  }
  all.emplace_back(Eigen::VectorXd::Unit(100, 99).reshaped(10, 10));  // y^2 = 1
  ASSERT_EQ(all.size(), 22u);
  EXPECT_EQ(rank(all), 21);

  const SdpProblem problem = buildRelaxation(Matrix10d::Identity(), RelaxationType::kStrengthened);
  std::vector<Eigen::MatrixXd> ours;
  for (const SparseSymmetricMatrix& A : problem.A) ours.push_back(A.toDense(10));
  EXPECT_EQ(ours.size(), 21u);
  EXPECT_EQ(rank(ours), 21);
  std::vector<Eigen::MatrixXd> together = ours;
  together.insert(together.end(), all.begin(), all.end());
  EXPECT_EQ(rank(together), 21);  // ours span exactly the paper's constraints
}

TEST(Relaxation, OlssonHasSevenIndependentConstraints) {
  const SdpProblem problem = buildRelaxation(Matrix10d::Identity(), RelaxationType::kOlsson);
  std::vector<Eigen::MatrixXd> dense;
  for (const SparseSymmetricMatrix& A : problem.A) dense.push_back(A.toDense(10));
  EXPECT_EQ(dense.size(), 7u);
  EXPECT_EQ(rank(dense), 7);
}

TEST(Relaxation, AverageRotationIsStrictlyFeasible) {
  // X = blkdiag(I9 / 3, 1) satisfies every constraint (notes sec. 2).
  Eigen::MatrixXd X = Eigen::MatrixXd::Identity(10, 10) / 3.0;
  X(9, 9) = 1.0;
  const SdpProblem problem = buildRelaxation(Matrix10d::Identity(), RelaxationType::kStrengthened);
  for (std::size_t k = 0; k < problem.A.size(); ++k) {
    EXPECT_NEAR(problem.A[k].dot(X), problem.b(static_cast<Eigen::Index>(k)), 1e-15);
  }
}

TEST_P(EitherRelaxation, CarriesAStartHalfwayBetweenFeasibleAndCentred) {
  // S0 = Q - sum_k y0_k A_k = Q + tau I, tau = 0.03 ||Q||, and
  // X0 = (P^-1 / P^-1(9,9) + blkdiag(I9 / 3, 1)) / 2 with P = Q + 0.1 ||Q|| I, for both
  // relaxations: symmetric, positive definite and homogenised.
  Eigen::Matrix<double, 10, 10> G = Eigen::Matrix<double, 10, 10>::Random();
  const Matrix10d Q = G * G.transpose();
  const SdpProblem problem = buildRelaxation(Q, GetParam());
  ASSERT_EQ(problem.start_X.rows(), 10);
  ASSERT_EQ(problem.start_y.size(), problem.b.size());
  const Eigen::MatrixXd S = test::dualMatrix(problem, problem.start_y);
  const Eigen::MatrixXd shift = S - Q;
  EXPECT_NEAR((shift - 0.03 * Q.norm() * Eigen::MatrixXd::Identity(10, 10)).norm(), 0.0,
              1e-12 * Q.norm());
  const Eigen::MatrixXd inverse =
      (Q + 0.1 * Q.norm() * Eigen::MatrixXd::Identity(10, 10)).inverse();
  Eigen::MatrixXd feasible = Eigen::MatrixXd::Identity(10, 10) / 3.0;
  feasible(9, 9) = 1.0;
  const Eigen::MatrixXd expected = 0.5 * (inverse / inverse(9, 9) + feasible);
  EXPECT_LT((problem.start_X - expected).norm(), 1e-12 * expected.norm());
  EXPECT_EQ(problem.start_X, problem.start_X.transpose());
  EXPECT_GT(problem.start_X.ldlt().vectorD().minCoeff(), 0.0);
  EXPECT_NEAR(problem.A.back().dot(problem.start_X), 1.0, 1e-15);
}

INSTANTIATE_TEST_SUITE_P(Relaxations, EitherRelaxation,
                         ::testing::Values(RelaxationType::kStrengthened, RelaxationType::kOlsson),
                         test::relaxationName);

}  // namespace
}  // namespace certreg
