#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "certreg/tools/correspondence_file.hpp"
#include "certreg/tools/synthetic.hpp"
#include "evaluation.hpp"
#include "soak.hpp"

namespace certreg::eval {
namespace {

int effectiveCountOf(const std::vector<Correspondence>& correspondences) {
  int count = 0;
  for (const Correspondence& c : correspondences) count += effectiveCount(c);
  return count;
}

TEST(Generator, MixAddsUpToTheRequestedEffectiveCount) {
  std::mt19937_64 rng(7);
  for (int m_hat = 1; m_hat <= 40; ++m_hat) {
    for (int draw = 0; draw < 20; ++draw) {
      const PrimitiveMix mix = randomMix(m_hat, rng);
      EXPECT_EQ(3 * mix.points + 2 * mix.lines + mix.planes, m_hat);
      SyntheticSettings settings;
      settings.mix = mix;
      const SyntheticProblem problem = generateProblem(settings, rng);
      EXPECT_EQ(problem.correspondences.size(),
                static_cast<std::size_t>(mix.points + mix.lines + mix.planes));
      EXPECT_EQ(effectiveCountOf(problem.correspondences), m_hat);
    }
  }
}

TEST(Generator, EvalProblemsHaveTheCellsEffectiveCountAndAreReproducible) {
  Registration reference;
  for (int m_hat = 7; m_hat <= 15; ++m_hat) {
    const Problem problem = makeSyntheticProblem(m_hat, 0.5, 2, 3, 99, reference);
    EXPECT_EQ(problem.m_hat, m_hat);
    EXPECT_EQ(effectiveCountOf(problem.correspondences), m_hat);
    const Problem again = makeSyntheticProblem(m_hat, 0.5, 2, 3, 99, reference);
    ASSERT_EQ(again.correspondences.size(), problem.correspondences.size());
    for (std::size_t i = 0; i < problem.correspondences.size(); ++i) {
      EXPECT_EQ(again.correspondences[i].source_point, problem.correspondences[i].source_point);
    }
    // The kept draw is not degenerate.
    EXPECT_NE(reference.solve(problem.correspondences).status, RegistrationStatus::kDegenerate);
  }
}

TEST(Generator, NoiseHasTheRequestedStandardDeviation) {
  // Point correspondences: R x + t - y is exactly the noise, 3 coordinates of N(0, sigma^2).
  std::mt19937_64 rng(11);
  const double sigma = 0.7;
  double sum_squares = 0.0;
  int samples = 0;
  for (int trial = 0; trial < 200; ++trial) {
    SyntheticSettings settings;
    settings.mix.points = 10;
    settings.mix.planes = 5;
    settings.sigma = sigma;
    const SyntheticProblem problem = generateProblem(settings, rng);
    for (const Correspondence& c : problem.correspondences) {
      const Eigen::Vector3d residual =
          problem.R_target_source * c.source_point + problem.t_target_source - c.target_point;
      if (c.type == PrimitiveType::kPoint) {
        sum_squares += residual.squaredNorm();
        samples += 3;
      } else {  // the distance to the plane is one coordinate of the noise
        sum_squares += std::pow(c.target_direction.dot(residual), 2);
        samples += 1;
      }
    }
  }
  // 7000 samples: one standard error of the estimate is 0.85% of sigma, so 4% is about five.
  EXPECT_NEAR(std::sqrt(sum_squares / samples), sigma, 0.04 * sigma);
}

TEST(Generator, TruePoseHasZeroCostWithoutNoise) {
  std::mt19937_64 rng(5);
  for (int trial = 0; trial < 50; ++trial) {
    SyntheticSettings settings;
    settings.mix = randomMix(12, rng);
    const SyntheticProblem problem = generateProblem(settings, rng);
    double cost = 0.0;
    for (const Correspondence& c : problem.correspondences) {
      cost += squaredDistance(c, problem.R_target_source, problem.t_target_source);
    }
    // Coordinates are about 20 in size: rounding leaves squared distances near 1e-28.
    EXPECT_LT(cost, 1e-24);
  }
}

TEST(Generator, SubsetsHaveTheRequestedEffectiveCountAndComeFromTheFile) {
  std::mt19937_64 rng(3);
  SyntheticSettings settings;
  settings.mix = {10, 12, 27};  // the Space Station's mix
  settings.sigma = 0.01;
  const std::vector<Correspondence> all = generateProblem(settings, rng).correspondences;
  Registration reference;
  for (int m_hat = 7; m_hat <= 15; ++m_hat) {
    const Problem problem = makeSubsetProblem(all, m_hat, 0, 17, reference);
    EXPECT_EQ(effectiveCountOf(problem.correspondences), m_hat);
    std::set<const Correspondence*> used;
    for (const Correspondence& c : problem.correspondences) {
      const Correspondence* match = nullptr;
      for (const Correspondence& candidate : all) {
        if (candidate.source_point == c.source_point) match = &candidate;
      }
      ASSERT_NE(match, nullptr);
      EXPECT_TRUE(used.insert(match).second) << "a correspondence drawn twice";
    }
  }
  EXPECT_TRUE(makeSubsetProblem(all, 1000, 0, 17, reference).correspondences.empty());
}

TEST(Evaluation, GapsAreMeasuredFromTheCertifiedOptimum) {
  Registration strengthened;
  RegistrationSettings olsson_settings;
  olsson_settings.relaxation = RelaxationType::kOlsson;
  Registration olsson(olsson_settings);
  const std::vector<Method> methods = {Method::kStrengthened, Method::kOlsson, Method::kLocal,
                                       Method::kLocalIdentity};
  int local_suboptimal = 0;
  for (int trial = 0; trial < 30; ++trial) {
    const Problem problem = makeSyntheticProblem(7, 1.0, 0, trial, 5, strengthened);
    const std::vector<Row> rows = evaluateProblem("test", problem, methods, strengthened, olsson);
    ASSERT_EQ(rows.size(), methods.size());
    ASSERT_TRUE(rows[0].certified);
    EXPECT_LE(std::abs(rows[0].gap), 1e-12 * rows[0].cost);  // f*: the lowest certified cost
    EXPECT_TRUE(rows[0].optimal);
    for (const Row& row : rows) {
      EXPECT_EQ(row.trial, trial);
      EXPECT_EQ(row.m_hat, 7);
      // No method beats a certified optimum; optimal means within the stated tolerance.
      EXPECT_GE(row.gap, -1e-9 * rows[0].cost);
      const double floor = kOptimalityFloor * buildQuadraticForm(problem.correspondences).M.norm();
      EXPECT_EQ(row.optimal, row.gap <= kOptimalityTolerance * rows[0].cost + floor);
      EXPECT_GT(row.time_us, 0.0);
    }
    EXPECT_FALSE(rows[2].certified);
    local_suboptimal += rows[2].optimal ? 0 : 1;
  }
  // At m_hat = 7 and sigma = 1 a local method misses the optimum often (about a third).
  EXPECT_GT(local_suboptimal, 0);
}

TEST(Evaluation, NoiseFreeOptimaAreOptimalDespiteRounding) {
  Registration strengthened;
  Registration olsson;
  for (int trial = 0; trial < 30; ++trial) {
    const Problem problem = makeSyntheticProblem(10, 0.0, 0, trial, 21, strengthened);
    const std::vector<Row> rows =
        evaluateProblem("t", problem, {Method::kStrengthened}, strengthened, olsson);
    EXPECT_TRUE(rows[0].certified);
    EXPECT_TRUE(rows[0].optimal);
  }
}

TEST(Evaluation, ReferenceSolveGivesTheOptimumWhenStrengthenedIsNotRun) {
  Registration strengthened;
  Registration olsson;
  const Problem problem = makeSyntheticProblem(9, 0.3, 0, 0, 8, strengthened);
  const std::vector<Row> with =
      evaluateProblem("t", problem, {Method::kStrengthened, Method::kLocal}, strengthened, olsson);
  const std::vector<Row> without =
      evaluateProblem("t", problem, {Method::kLocal}, strengthened, olsson);
  ASSERT_EQ(without.size(), 1u);
  EXPECT_DOUBLE_EQ(without[0].gap, with[1].gap);
  EXPECT_EQ(without[0].optimal, with[1].optimal);
}

TEST(Evaluation, JobsComeBackInOrderWhateverTheThreadCount) {
  auto job = [](std::size_t index, int) {
    Row row;
    row.trial = static_cast<int>(index);
    return std::vector<Row>{row, row};
  };
  std::size_t last_done = 0;
  for (const int threads : {1, 3}) {
    const std::vector<Row> rows =
        runJobs(50, threads, job, [&](std::size_t done, std::size_t) { last_done = done; });
    ASSERT_EQ(rows.size(), 100u);
    for (std::size_t i = 0; i < rows.size(); ++i) EXPECT_EQ(rows[i].trial, static_cast<int>(i / 2));
    EXPECT_EQ(last_done, 50u);
  }
}

TEST(Evaluation, CsvHasTheContractedColumnsAndZeroOneFlags) {
  Row row;
  row.experiment = "synthetic";
  row.m_hat = 7;
  row.sigma = 0.5;
  row.trial = 4;
  row.method = Method::kOlsson;
  row.cost = 1.25;
  row.optimal = true;
  row.certified = false;
  row.gap = 0.0;
  row.time_us = 12.5;
  row.status = RegistrationStatus::kNotCertified;
  std::ostringstream out;
  writeCsv(out, {row});
  EXPECT_EQ(out.str(),
            "experiment,mhat,sigma,trial,method,cost,optimal,certified,gap,time_us,status\n"
            "synthetic,7,0.5,4,olsson,1.25,1,0,0,12.5,not_certified\n");
}

TEST(Soak, AShortRunHasNoFalseCertificatesInAnyCorner) {
  const soak::Report report = soak::run(7, 700, 2, 4, false);
  EXPECT_EQ(report.problems, 700u);
  EXPECT_EQ(report.false_certificates, 0u);
  EXPECT_EQ(report.invalid_poses, 0u);
  for (const std::string& failure : report.failures) ADD_FAILURE() << failure;
  for (int corner = 0; corner < soak::kCornerCount; ++corner) {
    std::size_t problems = 0;
    for (const std::size_t count : report.by_corner[static_cast<std::size_t>(corner)]) {
      problems += count;
    }
    EXPECT_EQ(problems, 100u) << soak::toString(static_cast<soak::Corner>(corner));
  }
  EXPECT_GT(report.by_status[static_cast<std::size_t>(RegistrationStatus::kCertified)], 550u);
}

TEST(Soak, SeparateRegistrationsInThreadsGiveTheSerialAnswers) {
  std::vector<soak::Problem> problems;
  for (std::uint64_t i = 0; i < 64; ++i) problems.push_back(soak::makeProblem(3, i));
  auto solveAll = [&](std::size_t begin, std::size_t step, std::vector<RegistrationResult>& out) {
    Registration registration;
    for (std::size_t k = begin; k < problems.size(); k += step) {
      out[k] = registration.solve(problems[k].correspondences);
    }
  };
  std::vector<RegistrationResult> serial(problems.size()), parallel(problems.size());
  solveAll(0, 1, serial);
  std::vector<std::thread> threads;
  for (std::size_t t = 0; t < 4; ++t) threads.emplace_back([&, t] { solveAll(t, 4, parallel); });
  for (std::thread& thread : threads) thread.join();
  for (std::size_t k = 0; k < problems.size(); ++k) {
    EXPECT_EQ(serial[k].status, parallel[k].status) << k;
    EXPECT_EQ(serial[k].R_target_source, parallel[k].R_target_source) << k;
    EXPECT_EQ(serial[k].lower_bound, parallel[k].lower_bound) << k;
  }
}

}  // namespace
}  // namespace certreg::eval
