#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>
#include <random>

#include "certificate.hpp"
#include "certreg/registration.hpp"
#include "certreg/tools/synthetic.hpp"
#include "certreg/tools/verify.hpp"
#include "oracle.hpp"
#include "rounding.hpp"
#include "test_utils.hpp"

namespace certreg {
namespace {

using test::formInLongDouble;
using test::Matrix13l;
using Vector3l = Eigen::Matrix<long double, 3, 1>;
using Matrix3l = Eigen::Matrix<long double, 3, 3>;

// Every kind of term, weights over 12 orders of magnitude, directions of any length, data far
// from the origin, and nearly axis-aligned line directions.
std::vector<Correspondence> hardProblem(std::mt19937_64& rng, int count, double offset) {
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> exponent(-6.0, 6.0);
  std::vector<Correspondence> correspondences;
  for (int i = 0; i < count; ++i) {
    const Eigen::Vector3d x =
        offset + 10.0 * Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).array();
    const Eigen::Vector3d y = x + Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
    Eigen::Vector3d d(normal(rng), normal(rng), normal(rng));
    if (i % 7 == 0) d = Eigen::Vector3d(1e-9 * normal(rng), 1e-9 * normal(rng), 5.0);
    const double weight = std::pow(10.0, exponent(rng));
    switch (i % 4) {
      case 0:
        correspondences.push_back(Correspondence::pointToPoint(x, y, weight));
        break;
      case 1:
        correspondences.push_back(Correspondence::pointToLine(x, y, d, weight));
        break;
      case 2:
        correspondences.push_back(Correspondence::pointToPlane(x, y, 3.0 * d, weight));
        break;
      default: {
        const Eigen::Matrix3d G = Eigen::Matrix3d::Random();
        correspondences.push_back(Correspondence::withInformation(x, y, G * G.transpose(), weight));
      }
    }
  }
  return correspondences;
}

// Largest |M - exact| / bound over the entries: at most 1 where the bound holds.
long double worstBoundRatio(const QuadraticForm& form, const Matrix13l& exact) {
  long double worst = 0.0L;
  for (int j = 0; j < 13; ++j) {
    for (int k = 0; k < 13; ++k) {
      const long double error = std::abs(static_cast<long double>(form.M(j, k)) - exact(j, k));
      worst = std::max(worst, error / static_cast<long double>(form.error.entry(j, k)));
    }
  }
  return worst;
}

TEST(FormErrorBound, HoldsForEveryKindOfTermAndTheBatch) {
  std::mt19937_64 rng(41);
  for (const double offset : {0.0, 1e5}) {
    for (const int count : {12, 1000, 20000}) {
      const std::vector<Correspondence> terms = hardProblem(rng, count, offset);
      const QuadraticForm form = buildQuadraticForm(terms);
      SCOPED_TRACE("offset " + std::to_string(offset) + ", count " + std::to_string(count));
      EXPECT_LE(worstBoundRatio(form, formInLongDouble(terms, form)), 1.0L);
      // Not vacuous: a few hundred units of rounding relative to the magnitudes.
      EXPECT_LE(form.error.relative, 200.0 * std::numeric_limits<double>::epsilon());
    }
  }
  // The batch, weighted, with normals of any length.
  std::normal_distribution<double> normal;
  const Eigen::Index count = 5000;
  Eigen::Matrix3Xd x(3, count), y(3, count), normals(3, count);
  Eigen::VectorXd weights(count);
  std::vector<Correspondence> planes;
  for (Eigen::Index i = 0; i < count; ++i) {
    x.col(i) = Eigen::Vector3d(normal(rng), normal(rng), normal(rng)) * 50.0;
    y.col(i) = x.col(i) + Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
    normals.col(i) = Eigen::Vector3d(normal(rng), normal(rng), normal(rng)) * 2.0;
    weights(i) = std::pow(10.0, 3.0 * normal(rng));
    // weight / |n|^2 gives the same term with the normal normalised.
    planes.push_back(Correspondence::pointToPlane(x.col(i), y.col(i), normals.col(i),
                                                  weights(i) * normals.col(i).squaredNorm()));
  }
  QuadraticFormAccumulator batch(Eigen::Vector3d(1.0, 2.0, 3.0), Eigen::Vector3d(-1.0, 0.0, 2.0));
  batch.addPointToPlanes(x, y, normals, weights);
  const QuadraticForm form = batch.form();
  EXPECT_LE(worstBoundRatio(form, formInLongDouble(planes, form)), 1.0L);
}

// The line metric I - d d^T as the accumulator forms it, e1 e1^T + e2 e2^T from the direction
// normalised in double, against the exact projector of the given direction: within
// gamma_kLineBasisRoundings an entry, as docs/certificate.md derives.
TEST(FormErrorBound, LineBasisIsWithinItsStatedError) {
  std::mt19937_64 rng(42);
  std::normal_distribution<double> normal;
  long double worst = 0.0L;
  for (int trial = 0; trial < 200000; ++trial) {
    Eigen::Vector3d d(normal(rng), normal(rng), normal(rng));
    if (trial % 3 == 0) d(trial % 2) *= 1e-13;  // near an axis: the other branch of the basis
    const Eigen::Vector3d unit = d.normalized();
    const Eigen::Vector3d e1 = unit.unitOrthogonal();
    const Eigen::Vector3d e2 = unit.cross(e1);
    const Vector3l dl = d.cast<long double>();
    const Matrix3l exact = Matrix3l::Identity() - dl * dl.transpose() / dl.squaredNorm();
    const Matrix3l formed = e1.cast<long double>() * e1.cast<long double>().transpose() +
                            e2.cast<long double>() * e2.cast<long double>().transpose();
    worst = std::max(worst, (formed - exact).cwiseAbs().maxCoeff());
  }
  EXPECT_LE(worst, rounding::gamma<double>(rounding::kLineBasisRoundings));
  // The stated error is a bound, several times the worst seen.
  EXPECT_GE(worst, rounding::gamma<double>(1) / 4);
}

// A symmetric matrix with the given spectrum in a random basis, in long double.
Matrix13l withSpectrum(const Eigen::Matrix<long double, 13, 1>& spectrum, std::mt19937_64& rng) {
  std::normal_distribution<double> normal;
  Matrix13l G;
  for (int j = 0; j < 13; ++j) {
    for (int k = 0; k < 13; ++k) G(j, k) = normal(rng);
  }
  const Eigen::HouseholderQR<Matrix13l> qr(G);
  const Matrix13l V = qr.householderQ();
  return V * spectrum.asDiagonal() * V.transpose();
}

TEST(ProvedPositiveSemidefinite, RefusesATinyNegativeEigenvalue) {
  std::mt19937_64 rng(43);
  const Eigen::Matrix<long double, 13, 1> zero_shift = Eigen::Matrix<long double, 13, 1>::Zero();
  for (int trial = 0; trial < 50; ++trial) {
    Eigen::Matrix<long double, 13, 1> spectrum;
    for (int j = 0; j < 13; ++j) spectrum(j) = std::pow(10.0L, -static_cast<long double>(j % 6));
    // Below the eigenvalue margin of 160 eps_ld ||G|| that an eigensolver's check would allow.
    spectrum(trial % 13) = -1e-18L;
    EXPECT_FALSE(provedPositiveSemidefinite(withSpectrum(spectrum, rng), zero_shift));
    // Definite with room above Cholesky's backward error: proved.
    spectrum(trial % 13) = 1e-12L;
    EXPECT_TRUE(provedPositiveSemidefinite(withSpectrum(spectrum, rng), zero_shift));
    // The same, but with a shift larger than the smallest eigenvalue asked for: refused.
    EXPECT_FALSE(provedPositiveSemidefinite(withSpectrum(spectrum, rng),
                                            Eigen::Matrix<long double, 13, 1>::Constant(2e-12L)));
  }
}

// Multipliers whose dual matrix Z has a negative eigenvalue that the caller does not admit
// (shift_estimate 0): the proof must fail, or give a bound no higher than gamma - 4 |lambda|.
TEST(ProvedLowerBound, AccountsForANegativeEigenvalueItIsNotTold) {
  std::mt19937_64 rng(44);
  SyntheticSettings settings;
  settings.mix = {3, 2, 4};
  settings.sigma = 0.2;
  const SyntheticProblem problem = generateProblem(settings, rng);
  const QuadraticForm form = buildQuadraticForm(problem.correspondences);
  const MarginalForm marginal = marginalizeTranslation(form, 1e-10);
  const std::vector<SparseSymmetricMatrix> constraints = [] {
    SdpProblem sdp = buildRelaxation(Matrix10d::Identity(), RelaxationType::kStrengthened);
    return sdp.A;
  }();
  // y = 0 but gamma: Z = Q - gamma e e^T, lambda_min(Z) = gamma0 - gamma for the gamma0 that
  // makes it singular; a gamma a little above it leaves a small negative eigenvalue.
  Eigen::VectorXd y = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(constraints.size()));
  const Eigen::Matrix<long double, 10, 10> Q = marginal.Q.cast<long double>();
  const long double q99 = Q(9, 9);
  const long double schur =
      q99 - Q.block<1, 9>(9, 0) * Q.topLeftCorner<9, 9>().inverse() * Q.block<9, 1>(0, 9);
  // 1e-18 is below 160 u' ||Z||, a first-order allowance for an eigensolver's rounding: the
  // proof must refuse what such an allowance would let through.
  for (const long double excess : {1e-3L, 1e-9L, 1e-15L, 1e-18L}) {
    const long double gamma = schur + excess * marginal.Q.norm();
    y(y.size() - 1) = static_cast<double>(gamma);
    Eigen::Matrix<long double, 10, 10> Z = Q;
    Z(9, 9) -= static_cast<long double>(y(y.size() - 1));
    const long double lambda =
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix<long double, 10, 10>>(Z).eigenvalues()(0);
    ASSERT_LT(lambda, 0.0L);
    const long double bound = provedLowerBound(form, marginal, constraints, y, 0.0L);
    EXPECT_LE(bound, static_cast<long double>(y(y.size() - 1)) + 4.0L * lambda);
    // Told the truth, the proof succeeds with about that bound.
    const long double told = provedLowerBound(form, marginal, constraints, y, -lambda);
    EXPECT_LE(told, static_cast<long double>(y(y.size() - 1)) + 4.0L * lambda);
    EXPECT_GE(told, static_cast<long double>(y(y.size() - 1)) + 4.0L * lambda -
                        1e-10L * marginal.Q.norm());
  }
}

// The proved cost is at least the pose's exact cost (here in long double from the raw data,
// without the form), and the bound at most the cheapest local minimum an independent local
// search finds.
TEST(Certificate, CostIsAnUpperBoundAndTheBoundALowerBound) {
  std::mt19937_64 rng(45);
  std::uniform_real_distribution<double> sigma_exponent(-9.0, 1.0);
  int certified = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const std::vector<Correspondence> terms =
        trial % 2 == 0
            ? hardProblem(rng, 8 + trial % 30, trial % 4 == 0 ? 1e5 : 0.0)
            : generateProblem({randomMix(7 + trial % 20, rng), std::pow(10.0, sigma_exponent(rng))},
                              rng)
                  .correspondences;
    const RegistrationResult result = solve(terms);
    if (result.status == RegistrationStatus::kInvalidInput) continue;
    SCOPED_TRACE("trial " + std::to_string(trial));
    const CertificateCheck check = checkCertificate(terms, result);
    const long double upper = provedCostUpperBound(buildQuadraticForm(terms),
                                                   result.R_target_source, result.t_target_source);
    EXPECT_GE(upper, check.direct_cost);
    EXPECT_LE(result.lower_bound, result.cost);
    // Independent of the form: local minima of the cost straight from the data.
    const double oracle_cost = oracle::multiStartLocalSearch(terms, 8, rng).front().cost;
    EXPECT_LE(result.lower_bound, oracle_cost * (1.0 + 1e-13));
    EXPECT_GE(result.absolute_gap, result.cost - result.lower_bound);
    if (result.certified()) {
      ++certified;
      EXPECT_TRUE(check.bound_holds);
      EXPECT_NE(result.certified_by, CertifiedBy::kNone);
    } else {
      EXPECT_EQ(result.certified_by, CertifiedBy::kNone);
    }
  }
  EXPECT_GE(certified, 200);
}

// A form that declares more rounding than the certificate's floor leaves is not certified: the
// error bound is part of the proof, not decoration.
TEST(Certificate, IsRefusedWhenTheFormsDeclaredErrorIsTooLarge) {
  std::mt19937_64 rng(46);
  SyntheticSettings settings;
  settings.mix = {3, 3, 3};
  const SyntheticProblem problem = generateProblem(settings, rng);  // noise-free: floor decides
  QuadraticForm form = buildQuadraticForm(problem.correspondences);
  Registration registration;
  const RegistrationResult exact = registration.solve(form);
  ASSERT_TRUE(exact.certified()) << exact.message();
  EXPECT_EQ(exact.certified_by, CertifiedBy::kAbsoluteFloor);
  form.error.relative *= 1e4;
  const RegistrationResult loose = registration.solve(form);
  EXPECT_EQ(loose.status, RegistrationStatus::kNotCertified);
  EXPECT_LT(loose.lower_bound, exact.lower_bound);
  EXPECT_GT(loose.absolute_gap, exact.absolute_gap);
  form.error.relative /= 1e4;
  form.error.b.setConstant(1e-4 * std::sqrt(form.M.norm()));
  EXPECT_EQ(registration.solve(form).status, RegistrationStatus::kNotCertified);
}

}  // namespace
}  // namespace certreg
