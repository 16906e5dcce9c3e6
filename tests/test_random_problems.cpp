#include <gtest/gtest.h>

#include <random>

#include "certreg/registration.hpp"
#include "certreg/so3.hpp"
#include "certreg/tools/synthetic.hpp"
#include "oracle.hpp"

namespace certreg {
namespace {

struct Scenario {
  int m_hat;
  double sigma;
  bool weighted;
  double shift;  // data moved this far from the origin
};

// Every problem certified at a cost no higher than an independent multi-start local search,
// except problems reported degenerate, for which the search must find distinct rotations at
// the same cost.
void checkScenario(const Scenario& scenario, int problems, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  Registration registration;
  for (int trial = 0; trial < problems; ++trial) {
    SyntheticSettings settings;
    settings.mix = randomMix(scenario.m_hat, rng);
    settings.sigma = scenario.sigma;
    SyntheticProblem problem = generateProblem(settings, rng);
    std::uniform_real_distribution<double> log_weight(-2.0, 2.0);
    for (Correspondence& c : problem.correspondences) {
      if (scenario.weighted) c.weight = std::pow(10.0, log_weight(rng));
      c.source_point.array() += scenario.shift;
      c.target_point.array() += 0.7 * scenario.shift;
    }
    const RegistrationResult result = registration.solve(problem.correspondences);
    const std::vector<oracle::LocalMinimum> minima =
        oracle::multiStartLocalSearch(problem.correspondences, 40, rng);
    const double oracle = minima.front().cost;
    const double tolerance = 1e-9 * oracle + 1e-12 * (1.0 + scenario.shift * scenario.shift);
    SCOPED_TRACE("m_hat " + std::to_string(scenario.m_hat) + " sigma " +
                 std::to_string(scenario.sigma) + " trial " + std::to_string(trial) + ": " +
                 toString(result.status) + " " + result.message());
    const double direct =
        oracle::directCost(problem.correspondences, result.R_target_source, result.t_target_source);
    EXPECT_NEAR(direct, result.cost,
                1e-8 * direct + 1e-10 * (1.0 + scenario.shift * scenario.shift));
    if (result.status == RegistrationStatus::kDegenerate) {
      bool distinct = false;
      for (const oracle::LocalMinimum& minimum : minima) {
        distinct = distinct || (minimum.cost <= oracle + 1e-6 * (1.0 + oracle) &&
                                geodesicAngle(minimum.R, result.R_target_source) > 1e-3);
      }
      EXPECT_TRUE(distinct) << "degenerate, but the oracle finds a unique optimum";
      continue;
    }
    EXPECT_EQ(result.status, RegistrationStatus::kCertified);
    EXPECT_LE(result.cost, oracle + tolerance);
    EXPECT_LE(result.lower_bound, result.cost);
    // The test that certified closed the proved gap, which covers the computed one.
    EXPECT_GE(result.absolute_gap, result.cost - result.lower_bound);
    const RegistrationSettings defaults;
    if (result.certified_by == CertifiedBy::kRelativeGap) {
      EXPECT_LE(result.relative_gap, defaults.certify_relative_gap);
    } else {
      EXPECT_EQ(result.certified_by, CertifiedBy::kAbsoluteFloor);
      const double q_norm = marginalizeTranslation(buildQuadraticForm(problem.correspondences),
                                                   defaults.translation_tolerance)
                                .Q.norm();
      EXPECT_LE(result.absolute_gap, defaults.certify_absolute_gap * q_norm);
    }
  }
}

TEST(RandomProblems, NearMinimalAcrossNoiseLevels) {
  for (double sigma : {0.0, 0.01, 0.1, 0.5, 1.0, 10.0, 100.0, 1000.0}) {
    checkScenario({7, sigma, false, 0.0}, 25, 100 + static_cast<std::uint64_t>(sigma * 10));
  }
}

TEST(RandomProblems, MoreCorrespondences) {
  for (int m_hat : {8, 10, 12, 15, 30, 60}) {
    checkScenario({m_hat, 0.5, false, 0.0}, 20, 200 + static_cast<std::uint64_t>(m_hat));
    checkScenario({m_hat, 5.0, false, 0.0}, 10, 300 + static_cast<std::uint64_t>(m_hat));
  }
}

TEST(RandomProblems, WeightedCorrespondences) {
  for (int m_hat : {7, 10, 15})
    checkScenario({m_hat, 0.3, true, 0.0}, 25, 400 + static_cast<std::uint64_t>(m_hat));
}

TEST(RandomProblems, DataFarFromTheOrigin) {
  for (int m_hat : {7, 10, 15}) {
    checkScenario({m_hat, 0.1, true, 1e5}, 20, 500 + static_cast<std::uint64_t>(m_hat));
  }
}

}  // namespace
}  // namespace certreg
