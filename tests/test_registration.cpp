#include <gtest/gtest.h>

#include <Eigen/LU>
#include <fstream>
#include <random>

#include "certreg/registration.hpp"
#include "certreg/so3.hpp"
#include "certreg/tools/correspondence_file.hpp"
#include "certreg/tools/scene.hpp"
#include "certreg/tools/synthetic.hpp"
#include "certreg/tools/verify.hpp"
#include "oracle.hpp"
#include "test_utils.hpp"

namespace certreg {
namespace {

using test::kDegree;

TEST(Registration, NoiseFreeProblemsReturnTheGeneratingPoseCertified) {
  std::mt19937_64 rng(11);
  for (int trial = 0; trial < 60; ++trial) {
    SyntheticSettings settings;
    settings.mix = randomMix(7 + trial % 12, rng);
    const SyntheticProblem problem = generateProblem(settings, rng);
    const RegistrationResult result = solve(problem.correspondences);
    SCOPED_TRACE("trial " + std::to_string(trial));
    ASSERT_EQ(result.status, RegistrationStatus::kCertified) << result.message();
    EXPECT_LE(geodesicAngle(result.R_target_source, problem.R_target_source), 1e-9);
    EXPECT_LE((result.t_target_source - problem.t_target_source).norm(), 1e-9);
  }
}

TEST(Registration, PoseIsAValidRotationAndTheCostIsRecomputable) {
  std::mt19937_64 rng(12);
  SyntheticSettings settings;
  settings.mix = {2, 2, 4};
  settings.sigma = 0.3;
  const SyntheticProblem problem = generateProblem(settings, rng);
  const RegistrationResult result = solve(problem.correspondences);
  ASSERT_TRUE(result.certified());
  EXPECT_NEAR(
      (result.R_target_source.transpose() * result.R_target_source - Eigen::Matrix3d::Identity())
          .norm(),
      0.0, 1e-14);
  EXPECT_NEAR(result.R_target_source.determinant(), 1.0, 1e-14);
  const double direct =
      oracle::directCost(problem.correspondences, result.R_target_source, result.t_target_source);
  EXPECT_NEAR(result.cost, direct, 1e-10 * direct);
  EXPECT_LE(result.lower_bound, result.cost);
  EXPECT_LE(result.relative_gap, 1e-9);
  EXPECT_TRUE((result.T_target_source().topLeftCorner<3, 3>() == result.R_target_source));
}

// Each test of this suite holds for both relaxations.
class RegistrationWithEitherRelaxation : public ::testing::TestWithParam<RelaxationType> {};

TEST_P(RegistrationWithEitherRelaxation, SpaceStationReachesTheReferenceOptimum) {
  const std::string path = test::sharedDataPath("space_station.txt");
  CERTREG_SKIP_WITHOUT(path);
  const CorrespondenceFile file = readCorrespondenceFile(path);
  ASSERT_TRUE(file.ok()) << file.error;
  ASSERT_EQ(file.correspondences.size(), 49u);
  Eigen::Matrix3d R_reference;
  R_reference << -0.99775967, 0.0668582, -0.00237206, -0.06687024, -0.99774695, 0.00542251,
      -0.00200417, 0.00556898, 0.99998248;
  const Eigen::Vector3d t_reference(11.53929853, 6.46939587, -0.40700622);
  RegistrationSettings settings;
  settings.relaxation = GetParam();
  const RegistrationResult result = solve(file.correspondences, settings);
  ASSERT_EQ(result.status, RegistrationStatus::kCertified) << result.message();
  EXPECT_NEAR(result.cost, 0.0147391206, 1e-8 * 0.0147391206);
  EXPECT_LE(geodesicAngle(result.R_target_source, projectToSO3(R_reference)), 1e-6 * kDegree);
  EXPECT_LE((result.t_target_source - t_reference).norm(), 1e-6);  // notes give 8 digits
  EXPECT_EQ(result.effective_count, 3 * 10 + 2 * 12 + 27);
}

INSTANTIATE_TEST_SUITE_P(Relaxations, RegistrationWithEitherRelaxation,
                         ::testing::Values(RelaxationType::kStrengthened, RelaxationType::kOlsson),
                         test::relaxationName);

TEST(Registration, NonUnitDirectionsAreNormalised) {
  std::mt19937_64 rng(13);
  SyntheticSettings settings;
  settings.mix = {1, 3, 4};
  settings.sigma = 0.2;
  SyntheticProblem problem = generateProblem(settings, rng);
  const RegistrationResult unit = solve(problem.correspondences);
  for (Correspondence& c : problem.correspondences) c.target_direction *= 7.5;
  const RegistrationResult scaled = solve(problem.correspondences);
  ASSERT_TRUE(unit.certified() && scaled.certified());
  EXPECT_NEAR(unit.cost, scaled.cost, 1e-10 * unit.cost);
  EXPECT_LE(geodesicAngle(unit.R_target_source, scaled.R_target_source), 1e-9);
}

TEST(Registration, InformationMatrixEqualsTheMetricOfAPrimitive) {
  std::mt19937_64 rng(14);
  SyntheticSettings settings;
  settings.mix = {2, 2, 3};
  settings.sigma = 0.5;
  const SyntheticProblem problem = generateProblem(settings, rng);
  std::vector<Correspondence> as_information;
  for (const Correspondence& c : problem.correspondences) {
    as_information.push_back(
        Correspondence::withInformation(c.source_point, c.target_point, metricMatrix(c)));
  }
  const RegistrationResult primitive = solve(problem.correspondences);
  const RegistrationResult information = solve(as_information);
  ASSERT_TRUE(primitive.certified() && information.certified());
  EXPECT_NEAR(primitive.cost, information.cost, 1e-9 * primitive.cost);
  EXPECT_EQ(primitive.effective_count, information.effective_count);
}

TEST(Registration, CollinearPointsAreDegenerate) {
  std::vector<Correspondence> correspondences;
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector3d p(1.0 * i, 2.0 * i, -1.0 * i);
    correspondences.push_back(Correspondence::pointToPoint(p, p + Eigen::Vector3d(1, 2, 3)));
  }
  const RegistrationResult result = solve(correspondences);
  EXPECT_EQ(result.status, RegistrationStatus::kDegenerate);
  EXPECT_EQ(result.message(), "rotation not unique: second eigenvalue of Z is about zero");
  // The pose returned is still optimal: zero cost.
  EXPECT_NEAR(oracle::directCost(correspondences, result.R_target_source, result.t_target_source),
              0.0, 1e-12);
}

TEST(Registration, ParallelPlanesAreDegenerate) {
  std::mt19937_64 rng(15);
  std::vector<Correspondence> correspondences;
  correspondences.reserve(12);
  for (int i = 0; i < 12; ++i) {
    correspondences.push_back(Correspondence::pointToPlane(
        Eigen::Vector3d::Random(), Eigen::Vector3d::Random(), Eigen::Vector3d(0, 0, 2)));
  }
  const RegistrationResult result = solve(correspondences);
  EXPECT_EQ(result.status, RegistrationStatus::kDegenerate);
  EXPECT_EQ(result.message(), "translation not observable");
  // The pose's own cost, the trivial bound of a sum of squares, and the gap between them.
  EXPECT_NEAR(result.cost,
              oracle::directCost(correspondences, result.R_target_source, result.t_target_source),
              1e-12 * result.cost);
  EXPECT_GT(result.cost, 0.0);
  EXPECT_EQ(result.lower_bound, 0.0);
  EXPECT_EQ(result.relative_gap, 1.0);
}

// Normals parallel to 1e-7 and offsets off by up to 0.01: M_tt's smallest eigenvalues are about
// 1e-15 of its largest, below the translation tolerance. The directions it does not see take the
// minimum-norm translation (the centroids matched there), not the huge one an ill-conditioned solve
// gives.
TEST(Registration, NearlyParallelPlanesGiveASaneTranslation) {
  std::mt19937_64 rng(16);
  std::uniform_real_distribution<double> within(-0.1, 0.1);
  std::vector<Correspondence> correspondences;
  for (int i = 0; i < 12; ++i) {
    const Eigen::Vector3d x(within(rng), within(rng), within(rng));
    const Eigen::Vector3d normal(1e-6 * within(rng), 1e-6 * within(rng), 1.0);
    const Eigen::Vector3d offset(within(rng), within(rng), 0.05 + 0.1 * within(rng));
    correspondences.push_back(Correspondence::pointToPlane(x, x + offset, normal));
  }
  const RegistrationResult result = solve(correspondences);
  EXPECT_EQ(result.status, RegistrationStatus::kDegenerate);
  EXPECT_EQ(result.message(), "translation not observable");
  EXPECT_LT(result.t_target_source.norm(), 1.0) << result.t_target_source.transpose();
  // The observed direction still fits: the planes are met up to the offsets' spread.
  EXPECT_LE(result.cost, 12 * 0.01 * 0.01);
}

TEST(Registration, TiedMinimaAreDegenerateWhenTheSecondEigenvalueIsNotSmall) {
  // Two points and a plane (m_hat 7, sigma 10: `certreg eval` seed 1, the severe-noise trial
  // 21) whose two best rotations, 1.57 degrees apart, cost the same to 1e-14 relative. Z* has
  // two null directions, but an SDP solved to 1e-9 leaves the second eigenvalue near 1e-7
  // ||Q||, on either side of the default degeneracy tolerance as rounding has it, and the bound
  // short. Degenerate with the default settings, for either reason; with a tolerance of 1e-10
  // the second eigenvalue lies above it, and the search for a distinct rotation runs because
  // the bound does not certify.
  const std::vector<Correspondence> correspondences = {
      Correspondence::pointToPoint({-12.680912555948572, -17.723590139711039, 24.633492895475303},
                                   {1.780842447977431, 6.9265762925622987, 6.9107298824035635}),
      Correspondence::pointToPoint(
          {-11.897013263667247, -6.299269740198973, 23.243426344906098},
          {-5.272583987060548, -0.65634945175562009, 0.015921886923073725}),
      Correspondence::pointToPlane(
          {14.126051645094435, -10.304197432127923, 11.981912874533668},
          {2.3205005901044129, 8.0564868822724183, 0.83927773146875273},
          {0.50029341907667702, 0.81998396968114395, 0.27808772769491474})};
  EXPECT_EQ(solve(correspondences).status, RegistrationStatus::kDegenerate);
  RegistrationSettings settings;
  settings.degeneracy_tolerance = 1e-10;
  const RegistrationResult result = solve(correspondences, settings);
  EXPECT_EQ(result.status, RegistrationStatus::kDegenerate);
  EXPECT_EQ(result.message(), "rotation not unique: a distinct rotation reaches the same cost");
  std::mt19937_64 rng(5);
  const std::vector<oracle::LocalMinimum> minima =
      oracle::multiStartLocalSearch(correspondences, 100, rng);
  ASSERT_FALSE(minima.empty());
  EXPECT_LE(result.cost, minima.front().cost * (1.0 + 1e-9));
  int tied = 0;
  for (const oracle::LocalMinimum& minimum : minima) {
    if (geodesicAngle(minimum.R, result.R_target_source) > kDegree &&
        minimum.cost <= result.cost * (1.0 + 1e-9)) {
      ++tied;
    }
  }
  EXPECT_GE(tied, 1);
}

TEST(Registration, StreetPlanesLeaveTheStreetDirectionToThePosts) {
  // The street layout: ground and facades (normals z and +-y) fix all but x; the lamp posts
  // (points with the placeholder normal x), as lines along z, fix x too.
  std::mt19937_64 rng(2);
  SceneSettings settings;
  settings.layout = SceneLayout::kStreet;
  settings.spacing = 0.5;
  std::vector<Correspondence> planes, planes_and_posts;
  for (const ScenePoint& point : makeBuildingScene(settings, rng)) {
    const Eigen::Vector3d& p = point.position;
    const bool post = point.normal == Eigen::Vector3d::UnitX();
    if (!post) planes.push_back(Correspondence::pointToPlane(p, p, point.normal));
    planes_and_posts.push_back(post ? Correspondence::pointToLine(p, p, Eigen::Vector3d::UnitZ())
                                    : Correspondence::pointToPlane(p, p, point.normal));
  }
  ASSERT_GT(planes_and_posts.size(), planes.size() + 50);
  const RegistrationResult without_posts = solve(planes);
  EXPECT_EQ(without_posts.status, RegistrationStatus::kDegenerate);
  EXPECT_EQ(without_posts.message(), "translation not observable");
  const RegistrationResult with_posts = solve(planes_and_posts);
  EXPECT_EQ(with_posts.status, RegistrationStatus::kCertified) << with_posts.message();
  EXPECT_LT(geodesicAngle(with_posts.R_target_source, Eigen::Matrix3d::Identity()), 1e-9);
  EXPECT_LT(with_posts.t_target_source.norm(), 1e-9);
}

TEST(Registration, OlssonCertifiesClearlyFewerAtMinimalMhat) {
  std::mt19937_64 rng(16);
  RegistrationSettings olsson_settings;
  olsson_settings.relaxation = RelaxationType::kOlsson;
  Registration strengthened;
  Registration olsson(olsson_settings);
  // Degenerate draws (for example two points and a plane: two poses fit equally well) are
  // set aside, as the paper does; RandomProblems checks that verdict against the oracle.
  int problems = 0;
  int strengthened_certified = 0;
  int olsson_certified = 0;
  while (problems < 100) {
    SyntheticSettings settings;
    settings.mix = randomMix(7, rng);
    settings.sigma = 1.0;
    const SyntheticProblem problem = generateProblem(settings, rng);
    const RegistrationResult result = strengthened.solve(problem.correspondences);
    if (result.status == RegistrationStatus::kDegenerate) continue;
    ++problems;
    strengthened_certified += result.certified() ? 1 : 0;
    olsson_certified += olsson.solve(problem.correspondences).certified() ? 1 : 0;
  }
  EXPECT_EQ(strengthened_certified, problems);
  EXPECT_LE(olsson_certified, 3 * problems / 4);
  std::cout << "m_hat 7, sigma 1: strengthened certified " << strengthened_certified << "/"
            << problems << ", olsson " << olsson_certified << "/" << problems << "\n";
}

TEST(Registration, NoiseFreeProblemsAreCertifiedWithTheOlssonRelaxationWhereItIsTight) {
  // At m_hat 10 the Olsson relaxation of noise-free problems is about always tight, the cost
  // about zero, and the certificate's absolute floor needs lambda_min(Z) within about
  // 1e-12 ||Q|| of zero: the rank-one polish goes on to rounding for it (polish_tolerance).
  // Stopped at the SDP's tolerance instead, 66 of 100 such problems were certified.
  std::mt19937_64 rng(5);
  RegistrationSettings settings;
  settings.relaxation = RelaxationType::kOlsson;
  Registration olsson(settings);
  int certified = 0;
  for (int trial = 0; trial < 50; ++trial) {
    SyntheticSettings synthetic;
    synthetic.mix = randomMix(10, rng);
    const SyntheticProblem problem = generateProblem(synthetic, rng);
    const RegistrationResult result = olsson.solve(problem.correspondences);
    if (!result.certified()) continue;
    ++certified;
    EXPECT_LE(geodesicAngle(result.R_target_source, problem.R_target_source), 1e-9);
  }
  EXPECT_GE(certified, 48);
}

TEST(Registration, NotCertifiedResultsCarryAValidBound) {
  // Olsson on hard problems: whatever it reports, the bound stays below the true optimum.
  std::mt19937_64 rng(17);
  RegistrationSettings settings;
  settings.relaxation = RelaxationType::kOlsson;
  for (int trial = 0; trial < 30; ++trial) {
    SyntheticSettings synthetic;
    synthetic.mix = randomMix(7, rng);
    synthetic.sigma = 2.0;
    const SyntheticProblem problem = generateProblem(synthetic, rng);
    const RegistrationResult exact = solve(problem.correspondences);
    if (exact.status == RegistrationStatus::kDegenerate) continue;
    const RegistrationResult relaxed = solve(problem.correspondences, settings);
    ASSERT_TRUE(exact.certified()) << exact.message();
    EXPECT_LE(relaxed.lower_bound, exact.cost * (1.0 + 1e-9));
    EXPECT_GE(relaxed.cost, exact.cost * (1.0 - 1e-9));
    if (relaxed.status == RegistrationStatus::kNotCertified) {
      EXPECT_GT(relaxed.relative_gap, 1e-9);
    }
  }
}

TEST(Registration, SecondSdpPassCertifiesWhatTheLooseFirstPassCannot) {
  // Very noisy problems: a first pass as loose as 1e-1 alone leaves many uncertified (at the
  // default 1e-4, 2 of 400 with sigma 0.1 to 1000); the later passes (the same tolerance from the
  // solver's default start, then 1e-9) certify them, counting the iterations of every pass.
  std::mt19937_64 rng(2024);
  RegistrationSettings settings;
  settings.sdp_first_tolerance = 1e-1;
  RegistrationSettings loose_only = settings;
  loose_only.sdp.gap_tolerance = settings.sdp_first_tolerance;
  loose_only.sdp.feasibility_tolerance = settings.sdp_first_tolerance;
  Registration loose(loose_only);
  Registration two_passes(settings);
  int rescued = 0;
  for (int trial = 0; trial < 100; ++trial) {
    SyntheticSettings synthetic;
    synthetic.mix = randomMix(7 + trial % 9, rng);
    synthetic.sigma = 1000.0;
    const SyntheticProblem problem = generateProblem(synthetic, rng);
    const RegistrationResult first = loose.solve(problem.correspondences);
    const RegistrationResult result = two_passes.solve(problem.correspondences);
    if (result.status == RegistrationStatus::kDegenerate) continue;
    ASSERT_TRUE(result.certified()) << trial << ": " << result.message();
    if (first.certified()) {
      EXPECT_EQ(result.iterations, first.iterations) << trial;
    } else {
      ++rescued;
      EXPECT_GT(result.iterations, first.iterations) << trial;
    }
  }
  EXPECT_GE(rescued, 10);
  std::cout << rescued << " of 100 certified only by a later pass\n";
}

TEST(Registration, LooseRelaxationTakesACheaperDistinctRotationInsteadOfCallingItDegenerate) {
  // Olsson's dual at a loose optimum has several null directions; the uniqueness search then
  // finds rotations cheaper than the rounded one. Those improve the pose (the certified optimum
  // of the strengthened relaxation is reached more often) and never make it `degenerate`.
  std::mt19937_64 rng(23);
  RegistrationSettings with_search;
  with_search.relaxation = RelaxationType::kOlsson;
  RegistrationSettings without_search = with_search;
  without_search.check_uniqueness = false;
  int problems = 0;
  int improved = 0;
  while (problems < 60) {
    SyntheticSettings synthetic;
    synthetic.mix = randomMix(7, rng);
    synthetic.sigma = 1.0;
    const SyntheticProblem problem = generateProblem(synthetic, rng);
    const RegistrationResult exact = solve(problem.correspondences);
    if (!exact.certified()) continue;
    ++problems;
    const RegistrationResult searched = solve(problem.correspondences, with_search);
    const RegistrationResult rounded = solve(problem.correspondences, without_search);
    EXPECT_NE(searched.status, RegistrationStatus::kDegenerate) << searched.message();
    EXPECT_LE(searched.cost, rounded.cost * (1.0 + 1e-12));
    EXPECT_GE(searched.cost, exact.cost * (1.0 - 1e-9));
    EXPECT_LE(searched.lower_bound, exact.cost * (1.0 + 1e-9));
    if (searched.cost < rounded.cost * (1.0 - 1e-6)) ++improved;
  }
  EXPECT_GT(improved, 0);
}

TEST(Registration, CertificatesPassTheIndependentCheckAndATamperedOneFails) {
  std::mt19937_64 rng(31);
  for (int trial = 0; trial < 40; ++trial) {
    SyntheticSettings synthetic;
    synthetic.mix = randomMix(7 + trial % 10, rng);
    synthetic.sigma = trial % 2 ? 0.5 : 0.0;
    const SyntheticProblem problem = generateProblem(synthetic, rng);
    const RegistrationResult result = solve(problem.correspondences);
    if (!result.certified()) continue;
    const CertificateCheck check = checkCertificate(problem.correspondences, result);
    EXPECT_TRUE(check.pose_valid);
    EXPECT_TRUE(check.bound_holds) << static_cast<double>(check.direct_cost - result.lower_bound);
    EXPECT_NEAR(static_cast<double>(check.direct_cost), result.cost, 1e-9 * result.cost + 1e-12);
    if (synthetic.sigma > 0.0) {
      // A pose moved by a milliradian costs more than the bound allows.
      RegistrationResult moved = result;
      moved.R_target_source = expSO3(Eigen::Vector3d(1e-3, 0.0, 0.0)) * result.R_target_source;
      EXPECT_FALSE(checkCertificate(problem.correspondences, moved).bound_holds);
    }
  }
}

}  // namespace
}  // namespace certreg
