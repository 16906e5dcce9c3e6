#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <random>

#include "certreg/quadratic_form.hpp"
#include "certreg/synthetic.hpp"
#include "oracle.hpp"

namespace certreg {
namespace {

std::vector<Correspondence> mixedProblem(std::mt19937_64& rng, double shift) {
  SyntheticSettings settings;
  settings.mix = {4, 3, 5};
  settings.sigma = 0.5;
  std::vector<Correspondence> correspondences = generateProblem(settings, rng).correspondences;
  std::uniform_real_distribution<double> weight(0.1, 5.0);
  const Eigen::Matrix3d G = randomRotation(rng) * Eigen::Vector3d(1.0, 0.5, 0.1).asDiagonal();
  correspondences.push_back(Correspondence::withInformation(
      Eigen::Vector3d(1.0, -2.0, 0.5), Eigen::Vector3d(0.3, 0.2, -1.0), G * G.transpose(), 2.0));
  for (Correspondence& c : correspondences) {
    c.weight *= weight(rng);
    c.source_point.array() += shift;
    c.target_point.array() -= shift;
    if (c.type != PrimitiveType::kPoint) c.target_direction *= 3.0;  // non-unit on purpose
  }
  return correspondences;
}

TEST(QuadraticForm, ReproducesSummedSquaredDistances) {
  std::mt19937_64 rng(1);
  for (int trial = 0; trial < 20; ++trial) {
    const std::vector<Correspondence> correspondences = mixedProblem(rng, 0.0);
    const QuadraticForm form = buildQuadraticForm(correspondences);
    for (int pose = 0; pose < 5; ++pose) {
      const Eigen::Matrix3d R = randomRotation(rng);
      const Eigen::Vector3d t = 10.0 * Eigen::Vector3d::Random();
      const double direct = oracle::directCost(correspondences, R, t);
      EXPECT_NEAR(form.cost(R, t), direct, 1e-11 * direct);
    }
  }
}

TEST(QuadraticForm, IsSymmetricPositiveSemidefinite) {
  std::mt19937_64 rng(2);
  const QuadraticForm form = buildQuadraticForm(mixedProblem(rng, 0.0));
  EXPECT_LE((form.M - form.M.transpose()).cwiseAbs().maxCoeff(), 1e-12 * form.M.norm());
  const Eigen::SelfAdjointEigenSolver<Matrix13d> eigen(form.M);
  EXPECT_GE(eigen.eigenvalues()(0), -1e-12 * form.M.norm());
}

TEST(QuadraticForm, CountsEffectiveCorrespondences) {
  std::mt19937_64 rng(3);
  SyntheticSettings settings;
  settings.mix = {2, 3, 4};
  const QuadraticForm form = buildQuadraticForm(generateProblem(settings, rng).correspondences);
  EXPECT_EQ(form.effective_count, 3 * 2 + 2 * 3 + 4);
}

TEST(Marginalization, OptimalTranslationMinimisesTheCost) {
  std::mt19937_64 rng(4);
  const std::vector<Correspondence> correspondences = mixedProblem(rng, 0.0);
  const QuadraticForm form = buildQuadraticForm(correspondences);
  const MarginalForm marginal = marginalizeTranslation(form, 1e-10);
  ASSERT_TRUE(marginal.translation_observable);
  for (int pose = 0; pose < 5; ++pose) {
    const Eigen::Matrix3d R = randomRotation(rng);
    const Eigen::Vector3d t = optimalTranslation(form, marginal, R);
    const Vector10d r = homogeneousRotation(R);
    const double direct = oracle::directCost(correspondences, R, t);
    EXPECT_NEAR(r.dot(marginal.Q * r), direct, 1e-10 * direct);  // eq. 11
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d dt = 1e-3 * Eigen::Vector3d::Unit(k);
      EXPECT_GT(oracle::directCost(correspondences, R, t + dt), direct);
      EXPECT_GT(oracle::directCost(correspondences, R, t - dt), direct);
    }
  }
}

TEST(Marginalization, CentringMakesQInvariantToAFarShift) {
  // The same problem 1e5 away from the origin: Q is exactly shift invariant, and the centred
  // accumulation keeps it so numerically.
  std::mt19937_64 rng_near(5);
  std::mt19937_64 rng_far(5);
  const MarginalForm near =
      marginalizeTranslation(buildQuadraticForm(mixedProblem(rng_near, 0.0)), 1e-10);
  const MarginalForm far =
      marginalizeTranslation(buildQuadraticForm(mixedProblem(rng_far, 1e5)), 1e-10);
  EXPECT_LE((near.Q - far.Q).norm(), 1e-9 * near.Q.norm());
}

TEST(Marginalization, ParallelPlanesLeaveTranslationUnobservable) {
  std::vector<Correspondence> correspondences;
  correspondences.reserve(10);
  for (int i = 0; i < 10; ++i) {
    correspondences.push_back(Correspondence::pointToPlane(
        Eigen::Vector3d::Random(), Eigen::Vector3d::Random(), Eigen::Vector3d::UnitZ()));
  }
  EXPECT_FALSE(
      marginalizeTranslation(buildQuadraticForm(correspondences), 1e-10).translation_observable);
}

}  // namespace
}  // namespace certreg
