#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <filesystem>
#include <random>

#include "certreg/posegraph/g2o_file.hpp"
#include "certreg/posegraph/pairwise_edges.hpp"
#include "certreg/posegraph/pose_graph_solver.hpp"
#include "certreg/registration.hpp"
#include "certreg/tools/synthetic.hpp"
#include "posegraph/data_matrix.hpp"
#include "posegraph/rotation_problem.hpp"
#include "posegraph/staircase.hpp"

namespace certreg {
namespace {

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

double costAt(const RotationProblem& problem, const Eigen::MatrixXd& Y) {
  return (problem.times(Y).array() * Y.array()).sum();
}

class StaircaseClimb : public ::testing::TestWithParam<bool> {};

TEST_P(StaircaseClimb, FromRankThreeToTheSameOptimum) {
  // From random rotations at rank 3 (O(3)^n) on very noisy loops the trust region can stop at
  // a saddle; the staircase then climbs (the escape from the dense eigenvectors, or Lanczos on
  // the sparse form), and every start ends at the same certified optimum.
  const bool sparse = GetParam();
  int climbed = 0;
  for (std::uint64_t seed = 20; seed < 30; ++seed) {
    const Problem problem = loopProblem(10, 0.6, seed);
    const Eigen::SparseMatrix<double> M = poseGraphDataMatrix(problem.graph);
    const std::unique_ptr<RotationProblem> rotations =
        sparse ? sparseRotationProblem(problem.graph, M) : denseRotationProblem(M, 10);
    ASSERT_TRUE(rotations);
    StaircaseSettings settings;
    settings.gradient_tolerance = 1e-10 * rotations->scale();
    settings.eigenvalue_tolerance = 1e-9 * rotations->scale();
    settings.max_rank = 12;
    const StaircaseSolution reference =
        riemannianStaircase(*rotations, chordalRotations(*rotations), settings);
    std::mt19937_64 rng(seed);
    Eigen::MatrixXd start(3, 30);
    for (int i = 0; i < 10; ++i) start.middleCols<3>(3 * i) = randomRotation(rng);
    settings.initial_rank = 3;
    const StaircaseSolution climb = riemannianStaircase(*rotations, start, settings);
    ASSERT_TRUE(reference.converged) << seed;
    ASSERT_TRUE(climb.converged) << seed;
    const double optimum = costAt(*rotations, reference.Y);
    EXPECT_NEAR(costAt(*rotations, climb.Y), optimum, 1e-8 * optimum) << seed;
    climbed += climb.rank > 3;
  }
  EXPECT_GT(climbed, 0);  // the escape was exercised
}

INSTANTIATE_TEST_SUITE_P(DenseAndSparse, StaircaseClimb, ::testing::Bool(),
                         [](const ::testing::TestParamInfo<bool>& param_info) {
                           return param_info.param ? "Sparse" : "Dense";
                         });

TEST(PoseGraphSolver, DenseAndSparsePathsAgree) {
  // The sparse path (CHOLMOD, Lanczos, the a posteriori factor bound) against the dense one
  // (Q formed, Eigen) on the same graphs: the same optimum, both certified.
  for (std::uint64_t seed = 40; seed < 44; ++seed) {
    const Problem problem = loopProblem(60, 0.05 * static_cast<double>(seed - 39), seed);
    PoseGraphSettings dense, sparse;
    dense.dense_max_poses = 60;
    sparse.dense_max_poses = 0;
    const PoseGraphResult a = solvePoseGraph(problem.graph, dense);
    const PoseGraphResult b = solvePoseGraph(problem.graph, sparse);
    ASSERT_TRUE(a.certified()) << seed << ": " << a.reason;
    ASSERT_TRUE(b.certified()) << seed << ": " << b.reason;
    EXPECT_NEAR(a.cost, b.cost, 1e-9 * a.cost) << seed;
    EXPECT_LE(b.lower_bound, a.cost) << seed;
    EXPECT_LE(a.lower_bound, b.cost) << seed;
    EXPECT_LE(b.relative_gap, 1e-6) << seed;
    for (std::size_t k = 0; k < 60; ++k) {
      EXPECT_LT(angleBetween(a.poses[k].R, b.poses[k].R), 1e-6) << seed << " pose " << k;
      EXPECT_LT((a.poses[k].t - b.poses[k].t).norm(), 1e-6) << seed << " pose " << k;
    }
  }
}

TEST(PoseGraphSolver, RejectsGraphsItCannotSolve) {
  Problem problem = loopProblem(6, 0.01, 9);
  problem.graph.edges[0].kappa = -1.0;
  PoseGraphResult result = solvePoseGraph(problem.graph);
  EXPECT_EQ(result.status, PoseGraphStatus::kInvalidInput);
  EXPECT_EQ(result.reason, "edge 0: negative weight");
  problem.graph.edges[0].kappa = 1.0;
  problem.graph.edges[0].j = 6;
  result = solvePoseGraph(problem.graph);
  EXPECT_EQ(result.status, PoseGraphStatus::kInvalidInput);
  EXPECT_EQ(result.reason, "edge 0: pose index out of range (6 poses)");
}

TEST(PoseGraphSolver, CertifiesTheBenchmarkGraphsAtSESyncsOptimum) {
  const std::filesystem::path folder = std::filesystem::path(CERTREG_SHARED_DATA_DIR) / "posegraph";
  if (!std::filesystem::is_directory(folder)) {
    GTEST_SKIP() << "no pose graphs at " << folder << " (the shared data folder is absent)";
  }
  // Golden values: SE-Sync's optimal poses (its C++ release; default options for the two
  // grids, gradient tolerances 1e-9 and 1e-11 and the others tightened for the two large
  // graphs, whose defaults stop 1e-6 above the optimum) evaluated in this objective
  // (quaternions normalised). The two large graphs take the sparse path.
  const std::pair<const char*, double> graphs[] = {{"tinyGrid3D.g2o", 18.5193664617138},
                                                   {"smallGrid3D.g2o", 1025.39805563314},
                                                   {"sphere2500.g2o", 1687.00581428378},
                                                   {"parking-garage.g2o", 1.26252442782935}};
  for (const auto& [name, se_sync_cost] : graphs) {
    const G2oFile file = readG2oFile((folder / name).string());
    ASSERT_TRUE(file.ok()) << describeError(name, file);
    const PoseGraphResult result = solvePoseGraph(file.graph);
    ASSERT_EQ(result.status, PoseGraphStatus::kCertified) << name << ": " << result.reason;
    EXPECT_NEAR(result.cost, se_sync_cost, 1e-8 * se_sync_cost) << name;
    EXPECT_LE(result.lower_bound, se_sync_cost) << name;
    EXPECT_LE(result.relative_gap, 1e-6) << name;
    EXPECT_LE(result.cost, poseGraphCost(file.graph, file.initial_poses)) << name;
  }
}

TEST(PairwiseEdges, PointToPointFormGivesItsSecondMoments) {
  // For point-to-point terms the pairwise Hessian is (sum w x~ x~^T) kron I_3 exactly: Omega is
  // that sum, in the caller's frame (the form is centred on the centroids).
  std::mt19937_64 rng(31);
  std::normal_distribution<double> normal;
  const Eigen::Matrix3d R = randomRotation(rng);
  const Eigen::Vector3d t(2.0, -1.0, 0.5);
  std::vector<Correspondence> correspondences;
  Eigen::Matrix4d expected = Eigen::Matrix4d::Zero();
  for (int k = 0; k < 20; ++k) {
    const Eigen::Vector3d x =
        Eigen::Vector3d(3.0, 1.0, -2.0) + Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
    const double weight = 0.5 + 0.1 * k;
    correspondences.push_back(Correspondence::pointToPoint(
        x, R * x + t + 0.01 * Eigen::Vector3d(normal(rng), normal(rng), normal(rng)), weight));
    Eigen::Vector4d x_h;
    x_h << x, 1.0;
    expected += weight * x_h * x_h.transpose();
  }
  const QuadraticForm form = buildQuadraticForm(correspondences);
  const Eigen::Matrix4d omega = pairwiseWeightMatrix(form);
  EXPECT_LT((omega - expected).norm(), 1e-11 * expected.norm());
  const RegistrationResult result = Registration().solve(form);
  ASSERT_TRUE(result.certified());
  const PoseGraphEdge edge = pairwiseEdge(4, 7, result, form);
  EXPECT_EQ(edge.i, 4u);
  EXPECT_EQ(edge.j, 7u);
  EXPECT_EQ(edge.R_ij, result.R_target_source);
  EXPECT_EQ(edge.t_ij, result.t_target_source);
  // The edge's cost between poses T_i and T_j = T_i T: the pairwise cost's rise at T, exactly
  // for point-to-point terms up to the linear term, which vanishes along the optimum's rotation.
  PoseGraph graph;
  graph.pose_count = 8;
  graph.edges = {edge};
  std::vector<Pose> poses(8);
  poses[4].R = randomRotation(rng);
  poses[4].t = Eigen::Vector3d(1.0, 2.0, 3.0);
  const Eigen::Vector3d shift(0.1, -0.2, 0.05);
  poses[7].R = poses[4].R * result.R_target_source;
  poses[7].t = poses[4].t + poses[4].R * (result.t_target_source + shift);
  // Moving T's translation by `shift`: the pairwise cost rises by w |shift|^2 summed (the
  // optimal translation has no linear term), which Omega_33 |shift|^2 gives.
  const double rise = form.cost(result.R_target_source, result.t_target_source + shift) -
                      form.cost(result.R_target_source, result.t_target_source);
  EXPECT_NEAR(poseGraphCost(graph, poses), rise, 1e-9 * rise);
}

TEST(PairwiseEdges, MultiViewGraphFromCertifiedPairsBeatsChaining) {
  // Eight scans of one random point set at known poses around a loop; each scan's points seen
  // with noise. Certified point-to-point registrations of neighbours and a loop closure give
  // the edges; the certified graph's summed pose errors are below 0.7 times chaining's.
  std::mt19937_64 rng(47);
  std::normal_distribution<double> normal;
  const std::size_t scans = 16;
  std::vector<Eigen::Vector3d> world(30);
  for (Eigen::Vector3d& p : world) p = 3.0 * Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
  std::vector<Pose> truth(scans);
  for (std::size_t k = 1; k < scans; ++k) {
    truth[k].R = Eigen::AngleAxisd(0.2 * static_cast<double>(k), Eigen::Vector3d::UnitZ()) *
                 Eigen::AngleAxisd(0.1 * normal(rng), Eigen::Vector3d::UnitX()).matrix();
    truth[k].t = Eigen::Vector3d(normal(rng), normal(rng), 0.2 * normal(rng));
  }
  // Scan k's points in its own frame, x_k = T_k^-1 p with noise, observed afresh for each pair
  // (as different overlaps would be): the pairs' errors are independent, and chaining drifts.
  auto observe = [&](std::size_t k) {
    std::vector<Eigen::Vector3d> points;
    points.reserve(world.size());
    for (const Eigen::Vector3d& p : world) {
      points.emplace_back(truth[k].R.transpose() * (p - truth[k].t) +
                          0.1 * Eigen::Vector3d(normal(rng), normal(rng), normal(rng)));
    }
    return points;
  };
  PoseGraph graph;
  graph.pose_count = scans;
  std::vector<RegistrationResult> chain;
  Registration registration;
  auto addPair = [&](std::size_t target, std::size_t source) {
    const std::vector<Eigen::Vector3d> in_source = observe(source), in_target = observe(target);
    std::vector<Correspondence> correspondences;
    for (std::size_t m = 0; m < world.size(); ++m) {
      correspondences.push_back(Correspondence::pointToPoint(in_source[m], in_target[m]));
    }
    const QuadraticForm form = buildQuadraticForm(correspondences);
    RegistrationResult result = registration.solve(form);
    EXPECT_TRUE(result.certified()) << target << " <- " << source;
    graph.edges.push_back(pairwiseEdge(target, source, result, form));
    return result;
  };
  for (std::size_t k = 0; k + 1 < scans; ++k) chain.push_back(addPair(k, k + 1));
  addPair(scans - 1, 0);
  addPair(0, scans / 2);
  const PoseGraphResult result = solvePoseGraph(graph);
  ASSERT_EQ(result.status, PoseGraphStatus::kCertified) << result.reason;
  Pose chained;
  double graph_error = 0.0, chained_error = 0.0;
  for (std::size_t k = 1; k < scans; ++k) {
    chained.t = chained.t + chained.R * chain[k - 1].t_target_source;
    chained.R = chained.R * chain[k - 1].R_target_source;
    graph_error +=
        angleBetween(result.poses[k].R, truth[k].R) + (result.poses[k].t - truth[k].t).norm();
    chained_error += angleBetween(chained.R, truth[k].R) + (chained.t - truth[k].t).norm();
  }
  EXPECT_LT(graph_error, 0.7 * chained_error) << graph_error << " vs " << chained_error;
}

TEST(PoseGraphSolver, ExactMultiViewPointToPointIsCertifiedBelowThePairwiseSurrogate) {
  // Six scans of one random point set, each point seen in neighbouring scans with noise: the
  // joint cost sum ||T_i p - T_j q||^2 of the point pairs is certified at its global optimum,
  // which costs at most what the truth and the pose graph of certified pairwise edges (its
  // second-order surrogate) cost in it, and lies near the latter.
  std::mt19937_64 rng(53);
  std::normal_distribution<double> normal;
  const std::size_t scans = 6;
  std::vector<Eigen::Vector3d> world(25);
  for (Eigen::Vector3d& p : world) p = 2.0 * Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
  std::vector<Pose> truth(scans);
  for (std::size_t k = 1; k < scans; ++k) {
    truth[k].R = randomRotation(rng);
    truth[k].t = Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
  }
  auto seen = [&](std::size_t k, const Eigen::Vector3d& p) -> Eigen::Vector3d {
    return truth[k].R.transpose() * (p - truth[k].t) +
           0.05 * Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
  };
  PoseGraph exact, surrogate;
  exact.pose_count = surrogate.pose_count = scans;
  Registration registration;
  for (std::size_t k = 0; k < scans; ++k) {
    for (const std::size_t other : {(k + 1) % scans, (k + 2) % scans}) {
      std::vector<Correspondence> correspondences;
      for (const Eigen::Vector3d& p : world) {
        PosePointPair pair;
        pair.i = k;
        pair.j = other;
        pair.point_i = seen(k, p);
        pair.point_j = seen(other, p);
        exact.point_pairs.push_back(pair);
        correspondences.push_back(Correspondence::pointToPoint(pair.point_j, pair.point_i));
      }
      const QuadraticForm form = buildQuadraticForm(correspondences);
      const RegistrationResult pairwise = registration.solve(form);
      ASSERT_TRUE(pairwise.certified());
      surrogate.edges.push_back(pairwiseEdge(k, other, pairwise, form));
    }
  }
  for (const std::size_t dense_max_poses : {std::size_t{0}, scans}) {
    PoseGraphSettings settings;
    settings.dense_max_poses = dense_max_poses;
    const PoseGraphResult result = solvePoseGraph(exact, settings);
    ASSERT_TRUE(result.certified()) << result.reason;
    const PoseGraphResult approximate = solvePoseGraph(surrogate, settings);
    ASSERT_TRUE(approximate.certified()) << approximate.reason;
    EXPECT_NEAR(result.cost, poseGraphCost(exact, result.poses), 1e-12 * result.cost);
    EXPECT_LE(result.cost, poseGraphCost(exact, truth));
    EXPECT_LE(result.cost, poseGraphCost(exact, approximate.poses));
    EXPECT_LE(result.lower_bound, result.cost);
    for (std::size_t k = 1; k < scans; ++k) {
      EXPECT_LT(angleBetween(result.poses[k].R, approximate.poses[k].R), 0.01) << k;
      EXPECT_LT(angleBetween(result.poses[k].R, truth[k].R), 0.05) << k;
    }
  }
}

}  // namespace
}  // namespace certreg
