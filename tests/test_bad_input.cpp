#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "certreg/registration.hpp"
#include "certreg/tools/synthetic.hpp"

namespace certreg {
namespace {

std::vector<Correspondence> validProblem() {
  std::mt19937_64 rng(21);
  SyntheticSettings settings;
  settings.mix = {2, 2, 3};
  settings.sigma = 0.1;
  return generateProblem(settings, rng).correspondences;
}

void expectInvalid(const std::vector<Correspondence>& correspondences, const std::string& message) {
  const RegistrationResult result = solve(correspondences);
  EXPECT_EQ(result.status, RegistrationStatus::kInvalidInput);
  EXPECT_EQ(result.message(), message);
  EXPECT_FALSE(result.certified());
  // Nothing was evaluated: no cost, bound or gap that a caller could take for a measurement.
  EXPECT_TRUE(std::isnan(result.cost));
  EXPECT_TRUE(std::isnan(result.lower_bound));
  EXPECT_TRUE(std::isnan(result.relative_gap));
}

TEST(BadInput, Empty) { expectInvalid({}, "no correspondences"); }

TEST(BadInput, NaNCoordinate) {
  auto correspondences = validProblem();
  correspondences[3].source_point.y() = std::numeric_limits<double>::quiet_NaN();
  expectInvalid(correspondences, "correspondence 3: non-finite value");
}

TEST(BadInput, InfiniteTargetAndNaNNormalAndWeight) {
  auto correspondences = validProblem();
  correspondences[1].target_point.x() = std::numeric_limits<double>::infinity();
  expectInvalid(correspondences, "correspondence 1: non-finite value");
  correspondences = validProblem();
  correspondences[6].target_direction.z() = std::numeric_limits<double>::quiet_NaN();
  expectInvalid(correspondences, "correspondence 6: non-finite value");
  correspondences = validProblem();
  correspondences[0].weight = std::numeric_limits<double>::infinity();
  expectInvalid(correspondences, "correspondence 0: non-finite value");
}

TEST(BadInput, ZeroNormalAndZeroDirection) {
  auto correspondences = validProblem();  // 2 points, 2 lines, 3 planes
  correspondences[5].target_direction.setZero();
  expectInvalid(correspondences, "correspondence 5: zero plane normal");
  correspondences = validProblem();
  correspondences[2].target_direction.setZero();
  expectInvalid(correspondences, "correspondence 2: zero line direction");
}

TEST(BadInput, NegativeWeight) {
  auto correspondences = validProblem();
  correspondences[4].weight = -1e-3;
  expectInvalid(correspondences, "correspondence 4: negative weight");
}

TEST(BadInput, BadInformationMatrices) {
  auto correspondences = validProblem();
  Eigen::Matrix3d indefinite = Eigen::Matrix3d::Identity();
  indefinite(2, 2) = -1.0;
  correspondences.push_back(Correspondence::withInformation(Eigen::Vector3d::Zero(),
                                                            Eigen::Vector3d::Ones(), indefinite));
  expectInvalid(correspondences,
                "correspondence 7: information matrix is not positive semidefinite");
  Eigen::Matrix3d asymmetric = Eigen::Matrix3d::Identity();
  asymmetric(0, 1) = 0.5;
  correspondences.back().information = asymmetric;
  expectInvalid(correspondences, "correspondence 7: information matrix is not symmetric");
}

TEST(BadInput, SquaresThatOverflow) {
  auto correspondences = validProblem();
  correspondences[0].source_point *= 1e200;
  expectInvalid(correspondences, "values too large: squared distances overflow double precision");
}

TEST(BadInput, TooFewCorrespondences) {
  std::vector<Correspondence> correspondences = {
      Correspondence::pointToPoint(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 0, 0)),
      Correspondence::pointToPoint(Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(2, 0, 0))};
  expectInvalid(correspondences,
                "too few correspondences: m_hat = 3 x 2 points + 2 x 0 lines + 0 planes = 6 (at "
                "least 7 needed)");
  // Each kind counted: one line and four planes.
  std::vector<Correspondence> mixed = {Correspondence::pointToLine(
      Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 0, 1))};
  for (int i = 0; i < 4; ++i) {
    mixed.push_back(Correspondence::pointToPlane(Eigen::Vector3d(i, 0, 0), Eigen::Vector3d(i, 1, 0),
                                                 Eigen::Vector3d(0, 1, 0)));
  }
  expectInvalid(mixed,
                "too few correspondences: m_hat = 3 x 0 points + 2 x 1 lines + 4 planes = 6 (at "
                "least 7 needed)");
  // Zero weights do not count.
  auto weighted = validProblem();
  for (Correspondence& c : weighted) c.weight = 0.0;
  expectInvalid(weighted,
                "too few correspondences: m_hat = 3 x 0 points + 2 x 0 lines + 0 planes = 0 (at "
                "least 7 needed)");
}

TEST(BadInput, DegenerateConfigurationsAreNeverCertified) {
  // Two distinct points and many coplanar planes sharing a normal: the pose is not fixed.
  std::vector<Correspondence> correspondences = {
      Correspondence::pointToPoint(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 0, 0)),
      Correspondence::pointToPoint(Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(2, 0, 0))};
  for (int i = 0; i < 5; ++i) {
    correspondences.push_back(Correspondence::pointToPlane(
        Eigen::Vector3d(i, 0, 0), Eigen::Vector3d(i + 1, 0, 0), Eigen::Vector3d::UnitZ()));
  }
  const RegistrationResult result = solve(correspondences);
  EXPECT_EQ(result.status, RegistrationStatus::kDegenerate) << result.message();
}

}  // namespace
}  // namespace certreg
