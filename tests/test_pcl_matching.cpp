// The mixed metric against the core on the same terms, and like-to-like correspondences
// against a brute-force search.
#include <gtest/gtest.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <random>

#include "certreg/pcl/correspondence_estimation_by_primitive.hpp"
#include "certreg/pcl/primitives.hpp"
#include "certreg/pcl/transformation_estimation_certified.hpp"
#include "certreg/registration.hpp"
#include "certreg/so3.hpp"
#include "test_utils.hpp"

namespace certreg {
namespace {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;
using Labels = std::vector<PointPrimitive>;

Eigen::Isometry3d testPose() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(0.4, Eigen::Vector3d(1.0, -2.0, 0.5).normalized()).matrix();
  T.translation() = Eigen::Vector3d(0.3, -0.2, 0.5);
  return T;
}

// A 2 x 1 x 1.5 box's surface sampled every 0.05, a pole beside it: planes, edges, corners and
// a line under the default labels of classifyPrimitives.
Cloud boxAndPole() {
  Cloud cloud;
  const Eigen::Vector3f size(2.0f, 1.0f, 1.5f);
  const float step = 0.05f;
  for (int axis = 0; axis < 3; ++axis) {
    const int u = (axis + 1) % 3, v = (axis + 2) % 3;
    for (float a = 0.0f; a <= size(u) + 1e-4f; a += step) {
      for (float b = 0.0f; b <= size(v) + 1e-4f; b += step) {
        for (const float side : {0.0f, size(axis)}) {
          Eigen::Vector3f p;
          p(axis) = side;
          p(u) = a;
          p(v) = b;
          cloud.push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
        }
      }
    }
  }
  for (float z = 0.0f; z <= 3.0f; z += 0.02f) cloud.push_back(pcl::PointXYZ(3.0f, 0.5f, z));
  return cloud;
}

Cloud moved(const Cloud& cloud, const Eigen::Isometry3d& T, double sigma, std::mt19937_64& rng) {
  std::normal_distribution<double> noise(0.0, sigma);
  Cloud out;
  for (const pcl::PointXYZ& p : cloud) {
    const Eigen::Vector3d q =
        T * p.getVector3fMap().cast<double>() + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    out.push_back(pcl::PointXYZ(static_cast<float>(q.x()), static_cast<float>(q.y()),
                                static_cast<float>(q.z())));
  }
  return out;
}

TEST(PclMixedMetric, SolvesTheCoresProblemOnTheSameTermsAndWeights) {
  std::mt19937_64 rng(5);
  const Cloud source = boxAndPole();
  const Eigen::Isometry3d truth = testPose();
  const Cloud target = moved(source, truth, 0.01, rng);
  const auto labels = std::make_shared<const Labels>(classifyPrimitives(target));
  int counts[3] = {0, 0, 0};
  for (const PointPrimitive& label : *labels) ++counts[static_cast<int>(label.type)];
  ASSERT_GT(counts[static_cast<int>(PrimitiveType::kLine)], 100);
  ASSERT_GT(counts[static_cast<int>(PrimitiveType::kPlane)], 1000);

  for (const MixedWeights& weights :
       {MixedWeights{}, MixedWeights{1.0, 1.0, 1.0}, MixedWeights{0.5, 3.0, 0.0}}) {
    TransformationEstimationCertified<pcl::PointXYZ, pcl::PointXYZ, double> estimator;
    estimator.setMetric(Metric::kMixed);
    estimator.setTargetPrimitives(labels);
    estimator.setMixedWeights(weights);
    Eigen::Matrix4d T;
    estimator.estimateRigidTransformation(source, target, T);
    const RegistrationResult certificate = estimator.lastCertificate();
    ASSERT_TRUE(certificate.certified()) << certificate.message();

    // The same terms written out for the core by hand.
    std::vector<Correspondence> terms;
    for (std::size_t i = 0; i < source.size(); ++i) {
      const Eigen::Vector3d x = source[i].getVector3fMap().cast<double>();
      const Eigen::Vector3d y = target[i].getVector3fMap().cast<double>();
      const Eigen::Vector3d d = (*labels)[i].direction.cast<double>();
      switch ((*labels)[i].type) {
        case PrimitiveType::kPlane:
          terms.push_back(Correspondence::pointToPlane(x, y, d, weights.plane));
          break;
        case PrimitiveType::kLine:
          terms.push_back(Correspondence::pointToLine(x, y, d, weights.line));
          break;
        case PrimitiveType::kPoint:
          terms.push_back(Correspondence::pointToPoint(x, y, weights.point));
          break;
      }
    }
    const RegistrationResult core = Registration().solve(terms);
    ASSERT_TRUE(core.certified()) << core.message();
    EXPECT_NEAR(certificate.cost, core.cost, 1e-9 * core.cost);
    EXPECT_LE(geodesicAngle(T.topLeftCorner<3, 3>(), core.R_target_source), 1e-7);
    EXPECT_LE((T.topRightCorner<3, 1>() - core.t_target_source).norm(), 1e-7);
    EXPECT_LE(test::rotationError(T, truth), 0.1 * M_PI / 180.0);
  }
}

TEST(PclMixedMetric, NegativeOrNonFiniteWeightsGiveTheIdentityAndSayWhy) {
  std::mt19937_64 rng(6);
  const Cloud source = boxAndPole();
  const Cloud target = moved(source, testPose(), 0.0, rng);
  TransformationEstimationCertified<pcl::PointXYZ, pcl::PointXYZ, double> estimator;
  estimator.setMetric(Metric::kMixed);
  estimator.setTargetPrimitives(std::make_shared<const Labels>(classifyPrimitives(target)));
  for (const MixedWeights& weights :
       {MixedWeights{-1.0, 1.0, 1.0}, MixedWeights{1.0, std::nan(""), 1.0},
        MixedWeights{1.0, 1.0, std::numeric_limits<double>::infinity()}}) {
    estimator.setMixedWeights(weights);
    Eigen::Matrix4d T = Eigen::Matrix4d::Zero();
    estimator.estimateRigidTransformation(source, target, T);
    EXPECT_EQ(estimator.lastCertificate().status, RegistrationStatus::kInvalidInput);
    EXPECT_EQ(estimator.lastCertificate().reason, "mixed weights must be finite and non-negative");
    EXPECT_EQ(T, Eigen::Matrix4d::Identity());
  }
}

// Random clouds with random labels; the brute-force nearest target point of the source point's
// type within max_distance, or -1.
struct RandomLabelledClouds {
  Cloud source, target;
  Labels source_labels, target_labels;
};

RandomLabelledClouds randomLabelledClouds(std::mt19937_64& rng) {
  RandomLabelledClouds clouds;
  std::uniform_real_distribution<float> coordinate(-1.0f, 1.0f);
  std::uniform_int_distribution<int> type(0, 2);
  const auto fill = [&](Cloud& cloud, Labels& labels, int size) {
    for (int i = 0; i < size; ++i) {
      cloud.push_back(pcl::PointXYZ(coordinate(rng), coordinate(rng), coordinate(rng)));
      PointPrimitive label;
      label.type = static_cast<PrimitiveType>(type(rng));
      labels.push_back(label);
    }
  };
  fill(clouds.source, clouds.source_labels, 300);
  fill(clouds.target, clouds.target_labels, 400);
  return clouds;
}

pcl::index_t bruteForceNearest(const RandomLabelledClouds& clouds, const pcl::Indices& targets,
                               std::size_t source_index, double max_distance) {
  pcl::index_t best = -1;
  double best_squared = max_distance * max_distance;
  const Eigen::Vector3f x = clouds.source[source_index].getVector3fMap();
  for (const pcl::index_t j : targets) {
    if (clouds.target_labels[j].type != clouds.source_labels[source_index].type) continue;
    const double squared = (clouds.target[j].getVector3fMap() - x).squaredNorm();
    if (squared <= best_squared) {
      best_squared = squared;
      best = j;
    }
  }
  return best;
}

using Matching = CorrespondenceEstimationByPrimitive<pcl::PointXYZ, pcl::PointXYZ>;

// The clouds as the matching's input, with their labels when `labelled`.
void setClouds(Matching& matching, const RandomLabelledClouds& clouds, bool labelled) {
  matching.setInputSource(std::make_shared<const Cloud>(clouds.source));
  matching.setInputTarget(std::make_shared<const Cloud>(clouds.target));
  if (!labelled) return;
  matching.setSourcePrimitives(std::make_shared<const Labels>(clouds.source_labels));
  matching.setTargetPrimitives(std::make_shared<const Labels>(clouds.target_labels));
}

TEST(PclLikeToLikeCorrespondences, AreTheNearestTargetPointOfTheSameTypeByBruteForce) {
  std::mt19937_64 rng(7);
  const RandomLabelledClouds clouds = randomLabelledClouds(rng);
  const Cloud& source = clouds.source;
  const Cloud& target = clouds.target;
  Matching estimation;
  setClouds(estimation, clouds, true);

  // First all target points, then every other one through setIndicesTarget (the trees must be
  // rebuilt), each at two maximum distances.
  pcl::Indices all_targets(target.size());
  for (std::size_t j = 0; j < all_targets.size(); ++j) all_targets[j] = static_cast<int>(j);
  auto even_targets = std::make_shared<pcl::Indices>();
  for (std::size_t j = 0; j < target.size(); j += 2) even_targets->push_back(static_cast<int>(j));
  for (const bool subset : {false, true}) {
    if (subset) estimation.setIndicesTarget(even_targets);
    const pcl::Indices& targets = subset ? *even_targets : all_targets;
    for (const double max_distance : {0.15, 10.0}) {
      pcl::Correspondences found;
      estimation.determineCorrespondences(found, max_distance);
      std::vector<pcl::index_t> by_source(source.size(), -1);
      for (const pcl::Correspondence& c : found) {
        by_source[static_cast<std::size_t>(c.index_query)] = c.index_match;
        const float squared =
            (source.at(c.index_query).getVector3fMap() - target.at(c.index_match).getVector3fMap())
                .squaredNorm();
        EXPECT_NEAR(c.distance, squared, 1e-6f);
      }
      std::size_t expected_count = 0;
      for (std::size_t i = 0; i < source.size(); ++i) {
        const pcl::index_t expected = bruteForceNearest(clouds, targets, i, max_distance);
        expected_count += expected >= 0 ? 1 : 0;
        EXPECT_EQ(by_source[i], expected) << "source " << i << ", max distance " << max_distance;
      }
      EXPECT_EQ(found.size(), expected_count);
      EXPECT_GT(expected_count, 0u);
      if (max_distance > 1.0) {
        EXPECT_EQ(expected_count, source.size());
      }
    }
  }
}

TEST(PclLikeToLikeCorrespondences, ReciprocalOnesAreMutualNearestOfTheSameType) {
  std::mt19937_64 rng(8);
  const RandomLabelledClouds clouds = randomLabelledClouds(rng);
  Matching estimation;
  setClouds(estimation, clouds, true);
  pcl::Correspondences found;
  estimation.determineReciprocalCorrespondences(found, 10.0);
  pcl::Indices all_targets(clouds.target.size());
  for (std::size_t j = 0; j < all_targets.size(); ++j) all_targets[j] = static_cast<int>(j);
  std::size_t expected_count = 0;
  std::vector<pcl::index_t> by_source(clouds.source.size(), -1);
  for (const pcl::Correspondence& c : found) {
    by_source[static_cast<std::size_t>(c.index_query)] = c.index_match;
  }
  for (std::size_t i = 0; i < clouds.source.size(); ++i) {
    const pcl::index_t j = bruteForceNearest(clouds, all_targets, i, 10.0);
    ASSERT_GE(j, 0);
    // The nearest source point of the same type to target j, by brute force.
    std::size_t back = 0;
    float back_squared = std::numeric_limits<float>::max();
    for (std::size_t k = 0; k < clouds.source.size(); ++k) {
      if (clouds.source_labels[k].type != clouds.target_labels[j].type) continue;
      const float squared =
          (clouds.source[k].getVector3fMap() - clouds.target[j].getVector3fMap()).squaredNorm();
      if (squared < back_squared) {
        back_squared = squared;
        back = k;
      }
    }
    const bool mutual = back == i;
    expected_count += mutual ? 1 : 0;
    EXPECT_EQ(by_source[i], mutual ? j : -1) << "source " << i;
  }
  EXPECT_EQ(found.size(), expected_count);
  EXPECT_GT(expected_count, 10u);
  EXPECT_LT(expected_count, clouds.source.size());
}

TEST(PclLikeToLikeCorrespondences, MissingOrMisalignedLabelsGiveNone) {
  std::mt19937_64 rng(9);
  const RandomLabelledClouds clouds = randomLabelledClouds(rng);
  Matching estimation;
  setClouds(estimation, clouds, false);
  pcl::Correspondences found(5);
  estimation.determineCorrespondences(found, 10.0);  // no labels at all
  EXPECT_TRUE(found.empty());
  estimation.setSourcePrimitives(std::make_shared<const Labels>(clouds.source_labels));
  estimation.setTargetPrimitives(std::make_shared<const Labels>(clouds.source_labels));
  found.resize(5);
  estimation.determineCorrespondences(found, 10.0);  // target labels of the wrong size
  EXPECT_TRUE(found.empty());
  estimation.setTargetPrimitives(std::make_shared<const Labels>(clouds.target_labels));
  estimation.determineCorrespondences(found, 10.0);
  EXPECT_EQ(found.size(), clouds.source.size());
  estimation.setIndicesTarget(std::make_shared<pcl::Indices>(pcl::Indices{0, 5000}));
  estimation.determineCorrespondences(found, 10.0);  // a target index out of range
  EXPECT_TRUE(found.empty());
}

TEST(PclLikeToLikeCorrespondences, WorkInsideIcpAndRecoverTheNoiseFreePose) {
  std::mt19937_64 rng(10);
  const auto source = std::make_shared<const Cloud>(boxAndPole());
  const Eigen::Isometry3d truth = testPose();
  const auto target = std::make_shared<const Cloud>(moved(*source, truth, 0.0, rng));
  const auto target_labels = std::make_shared<const Labels>(classifyPrimitives(*target));
  // Matching reads the types only; the target's point i is the source's point i moved, so its
  // type is the source's (labels computed on each cloud differ at a few points whose
  // eigenvalue ratio lies on a threshold, corners at about 0.47 against 0.5).
  const auto source_types = std::make_shared<const Labels>(classifyPrimitives(*source));
  auto matching = std::make_shared<Matching>();
  matching->setSourcePrimitives(source_types);
  matching->setTargetPrimitives(source_types);
  auto estimator =
      std::make_shared<TransformationEstimationCertified<pcl::PointXYZ, pcl::PointXYZ>>();
  estimator->setMetric(Metric::kMixed);
  estimator->setTargetPrimitives(target_labels);
  pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> icp;
  icp.setInputSource(source);
  icp.setInputTarget(target);
  icp.setCorrespondenceEstimation(matching);
  icp.setTransformationEstimation(estimator);
  icp.setMaximumIterations(50);
  icp.setMaxCorrespondenceDistance(1.0);
  icp.setTransformationEpsilon(1e-12);
  // Start 15 degrees and 20 cm off.
  Eigen::Isometry3d guess = truth;
  guess.linear() = Eigen::AngleAxisd(0.26, Eigen::Vector3d::UnitZ()).matrix() * truth.linear();
  guess.translation() += Eigen::Vector3d(0.2, 0.0, 0.0);
  Cloud aligned;
  icp.align(aligned, guess.matrix().cast<float>());
  ASSERT_TRUE(icp.hasConverged());
  const Eigen::Matrix4d T = icp.getFinalTransformation().cast<double>();
  EXPECT_LE(test::rotationError(T, truth), 1e-4);
  EXPECT_LE((T.topRightCorner<3, 1>() - truth.translation()).norm(), 1e-4);
  EXPECT_TRUE(estimator->lastCertificate().certified());
}

}  // namespace
}  // namespace certreg
