#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <filesystem>
#include <random>

#include "certreg/posegraph/g2o_file.hpp"
#include "certreg/posegraph/pose_graph_solver.hpp"
#include "posegraph/data_matrix.hpp"
#include "posegraph/staircase.hpp"
#include "posegraph/translation_elimination.hpp"

namespace certreg {
namespace {

Eigen::Matrix3d randomRotation(std::mt19937_64& rng) {
  std::normal_distribution<double> normal;
  return Eigen::Quaterniond(normal(rng), normal(rng), normal(rng), normal(rng))
      .normalized()
      .toRotationMatrix();
}

double angleBetween(const Eigen::Matrix3d& A, const Eigen::Matrix3d& B) {
  return Eigen::AngleAxisd(A.transpose() * B).angle();
}

struct Problem {
  std::vector<Pose> truth;  // pose 0 at the identity
  PoseGraph graph;
};

// A loop of poses around a circle with chords, measured with rotation noise of `noise`
// radians and translation noise of `noise` units (per axis, Gaussian).
Problem loopProblem(std::size_t count, double noise, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal;
  Problem problem;
  problem.truth.resize(count);
  for (std::size_t k = 1; k < count; ++k) {
    const double angle = 2.0 * M_PI * static_cast<double>(k) / static_cast<double>(count);
    problem.truth[k].R = randomRotation(rng);
    problem.truth[k].t =
        Eigen::Vector3d(10.0 * std::cos(angle) - 10.0, 10.0 * std::sin(angle), normal(rng));
  }
  problem.graph.pose_count = count;
  auto measure = [&](std::size_t i, std::size_t j) {
    const Pose& a = problem.truth[i];
    const Pose& b = problem.truth[j];
    PoseGraphEdge edge;
    edge.i = i;
    edge.j = j;
    const Eigen::Vector3d w(normal(rng), normal(rng), normal(rng));
    edge.R_ij =
        a.R.transpose() * b.R * Eigen::AngleAxisd(noise * w.norm(), w.normalized()).matrix();
    edge.t_ij = a.R.transpose() * (b.t - a.t) +
                noise * Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
    edge.kappa = 10.0;
    edge.tau = 2.0;
    problem.graph.edges.push_back(edge);
  };
  for (std::size_t k = 0; k < count; ++k) measure(k, (k + 1) % count);
  for (std::size_t k = 0; k + 3 < count; k += 3) measure(k, k + 3);
  return problem;
}

TEST(PoseGraphSolver, NoiseFreeGraphRecoversThePosesCertified) {
  const Problem problem = loopProblem(8, 0.0, 1);
  const PoseGraphResult result = solvePoseGraph(problem.graph);
  ASSERT_EQ(result.status, PoseGraphStatus::kCertified) << result.reason;
  EXPECT_LT(result.cost, 1e-18);
  ASSERT_EQ(result.poses.size(), 8u);
  for (std::size_t k = 0; k < 8; ++k) {
    EXPECT_LT(angleBetween(result.poses[k].R, problem.truth[k].R), 1e-8) << k;
    EXPECT_LT((result.poses[k].t - problem.truth[k].t).norm(), 1e-8) << k;
  }
  EXPECT_LE(result.lower_bound, result.cost);
}

TEST(PoseGraphSolver, NoisyGraphsAreCertifiedBelowTheTruthsCost) {
  for (std::uint64_t seed = 2; seed < 8; ++seed) {
    const Problem problem = loopProblem(12, 0.05, seed);
    const PoseGraphResult result = solvePoseGraph(problem.graph);
    ASSERT_EQ(result.status, PoseGraphStatus::kCertified) << seed << ": " << result.reason;
    // The certified optimum costs no more than the truth, the bound no more than either.
    const double truth_cost = poseGraphCost(problem.graph, problem.truth);
    EXPECT_LE(result.cost, truth_cost * (1.0 + 1e-12)) << seed;
    EXPECT_LE(result.lower_bound, result.cost) << seed;
    EXPECT_LE(result.relative_gap, 1e-6) << seed;
    EXPECT_NEAR(result.cost, poseGraphCost(problem.graph, result.poses), 1e-12 * result.cost);
    // Near the truth at this noise.
    for (std::size_t k = 0; k < 12; ++k) {
      EXPECT_LT(angleBetween(result.poses[k].R, problem.truth[k].R), 0.2) << seed << ", " << k;
    }
  }
}

TEST(PoseGraphSolver, StaircaseClimbsFromRankThreeToTheSameOptimum) {
  // From random rotations at rank 3 (O(3)^n) on very noisy loops the trust region can stop at
  // a saddle; the staircase then climbs, and every start ends at the same certified optimum.
  int climbed = 0;
  for (std::uint64_t seed = 20; seed < 30; ++seed) {
    const Problem problem = loopProblem(10, 0.6, seed);
    const RotationForm form =
        eliminateTranslations(dataMatrixTerms(problem.graph, DataMatrixTerms::kValues), 10);
    ASSERT_TRUE(form.valid);
    StaircaseSettings settings;
    settings.gradient_tolerance = 1e-10 * form.Q.norm();
    settings.eigenvalue_tolerance = 1e-9 * form.Q.norm();
    settings.max_rank = 12;
    const StaircaseSolution reference =
        riemannianStaircase(form.Q, chordalRotations(form.Q), settings);
    std::mt19937_64 rng(seed);
    Eigen::MatrixXd start(3, 30);
    for (int i = 0; i < 10; ++i) start.middleCols<3>(3 * i) = randomRotation(rng);
    settings.initial_rank = 3;
    const StaircaseSolution climb = riemannianStaircase(form.Q, start, settings);
    ASSERT_TRUE(reference.converged) << seed;
    ASSERT_TRUE(climb.converged) << seed;
    const double optimum = (reference.Y * form.Q * reference.Y.transpose()).trace();
    EXPECT_NEAR((climb.Y * form.Q * climb.Y.transpose()).trace(), optimum, 1e-8 * optimum) << seed;
    climbed += climb.rank > 3;
  }
  EXPECT_GT(climbed, 0);  // the escape was exercised
}

TEST(PoseGraphSolver, RejectsGraphsItCannotSolve) {
  Problem problem = loopProblem(6, 0.01, 9);
  problem.graph.edges[0].kappa = -1.0;
  PoseGraphResult result = solvePoseGraph(problem.graph);
  EXPECT_EQ(result.status, PoseGraphStatus::kInvalidInput);
  EXPECT_EQ(result.reason, "edge 0: negative weight");
  PoseGraphSettings settings;
  settings.max_poses = 5;
  result = solvePoseGraph(loopProblem(6, 0.01, 9).graph, settings);
  EXPECT_EQ(result.status, PoseGraphStatus::kInvalidInput);
  EXPECT_EQ(result.reason, "6 poses: the dense solver takes at most 5");
}

TEST(PoseGraphSolver, CertifiesTheSmallBenchmarkGraphs) {
  const std::filesystem::path folder = std::filesystem::path(CERTREG_SHARED_DATA_DIR) / "posegraph";
  if (!std::filesystem::is_directory(folder)) {
    GTEST_SKIP() << "no pose graphs at " << folder << " (the shared data folder is absent)";
  }
  // Golden values: SE-Sync's optimal poses (its C++ release, default options) evaluated in
  // this objective (quaternions normalised), which it meets to its own tolerance.
  const std::pair<const char*, double> graphs[] = {{"tinyGrid3D.g2o", 18.5193664617138},
                                                   {"smallGrid3D.g2o", 1025.39805563314}};
  for (const auto& [name, se_sync_cost] : graphs) {
    const G2oFile file = readG2oFile((folder / name).string());
    ASSERT_TRUE(file.ok()) << describeError(name, file);
    const PoseGraphResult result = solvePoseGraph(file.graph);
    ASSERT_EQ(result.status, PoseGraphStatus::kCertified) << name << ": " << result.reason;
    EXPECT_LE(result.cost, se_sync_cost) << name;
    EXPECT_NEAR(result.cost, se_sync_cost, 1e-8 * se_sync_cost) << name;
    EXPECT_LE(result.lower_bound, result.cost) << name;
    EXPECT_LE(result.cost, poseGraphCost(file.graph, file.initial_poses)) << name;
  }
}

}  // namespace
}  // namespace certreg
