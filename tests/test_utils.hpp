#pragma once

// Helpers the test files share: the shared data's location, pose errors, independent references
// and random problems.

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "certreg/correspondence.hpp"
#include "certreg/quadratic_form.hpp"
#include "certreg/relaxation.hpp"
#include "certreg/sdp_solver.hpp"
#include "certreg/so3.hpp"
#include "certreg/tools/synthetic.hpp"

namespace certreg::test {

constexpr double kDegree = M_PI / 180.0;

#ifdef CERTREG_SHARED_DATA_DIR
// A file of ../shared/data, which the tests that read it skip without.
inline std::string sharedDataPath(const std::string& name) {
  return std::string(CERTREG_SHARED_DATA_DIR) + "/" + name;
}
#endif

// The geodesic angle between the rotation of a 4 x 4 transform (any scalar) and truth's.
template <typename Matrix>
double rotationError(const Matrix& T, const Eigen::Isometry3d& truth) {
  return geodesicAngle(T.template topLeftCorner<3, 3>().template cast<double>(), truth.linear());
}

// The distance between the translation of a 4 x 4 transform (any scalar) and truth's.
template <typename Matrix>
double translationError(const Matrix& T, const Eigen::Isometry3d& truth) {
  return (T.template topRightCorner<3, 1>().template cast<double>() - truth.translation()).norm();
}

using Matrix13l = Eigen::Matrix<long double, 13, 13>;

// M of eq. 9 term by term in long double from the raw data, N_i^T C_i N_i with the data centred
// on the form's centres: a reference for the form and its error bound (its own rounding is 2^-11
// of double's).
inline Matrix13l formInLongDouble(const std::vector<Correspondence>& terms,
                                  const QuadraticForm& form) {
  using Vector3l = Eigen::Matrix<long double, 3, 1>;
  using Matrix3l = Eigen::Matrix<long double, 3, 3>;
  Matrix13l M = Matrix13l::Zero();
  for (const Correspondence& c : terms) {
    const Vector3l x = c.source_point.cast<long double>() - form.source_centre.cast<long double>();
    const Vector3l y = c.target_point.cast<long double>() - form.target_centre.cast<long double>();
    const Vector3l d = c.target_direction.cast<long double>();
    Matrix3l C = Matrix3l::Identity();
    if (c.information) {
      C = c.information->cast<long double>();
    } else if (c.type == PrimitiveType::kLine) {
      C -= d * d.transpose() / d.squaredNorm();
    } else if (c.type == PrimitiveType::kPlane) {
      C = d * d.transpose() / d.squaredNorm();
    }
    Eigen::Matrix<long double, 3, 13> N = Eigen::Matrix<long double, 3, 13>::Zero();
    for (int j = 0; j < 3; ++j) N.block<3, 3>(0, 3 * j) = x(j) * Matrix3l::Identity();
    N.block<3, 3>(0, 9).setIdentity();
    N.col(12) = -y;
    M += static_cast<long double>(c.weight) * N.transpose() * C * N;
  }
  return M;
}

// The normalised relaxation of a random synthetic problem: m_hat = 7 + i % 9, noise sigma.
inline SdpProblem randomRegistrationSdp(int i, double sigma, std::mt19937_64& rng,
                                        RelaxationType type = RelaxationType::kStrengthened) {
  SyntheticSettings settings;
  settings.mix = randomMix(7 + i % 9, rng);
  settings.sigma = sigma;
  const MarginalForm marginal = marginalizeTranslation(
      buildQuadraticForm(generateProblem(settings, rng).correspondences), 1e-10);
  return buildRelaxation(marginal.Q / marginal.Q.norm(), type);
}

// The name of a test instantiated for a relaxation (INSTANTIATE_TEST_SUITE_P).
inline std::string relaxationName(const ::testing::TestParamInfo<RelaxationType>& relaxation) {
  return toString(relaxation.param);
}

// The dual matrix C - sum_k y_k A_k, formed densely.
inline Eigen::MatrixXd dualMatrix(const SdpProblem& problem, const Eigen::VectorXd& y) {
  Eigen::MatrixXd Z = problem.C;
  for (std::size_t k = 0; k < problem.A.size(); ++k) {
    problem.A[k].addTo(Z, -y(static_cast<Eigen::Index>(k)));
  }
  return Z;
}

}  // namespace certreg::test

// Skips the test when a file of the shared data is absent, saying where it was looked for.
#define CERTREG_SKIP_WITHOUT(path) \
  if (!std::ifstream(path)) GTEST_SKIP() << "shared data not found at " << (path)
