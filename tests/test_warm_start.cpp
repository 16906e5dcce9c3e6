#include <gtest/gtest.h>

#include <random>

#include "certreg/registration.hpp"
#include "certreg/so3.hpp"
#include "certreg/tools/synthetic.hpp"
#include "certreg/tools/verify.hpp"

namespace certreg {
namespace {

// The next problem of a sequence: every target moved by up to `step` (ICP's new neighbours)
// and every weight scaled by a factor in [1 - step, 1 + step] (GNC's new weights).
std::vector<Correspondence> perturbed(const std::vector<Correspondence>& correspondences,
                                      double step, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::vector<Correspondence> next = correspondences;
  for (Correspondence& c : next) {
    c.target_point += step * Eigen::Vector3d(unit(rng), unit(rng), unit(rng));
    c.weight *= 1.0 + step * unit(rng);
  }
  return next;
}

void expectSameAnswer(const RegistrationResult& warm, const RegistrationResult& cold) {
  ASSERT_EQ(warm.status, cold.status) << warm.message() << " / " << cold.message();
  if (!cold.certified()) return;
  EXPECT_LE(geodesicAngle(warm.R_target_source, cold.R_target_source), 1e-7);
  EXPECT_LE((warm.t_target_source - cold.t_target_source).norm(),
            1e-7 * (1.0 + cold.t_target_source.norm()));
  EXPECT_NEAR(warm.cost, cold.cost, 1e-9 * cold.cost + 1e-12);
  EXPECT_LE(warm.lower_bound, warm.cost);
}

TEST(WarmStart, SequencesOfSimilarProblemsCertifyWarmWithTheColdAnswer) {
  std::mt19937_64 rng(41);
  Registration registration;
  int steps = 0, warm_steps = 0;
  for (int sequence = 0; sequence < 20; ++sequence) {
    SyntheticSettings settings;
    settings.mix = randomMix(7 + sequence % 14, rng);
    settings.sigma = sequence % 2 ? 0.1 : 1.0;
    std::vector<Correspondence> correspondences = generateProblem(settings, rng).correspondences;
    RegistrationResult previous = registration.solve(correspondences);
    for (int step = 0; step < 10; ++step) {
      SCOPED_TRACE("sequence " + std::to_string(sequence) + " step " + std::to_string(step));
      correspondences = perturbed(correspondences, 1e-3, rng);
      const RegistrationResult cold = registration.solve(correspondences);
      const RegistrationResult warm = registration.solve(correspondences, previous);
      expectSameAnswer(warm, cold);
      ++steps;
      if (warm.warm_started) {
        ++warm_steps;
        EXPECT_EQ(warm.iterations, 0);
        EXPECT_TRUE(warm.certified());
        EXPECT_TRUE(checkCertificate(correspondences, warm).bound_holds);
      } else {
        EXPECT_GT(warm.iterations, 0);
      }
      EXPECT_EQ(warm.multipliers.size(), cold.multipliers.size());
      previous = warm;
    }
  }
  // Small steps: nearly all certify from the previous multipliers.
  EXPECT_GE(warm_steps, steps * 9 / 10) << warm_steps << " of " << steps;
}

// A start from a distant problem (another rotation, other data) lands in no wrong certificate:
// the refined start is a local minimum at best, whose polished multipliers prove nothing.
TEST(WarmStart, UnrelatedStartsGiveTheColdAnswer) {
  std::mt19937_64 rng(42);
  Registration registration;
  for (int trial = 0; trial < 40; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    SyntheticSettings settings;
    settings.mix = randomMix(7 + trial % 5, rng);
    settings.sigma = 2.0;  // few, noisy correspondences: local minima abound
    const std::vector<Correspondence> other = generateProblem(settings, rng).correspondences;
    const std::vector<Correspondence> problem = generateProblem(settings, rng).correspondences;
    RegistrationResult previous = registration.solve(other);
    previous.R_target_source = randomRotation(rng);
    const RegistrationResult cold = registration.solve(problem);
    expectSameAnswer(registration.solve(problem, previous), cold);
  }
}

TEST(WarmStart, StartsWithoutUsableMultipliersSolveCold) {
  std::mt19937_64 rng(43);
  SyntheticSettings settings;
  settings.mix = {4, 2, 2};
  settings.sigma = 0.1;
  const std::vector<Correspondence> problem = generateProblem(settings, rng).correspondences;
  Registration registration;
  const RegistrationResult cold = registration.solve(problem);
  ASSERT_TRUE(cold.certified());
  ASSERT_EQ(cold.multipliers.size(), 21);  // 20 rotation constraints and gamma

  RegistrationSettings olsson_settings;
  olsson_settings.relaxation = RelaxationType::kOlsson;
  const RegistrationResult olsson = Registration(olsson_settings).solve(problem);
  EXPECT_EQ(olsson.multipliers.size(), 7);

  RegistrationResult no_multipliers = cold;
  no_multipliers.multipliers.resize(0);
  RegistrationResult not_finite = cold;
  not_finite.multipliers(3) = std::numeric_limits<double>::quiet_NaN();
  for (const RegistrationResult& previous : {olsson, no_multipliers, not_finite}) {
    const RegistrationResult result = registration.solve(problem, previous);
    EXPECT_FALSE(result.warm_started);
    expectSameAnswer(result, cold);
  }
  const RegistrationResult again = registration.solve(problem, cold);
  EXPECT_TRUE(again.warm_started);
  expectSameAnswer(again, cold);
}

TEST(WarmStart, InvalidInputStaysInvalid) {
  Registration registration;
  const RegistrationResult result = registration.solve(std::vector<Correspondence>{}, {});
  EXPECT_EQ(result.status, RegistrationStatus::kInvalidInput);
  EXPECT_FALSE(result.warm_started);
}

}  // namespace
}  // namespace certreg
