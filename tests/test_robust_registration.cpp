#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "certreg/registration.hpp"
#include "certreg/robust_registration.hpp"
#include "certreg/so3.hpp"
#include "certreg/tools/synthetic.hpp"
#include "pruning.hpp"
#include "test_utils.hpp"

namespace certreg {
namespace {

using test::kDegree;

// A synthetic problem (radius 10, noise sigma 0.01 per axis) with outliers.
struct OutlierProblem {
  SyntheticProblem problem;
  std::set<std::size_t> outliers;
};

OutlierProblem withOutliers(const PrimitiveMix& mix, double outlier_rate, std::mt19937_64& rng) {
  SyntheticSettings settings;
  settings.mix = mix;
  settings.sigma = 0.01;
  settings.outlier_fraction = outlier_rate;
  OutlierProblem out{generateProblem(settings, rng), {}};
  out.outliers.insert(out.problem.outliers.begin(), out.problem.outliers.end());
  return out;
}

RobustSettings boundOf(double noise_bound) {
  RobustSettings settings;
  settings.noise_bound = noise_bound;
  return settings;
}

// The pose within the noise, the true inliers found, the outliers rejected, and the certificate
// that of the least-squares problem on the inliers: its cost recomputed from the data, its lower
// bound no higher than the cost of the true pose on the same inliers.
void expectRecovered(const OutlierProblem& data, const RobustResult& result, double noise_bound) {
  const SyntheticProblem& problem = data.problem;
  ASSERT_EQ(result.status, RegistrationStatus::kCertified) << result.reason;
  EXPECT_LE(geodesicAngle(result.R_target_source, problem.R_target_source), 0.5 * kDegree);
  EXPECT_LE((result.t_target_source - problem.t_target_source).norm(), 0.1);
  std::size_t true_inliers_found = 0;
  double inlier_cost = 0.0;
  double true_pose_cost = 0.0;
  for (const std::size_t i : result.inliers) {
    const Correspondence& c = problem.correspondences[i];
    const double r2 = squaredDistance(c, result.R_target_source, result.t_target_source);
    EXPECT_LE(r2, noise_bound * noise_bound) << "inlier " << i;
    inlier_cost += r2;
    true_pose_cost += squaredDistance(c, problem.R_target_source, problem.t_target_source);
    if (data.outliers.count(i) == 0) ++true_inliers_found;
  }
  const std::size_t true_inliers = problem.correspondences.size() - data.outliers.size();
  EXPECT_EQ(true_inliers_found, true_inliers);
  EXPECT_LE(result.inliers.size() - true_inliers_found, 1u);  // an outlier may fall inside
  EXPECT_NEAR(result.inlier_result.cost, inlier_cost, 1e-9 * inlier_cost);
  EXPECT_LE(result.inlier_result.lower_bound, true_pose_cost);
  EXPECT_LE(result.tls_cost, inlier_cost + noise_bound * noise_bound *
                                               static_cast<double>(problem.correspondences.size() -
                                                                   result.inliers.size()) *
                                               (1.0 + 1e-12));
}

TEST(RobustRegistration, PointsWithHalfAndFourFifthsOutliers) {
  std::mt19937_64 rng(101);
  constexpr double kBound = 0.06;  // 3.5 sigma of a point's residual norm
  RobustRegistration robust(boundOf(kBound));
  for (const double rate : {0.5, 0.8}) {
    for (int trial = 0; trial < 5; ++trial) {
      SCOPED_TRACE("rate " + std::to_string(rate) + ", trial " + std::to_string(trial));
      const OutlierProblem data = withOutliers({200, 0, 0}, rate, rng);
      const RobustResult result = robust.solve(data.problem.correspondences);
      expectRecovered(data, result, kBound);
      // Least squares on the same data is far off: the test can tell the two apart.
      const RegistrationResult plain = certreg::solve(data.problem.correspondences);
      EXPECT_GT(geodesicAngle(plain.R_target_source, data.problem.R_target_source), 2.0 * kDegree);
    }
  }
}

TEST(RobustRegistration, PointsWithNineteenTwentiethsOutliersNeedTheCliqueSearch) {
  if (!RobustRegistration::hasCliqueSearch()) GTEST_SKIP() << "built without Cliquer";
  std::mt19937_64 rng(107);
  constexpr double kBound = 0.06;
  RobustRegistration robust(boundOf(kBound));
  RobustSettings gnc_only = boundOf(kBound);
  gnc_only.clique_pruning = false;
  RobustRegistration plain_gnc(gnc_only);
  int gnc_failures = 0;
  for (int trial = 0; trial < 4; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    const OutlierProblem data = withOutliers({400, 0, 0}, 0.95, rng);
    expectRecovered(data, robust.solve(data.problem.correspondences), kBound);
    const RobustResult alone = plain_gnc.solve(data.problem.correspondences);
    gnc_failures +=
        geodesicAngle(alone.R_target_source, data.problem.R_target_source) > kDegree ? 1 : 0;
  }
  EXPECT_GE(gnc_failures, 1);  // GNC alone does not always get there
}

// The bit rows against the definition, pair by pair, over 150 vertices (three words a row, so
// tiles on and off the diagonal and a partial last word), with weights and bounds of their own.
TEST(ConsistencyGraph, RowsAreThePairwiseDistanceTest) {
  std::mt19937_64 rng(107);
  std::uniform_real_distribution<double> cube(-1.0, 1.0), unit(0.5, 2.0);
  const Eigen::Matrix3d R = randomRotation(rng);
  std::vector<Correspondence> correspondences;
  std::vector<double> c2;
  for (int i = 0; i < 152; ++i) {
    const Eigen::Vector3d x(cube(rng), cube(rng), cube(rng));
    const Eigen::Vector3d y = i % 3 == 0
                                  ? Eigen::Vector3d(cube(rng), cube(rng), cube(rng))
                                  : Eigen::Vector3d(R * x + 0.05 * Eigen::Vector3d::Random());
    correspondences.push_back(i == 40 ? Correspondence::pointToPlane(x, y, Eigen::Vector3d::UnitZ())
                                      : Correspondence::pointToPoint(x, y, unit(rng)));
    c2.push_back(std::pow(0.1 * unit(rng), 2));
  }
  correspondences[77].weight = 0.0;  // not a plain point either
  const ConsistencyGraph graph = consistencyGraph(correspondences, c2);
  ASSERT_EQ(graph.vertices(), 150);
  ASSERT_EQ(graph.words, 3);
  int edges = 0;
  for (int a = 0; a < graph.vertices(); ++a) {
    for (int b = 0; b < graph.words * 64; ++b) {
      bool expected = false;
      if (b < graph.vertices() && b != a) {
        const Correspondence& i = correspondences[graph.points[static_cast<std::size_t>(a)]];
        const Correspondence& j = correspondences[graph.points[static_cast<std::size_t>(b)]];
        const double slack = std::sqrt(c2[graph.points[static_cast<std::size_t>(a)]] / i.weight) +
                             std::sqrt(c2[graph.points[static_cast<std::size_t>(b)]] / j.weight);
        expected = std::abs((i.source_point - j.source_point).norm() -
                            (i.target_point - j.target_point).norm()) <= slack;
      }
      EXPECT_EQ(hasEdge(graph.row(a), b), expected) << a << " ~ " << b;
      edges += expected ? 1 : 0;
    }
  }
  EXPECT_EQ(graph.edges(), edges);
  EXPECT_GT(edges, 0);
  EXPECT_LT(graph.density(), 1.0);
  // Too dense for a bound below its density: the rows are not built.
  EXPECT_TRUE(consistencyGraph(correspondences, c2, {0.0, 0.0}).rows.empty());
}

// The clique of consistentPoints against brute force over every subset of a small graph: a
// clique of the consistency graph, and none larger exists.
TEST(Pruning, FindsAMaximumCliqueOfTheConsistencyGraph) {
  if (!RobustRegistration::hasCliqueSearch()) GTEST_SKIP() << "built without Cliquer";
  std::mt19937_64 rng(108);
  std::uniform_real_distribution<double> cube(-1.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<Correspondence> correspondences;
    const Eigen::Matrix3d R = randomRotation(rng);
    for (int i = 0; i < 14; ++i) {
      const Eigen::Vector3d x(cube(rng), cube(rng), cube(rng));
      const Eigen::Vector3d y =
          i < 5 ? Eigen::Vector3d(R * x) : Eigen::Vector3d(cube(rng), cube(rng), cube(rng));
      correspondences.push_back(Correspondence::pointToPoint(x, y));
    }
    correspondences.push_back(Correspondence::pointToPlane(
        Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ()));
    const std::vector<double> c2(correspondences.size(), 0.2 * 0.2);
    const auto consistent = [&](std::size_t i, std::size_t j) {
      const double source =
          (correspondences[i].source_point - correspondences[j].source_point).norm();
      const double target =
          (correspondences[i].target_point - correspondences[j].target_point).norm();
      return std::abs(source - target) <= 0.4;
    };
    std::size_t largest = 0;
    for (unsigned subset = 1; subset < (1u << 14); ++subset) {
      std::vector<std::size_t> members;
      for (std::size_t i = 0; i < 14; ++i) {
        if ((subset >> i) & 1u) members.push_back(i);
      }
      bool clique = true;
      for (std::size_t a = 0; clique && a < members.size(); ++a) {
        for (std::size_t b = a + 1; clique && b < members.size(); ++b) {
          clique = consistent(members[a], members[b]);
        }
      }
      if (clique) largest = std::max(largest, members.size());
    }
    const std::vector<std::size_t> found = consistentPoints(correspondences, c2);
    EXPECT_EQ(found.size(), largest) << "trial " << trial;
    for (std::size_t a = 0; a < found.size(); ++a) {
      EXPECT_LT(found[a], 14u);  // plain points only
      for (std::size_t b = a + 1; b < found.size(); ++b) {
        EXPECT_TRUE(consistent(found[a], found[b])) << found[a] << ", " << found[b];
      }
    }
  }
}

// Eight rigid correspondences, twelve of a mirror image (x -> -x, then the same motion) whose
// pairwise distances agree exactly, so that they and not the rigid ones form the maximum clique,
// and forty random ones. The first index of each kind: 0 rigid, 8 mirrored, 20 random.
struct MirrorProblem {
  std::vector<Correspondence> correspondences;
  Eigen::Matrix3d R_target_source;
};

MirrorProblem mirrorProblem(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> cube(-1.0, 1.0);
  std::uniform_real_distribution<double> away(0.3, 1.0);
  MirrorProblem problem{{}, randomRotation(rng)};
  const Eigen::Vector3d t(cube(rng), cube(rng), cube(rng));
  const Eigen::Matrix3d mirror = Eigen::Vector3d(-1.0, 1.0, 1.0).asDiagonal();
  for (int i = 0; i < 60; ++i) {
    Eigen::Vector3d x(cube(rng), cube(rng), cube(rng));
    Eigen::Vector3d y = problem.R_target_source * x + t;
    if (i >= 8 && i < 20) {
      x.x() = std::copysign(away(rng), x.x());  // far from the mirror plane
      y = problem.R_target_source * (mirror * x) + t;
    } else if (i >= 20) {
      y = Eigen::Vector3d(cube(rng), cube(rng), cube(rng));
    }
    problem.correspondences.push_back(Correspondence::pointToPoint(x, y));
  }
  return problem;
}

// The maximum clique is the mirror image; the consensus of rigid fits finds the rigid eight.
TEST(Pruning, ConsensusOfRigidFitsBeatsALargerMirroredClique) {
  if (!RobustRegistration::hasCliqueSearch()) GTEST_SKIP() << "built without Cliquer";
  std::mt19937_64 rng(109);
  const std::vector<std::size_t> rigid = {0, 1, 2, 3, 4, 5, 6, 7};
  for (int trial = 0; trial < 10; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    const MirrorProblem problem = mirrorProblem(rng);
    const std::vector<double> c2(problem.correspondences.size(), 0.02 * 0.02);
    const std::vector<std::size_t> largest = consistentPoints(problem.correspondences, c2);
    std::size_t mirrored = 0;
    for (const std::size_t i : largest) mirrored += (i >= 8 && i < 20) ? 1 : 0;
    EXPECT_GE(largest.size(), 12u);
    EXPECT_EQ(mirrored, 12u);
    const double forever = std::numeric_limits<double>::infinity();
    EXPECT_EQ(consensusPoints(problem.correspondences, c2, {{0.0, 1.0}, forever}), rigid);
    // The limits stop the search.
    EXPECT_TRUE(consensusPoints(problem.correspondences, c2, {{0.0, 1.0}, 0.0}).empty());
    EXPECT_TRUE(consensusPoints(problem.correspondences, c2, {{0.0, 0.0}, forever}).empty());
  }
}

TEST(RobustRegistration, FindsTheRigidFewBesideALargerMirroredClique) {
  if (!RobustRegistration::hasCliqueSearch()) GTEST_SKIP() << "built without Cliquer";
  std::mt19937_64 rng(110);
  RobustRegistration robust(boundOf(0.02));
  for (int trial = 0; trial < 5; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    const MirrorProblem problem = mirrorProblem(rng);
    const RobustResult result = robust.solve(problem.correspondences);
    ASSERT_EQ(result.status, RegistrationStatus::kCertified) << result.reason;
    EXPECT_LE(geodesicAngle(result.R_target_source, problem.R_target_source), 1e-6);
    EXPECT_EQ(result.inliers, (std::vector<std::size_t>{0, 1, 2, 3, 4, 5, 6, 7}));
  }
}

TEST(RobustRegistration, MixedPrimitivesWithHalfOutliers) {
  std::mt19937_64 rng(102);
  constexpr double kBound = 0.06;
  RobustRegistration robust(boundOf(kBound));
  for (int trial = 0; trial < 5; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    const OutlierProblem data = withOutliers({60, 60, 80}, 0.5, rng);
    expectRecovered(data, robust.solve(data.problem.correspondences), kBound);
  }
}

TEST(RobustRegistration, WithoutOutliersItIsTheLeastSquaresSolution) {
  std::mt19937_64 rng(103);
  const OutlierProblem data = withOutliers({20, 10, 10}, 0.0, rng);
  const RobustResult result = RobustRegistration(boundOf(0.06)).solve(data.problem.correspondences);
  const RegistrationResult plain = certreg::solve(data.problem.correspondences);
  ASSERT_TRUE(result.certified() && plain.certified());
  EXPECT_EQ(result.inliers.size(), data.problem.correspondences.size());
  EXPECT_LE(geodesicAngle(result.R_target_source, plain.R_target_source), 1e-9);
  EXPECT_NEAR(result.inlier_result.cost, plain.cost, 1e-9 * plain.cost);
  EXPECT_EQ(result.gnc_iterations, 0);  // every residual within the bound: GNC has nothing to do
}

TEST(RobustRegistration, PerCorrespondenceBoundsEqualToOneBoundGiveTheSameAnswer) {
  std::mt19937_64 rng(104);
  const OutlierProblem data = withOutliers({100, 0, 40}, 0.5, rng);
  RobustSettings each;
  each.noise_bounds.assign(data.problem.correspondences.size(), 0.06);
  const RobustResult one = RobustRegistration(boundOf(0.06)).solve(data.problem.correspondences);
  const RobustResult many = RobustRegistration(each).solve(data.problem.correspondences);
  EXPECT_EQ(one.inliers, many.inliers);
  EXPECT_EQ(one.R_target_source, many.R_target_source);
  // A bound of 1e3 on one outlier makes it an inlier of the TLS cost.
  each.noise_bounds[0] = 1e3;
  const RobustResult loosened = RobustRegistration(each).solve(data.problem.correspondences);
  ASSERT_FALSE(loosened.inliers.empty());
  EXPECT_EQ(loosened.inliers.front(), 0u);
}

TEST(RobustRegistration, TooFewInliersAreDegenerateNeverCertified) {
  std::mt19937_64 rng(105);
  const OutlierProblem data = withOutliers({30, 0, 0}, 0.9, rng);  // 3 true inliers: m_hat 9
  const RobustResult result = RobustRegistration(boundOf(1e-9)).solve(data.problem.correspondences);
  EXPECT_EQ(result.status, RegistrationStatus::kDegenerate) << result.reason;
  EXPECT_FALSE(result.certified());
  EXPECT_NE(result.reason.find("inliers do not determine the pose"), std::string::npos)
      << result.reason;
}

// Point-to-plane correspondences as feature matches give them: each plane through the matched
// point (noise sigma 0.01 per axis), 9 of 10 matches wrong (a random point, a random normal).
// Without anchors GNC alone has nothing to hold on to; with them the pruning finds the inliers.
TEST(RobustRegistration, PlanesWithNineTenthsOutliersThroughTheirAnchors) {
  std::mt19937_64 rng(111);
  std::uniform_real_distribution<double> cube(-1.0, 1.0);
  std::normal_distribution<double> noise(0.0, 0.01);
  const double bound = 0.05;
  RobustSettings settings = boundOf(bound);
  settings.anchor_bound = bound;
  RobustRegistration robust(settings);
  for (int trial = 0; trial < 5; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    const Eigen::Matrix3d R = randomRotation(rng);
    const Eigen::Vector3d t(cube(rng), cube(rng), cube(rng));
    std::vector<Correspondence> correspondences;
    std::vector<std::size_t> true_inliers;
    for (std::size_t i = 0; i < 400; ++i) {
      const Eigen::Vector3d x(cube(rng), cube(rng), cube(rng));
      const Eigen::Vector3d n = Eigen::Vector3d(noise(rng), noise(rng), noise(rng)).normalized();
      if (i % 10 == 0) {
        const Eigen::Vector3d y = R * x + t + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
        correspondences.push_back(Correspondence::pointToPlane(x, y, n));
        true_inliers.push_back(i);
      } else {
        correspondences.push_back(
            Correspondence::pointToPlane(x, Eigen::Vector3d(cube(rng), cube(rng), cube(rng)), n));
      }
    }
    const RobustResult result = robust.solve(correspondences);
    ASSERT_EQ(result.status, RegistrationStatus::kCertified) << result.reason;
    EXPECT_LE(geodesicAngle(result.R_target_source, R), 2.0 * kDegree);
    std::size_t found = 0;
    for (const std::size_t i : result.inliers) {
      found += i % 10 == 0 ? 1 : 0;
      // Every inlier is within the bound of its plane and of its anchor.
      const Correspondence& c = correspondences[i];
      EXPECT_LE(squaredDistance(c, result.R_target_source, result.t_target_source), bound * bound);
      EXPECT_LE((result.R_target_source * c.source_point + result.t_target_source - c.target_point)
                    .norm(),
                bound);
    }
    EXPECT_GE(found, true_inliers.size() * 9 / 10);
    EXPECT_LE(result.inliers.size() - found, 4u);
  }
}

TEST(RobustRegistration, RejectsBadSettingsAndInput) {
  std::mt19937_64 rng(106);
  const std::vector<Correspondence> valid =
      withOutliers({10, 0, 0}, 0.0, rng).problem.correspondences;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (const double bound : {0.0, -1.0, nan, inf}) {
    const RobustResult result = RobustRegistration(boundOf(bound)).solve(valid);
    EXPECT_EQ(result.status, RegistrationStatus::kInvalidInput) << bound;
    EXPECT_EQ(result.reason, "the noise bound must be a positive finite number") << bound;
  }
  RobustSettings wrong_count = boundOf(0.1);
  wrong_count.noise_bounds = {0.1, 0.1};
  EXPECT_EQ(RobustRegistration(wrong_count).solve(valid).reason,
            "noise_bounds has 2 values for 10 correspondences");
  RobustSettings one_bad = boundOf(0.1);
  one_bad.noise_bounds.assign(valid.size(), 0.1);
  one_bad.noise_bounds[3] = nan;
  EXPECT_EQ(RobustRegistration(one_bad).solve(valid).reason,
            "noise bound 3 is not a positive finite number");
  RobustSettings flat = boundOf(0.1);
  flat.mu_factor = 1.0;
  EXPECT_EQ(RobustRegistration(flat).solve(valid).reason,
            "mu_factor must be a finite number above 1");
  for (const double anchor_bound : {-1.0, nan, inf}) {
    RobustSettings bad_anchor = boundOf(0.1);
    bad_anchor.anchor_bound = anchor_bound;
    EXPECT_EQ(RobustRegistration(bad_anchor).solve(valid).reason,
              "anchor_bound must be a finite number, 0 or more");
  }
  RobustSettings no_time = boundOf(0.1);
  no_time.clique_search_seconds = nan;
  EXPECT_EQ(RobustRegistration(no_time).solve(valid).reason,
            "clique_search_seconds must not be negative");
  RobustSettings too_dense = boundOf(0.1);
  too_dense.max_graph_density = 1.5;
  EXPECT_EQ(RobustRegistration(too_dense).solve(valid).reason,
            "max_graph_density must be in [0, 1]");
  EXPECT_EQ(RobustRegistration(boundOf(0.1)).solve({}).reason, "no correspondences");
  std::vector<Correspondence> negative = valid;
  negative[4].weight = -1.0;
  const RobustResult bad_input = RobustRegistration(boundOf(0.1)).solve(negative);
  EXPECT_EQ(bad_input.status, RegistrationStatus::kInvalidInput);
  EXPECT_EQ(bad_input.offending_index, 4u);
  EXPECT_EQ(bad_input.reason, "negative weight");
}

}  // namespace
}  // namespace certreg
