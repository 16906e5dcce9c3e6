#include <gtest/gtest.h>
#include <pcl/common/common.h>
#include <pcl/features/normal_3d.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>
#include <pcl/registration/correspondence_rejection_trimmed.h>
#include <pcl/registration/icp.h>
#include <pcl/registration/transformation_estimation_point_to_plane_lls.h>
#include <pcl/registration/transformation_estimation_svd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <random>
#include <thread>

#include "certreg/pcl/cloud_alignment.hpp"
#include "certreg/pcl/feature_registration.hpp"
#include "certreg/pcl/primitives.hpp"
#include "certreg/pcl/transformation_estimation_certified.hpp"
#include "certreg/so3.hpp"
#include "certreg/tools/scene.hpp"
#include "test_utils.hpp"

namespace certreg {
namespace {

using test::kDegree;
using test::rotationError;
using test::sharedDataPath;
using test::translationError;

template <typename PointT>
bool loadShared(const std::string& name, pcl::PointCloud<PointT>& cloud) {
  const std::string path = sharedDataPath(name);
  return std::ifstream(path).good() && pcl::io::loadPCDFile(path, cloud) == 0;
}

// PCL's estimator API test pose: quaternion (0.9, 0.1, -0.25, 0.15) normalised, t (0.5, -2, 1).
Eigen::Isometry3d pclTestPose() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(0.9, 0.1, -0.25, 0.15).normalized().toRotationMatrix();
  T.translation() = Eigen::Vector3d(0.5, -2.0, 1.0);
  return T;
}

template <typename PointT>
pcl::PointCloud<PointT> transformed(const pcl::PointCloud<PointT>& cloud,
                                    const Eigen::Isometry3d& T) {
  pcl::PointCloud<PointT> out = cloud;
  for (PointT& p : out) {
    p.getVector3fMap() = (T * p.getVector3fMap().template cast<double>()).template cast<float>();
    if constexpr (pcl::traits::has_normal_v<PointT>) {
      p.getNormalVector3fMap() =
          (T.linear() * p.getNormalVector3fMap().template cast<double>()).template cast<float>();
    }
  }
  return out;
}

template <typename Scalar>
void checkBunnyRecovery(double tolerance) {
  pcl::PointCloud<pcl::PointXYZ> source;
  if (!loadShared("bun4.pcd", source))
    GTEST_SKIP() << "shared data not found at " << sharedDataPath("");
  const Eigen::Isometry3d truth = pclTestPose();
  const pcl::PointCloud<pcl::PointXYZ> target = transformed(source, truth);
  TransformationEstimationCertified<pcl::PointXYZ, pcl::PointXYZ, Scalar> estimator;
  pcl::Indices indices(source.size());
  pcl::Correspondences correspondences;
  for (std::size_t i = 0; i < source.size(); ++i) {
    indices[i] = static_cast<pcl::index_t>(i);
    correspondences.emplace_back(static_cast<int>(i), static_cast<int>(i), 0.0f);
  }
  using Matrix4 = Eigen::Matrix<Scalar, 4, 4>;
  Matrix4 by_clouds, by_source_indices, by_both_indices, by_correspondences;
  estimator.estimateRigidTransformation(source, target, by_clouds);
  EXPECT_TRUE(estimator.lastCertificate().certified()) << estimator.lastCertificate().message();
  estimator.estimateRigidTransformation(source, indices, target, by_source_indices);
  EXPECT_TRUE(estimator.lastCertificate().certified());
  estimator.estimateRigidTransformation(source, indices, target, indices, by_both_indices);
  EXPECT_TRUE(estimator.lastCertificate().certified());
  estimator.estimateRigidTransformation(source, target, correspondences, by_correspondences);
  EXPECT_TRUE(estimator.lastCertificate().certified());
  for (const Matrix4& T : {by_clouds, by_source_indices, by_both_indices, by_correspondences}) {
    EXPECT_LE(rotationError(T, truth), tolerance);
    EXPECT_LE(translationError(T, truth), tolerance);
    EXPECT_EQ(T.row(3), Matrix4::Identity().row(3));
  }
}

TEST(PclEstimator, BunnyMovedByPclsTestPoseIsRecoveredInDouble) {
  checkBunnyRecovery<double>(1e-6);
}

TEST(PclEstimator, BunnyMovedByPclsTestPoseIsRecoveredInFloat) { checkBunnyRecovery<float>(1e-4); }

// A smooth, asymmetric surface z = f(x, y) on [-1, 1]^2 with its analytic normals.
pcl::PointCloud<pcl::PointNormal> smoothSurface() {
  pcl::PointCloud<pcl::PointNormal> cloud;
  for (int i = 0; i < 30; ++i) {
    for (int j = 0; j < 30; ++j) {
      const double x = -1.0 + 2.0 * i / 29.0;
      const double y = -1.0 + 2.0 * j / 29.0;
      const double z = 0.3 * std::sin(2.0 * x) * std::cos(1.5 * y) + 0.1 * x * y + 0.2 * x * x;
      const double fx = 0.6 * std::cos(2.0 * x) * std::cos(1.5 * y) + 0.1 * y + 0.4 * x;
      const double fy = -0.45 * std::sin(2.0 * x) * std::sin(1.5 * y) + 0.1 * x;
      pcl::PointNormal p;
      p.getVector3fMap() = Eigen::Vector3f(float(x), float(y), float(z));
      p.getNormalVector3fMap() = Eigen::Vector3d(-fx, -fy, 1.0).normalized().cast<float>();
      cloud.push_back(p);
    }
  }
  return cloud;
}

TEST(PclEstimator, PointToPlaneIsExactOnASmoothSurfaceWhereLinearisedLlsIsOnlyClose) {
  const pcl::PointCloud<pcl::PointNormal> source = smoothSurface();
  TransformationEstimationCertified<pcl::PointNormal, pcl::PointNormal, double> certified;
  pcl::registration::TransformationEstimationPointToPlaneLLS<pcl::PointNormal, pcl::PointNormal,
                                                             double>
      lls;
  ASSERT_EQ(certified.metric(), Metric::kPointToPlane);
  const Eigen::Vector3d axis = Eigen::Vector3d(0.3, -0.5, 0.8).normalized();
  for (const double degrees : {5.0, 30.0, 60.0, 90.0}) {
    Eigen::Isometry3d truth = Eigen::Isometry3d::Identity();
    truth.linear() = Eigen::AngleAxisd(degrees * kDegree, axis).toRotationMatrix();
    truth.translation() = Eigen::Vector3d(0.3, -0.2, 0.5);
    const pcl::PointCloud<pcl::PointNormal> target = transformed(source, truth);
    Eigen::Matrix4d ours, theirs;
    certified.estimateRigidTransformation(source, target, ours);
    lls.estimateRigidTransformation(source, target, theirs);
    EXPECT_TRUE(certified.lastCertificate().certified()) << degrees;
    // Float storage of the clouds limits "exact" to about 1e-7.
    EXPECT_LE(rotationError(ours, truth), 1e-6) << degrees;
    EXPECT_LE(translationError(ours, truth), 1e-6) << degrees;
    // LLS linearises the rotation (sin a ~ a, cos a ~ 1): close at small angles, lost at large.
    const double lls_error = rotationError(theirs, truth);
    if (degrees <= 5.0) {
      EXPECT_LE(lls_error, 1e-2) << degrees;
      EXPECT_GE(lls_error, 1e-4) << degrees;
    } else {
      EXPECT_GE(lls_error, 1e-2) << degrees;
    }
    if (degrees >= 90.0) {
      EXPECT_GE(lls_error, 10.0 * kDegree);
    }
    std::cout << degrees << " deg: certified error " << rotationError(ours, truth) / kDegree
              << " deg, LLS error " << lls_error / kDegree << " deg\n";
  }
}

// The estimator measures distances to planes, whatever the length of the normals it is given.
TEST(PclEstimator, NormalsOfAnyLengthGiveTheSamePoseAndCost) {
  const pcl::PointCloud<pcl::PointNormal> source = smoothSurface();
  Eigen::Isometry3d truth = Eigen::Isometry3d::Identity();
  truth.linear() =
      Eigen::AngleAxisd(40.0 * kDegree, Eigen::Vector3d(0.1, 0.7, -0.4).normalized()).matrix();
  truth.translation() = Eigen::Vector3d(-0.2, 0.4, 0.1);
  pcl::PointCloud<pcl::PointNormal> target = transformed(source, truth);
  for (pcl::PointNormal& p : target) {
    p.x += 0.01f * std::sin(7.0f * p.y);  // a residual, so that the cost is not zero
  }
  TransformationEstimationCertified<pcl::PointNormal, pcl::PointNormal, double> estimator;
  Eigen::Matrix4d unit_pose;
  estimator.estimateRigidTransformation(source, target, unit_pose);
  const RegistrationResult unit = estimator.lastCertificate();
  ASSERT_TRUE(unit.certified());
  ASSERT_GT(unit.cost, 1e-6);
  std::size_t i = 0;
  for (pcl::PointNormal& p : target) {
    p.getNormalVector3fMap() *= (i++ % 2 == 0) ? 0.01f : 37.0f;
  }
  Eigen::Matrix4d scaled_pose;
  estimator.estimateRigidTransformation(source, target, scaled_pose);
  const RegistrationResult scaled = estimator.lastCertificate();
  EXPECT_TRUE(scaled.certified());
  EXPECT_NEAR(scaled.cost, unit.cost, 1e-6 * unit.cost);
  EXPECT_LE(geodesicAngle(scaled.R_target_source, unit.R_target_source), 1e-7);
  EXPECT_LE((scaled.t_target_source - unit.t_target_source).norm(), 1e-7);
}

TEST(PclIcp, PointToPointOnTheBunnyMatchesPclsSvdEstimatorAndEndsCertified) {
  auto bun0 = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  auto bun4 = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  if (!loadShared("bun0.pcd", *bun0) || !loadShared("bun4.pcd", *bun4)) {
    GTEST_SKIP() << "shared data not found at " << sharedDataPath("");
  }
  auto run = [&](const pcl::registration::TransformationEstimation<pcl::PointXYZ,
                                                                   pcl::PointXYZ>::Ptr& estimator) {
    pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> icp;
    icp.setInputSource(bun0);
    icp.setInputTarget(bun4);
    icp.setMaximumIterations(50);
    icp.setMaxCorrespondenceDistance(0.05);
    icp.setTransformationEpsilon(1e-8);
    icp.setTransformationEstimation(estimator);
    pcl::PointCloud<pcl::PointXYZ> aligned;
    icp.align(aligned);
    EXPECT_TRUE(icp.hasConverged());
    return Eigen::Matrix4f(icp.getFinalTransformation());
  };
  auto certified =
      std::make_shared<TransformationEstimationCertified<pcl::PointXYZ, pcl::PointXYZ>>();
  int steps = 0;
  int certified_steps = 0;
  certified->setCertificateCallback([&](const RegistrationResult& certificate) {
    ++steps;
    certified_steps += certificate.certified() ? 1 : 0;
  });
  const Eigen::Matrix4f ours = run(certified);
  const Eigen::Matrix4f svd =
      run(std::make_shared<
          pcl::registration::TransformationEstimationSVD<pcl::PointXYZ, pcl::PointXYZ>>());
  EXPECT_TRUE(certified->lastCertificate().certified());
  EXPECT_GT(steps, 1);
  EXPECT_EQ(certified_steps, steps);
  EXPECT_LE((ours - svd).cwiseAbs().maxCoeff(), 1e-4) << "\n" << ours << "\n\n" << svd;
  EXPECT_NEAR(ours(0, 0), 0.8806, 2e-3);  // PCL's own test value for this pair
}

TEST(PclIcp, WithNormalsConvergesOnTheBunny) {
  auto bun0 = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  pcl::PointCloud<pcl::PointXYZ> bun4_xyz;
  if (!loadShared("bun0.pcd", *bun0) || !loadShared("bun4.pcd", bun4_xyz)) {
    GTEST_SKIP() << "shared data not found at " << sharedDataPath("");
  }
  // bun4 has no normals: estimate them.
  auto bun4 = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  pcl::copyPointCloud(bun4_xyz, *bun4);
  pcl::NormalEstimation<pcl::PointNormal, pcl::PointNormal> normals;
  normals.setInputCloud(bun4);
  normals.setKSearch(15);
  normals.compute(*bun4);
  pcl::IterativeClosestPointWithNormals<pcl::PointNormal, pcl::PointNormal> icp;
  icp.setInputSource(bun0);
  icp.setInputTarget(bun4);
  icp.setMaximumIterations(50);
  icp.setMaxCorrespondenceDistance(0.05);
  icp.setTransformationEpsilon(1e-8);
  // After construction: IterativeClosestPointWithNormals installs its own estimator there.
  auto certified =
      std::make_shared<TransformationEstimationCertified<pcl::PointNormal, pcl::PointNormal>>();
  icp.setTransformationEstimation(certified);
  pcl::PointCloud<pcl::PointNormal> aligned;
  icp.align(aligned);
  EXPECT_TRUE(icp.hasConverged());
  EXPECT_LT(icp.getFitnessScore(), 1e-4);
  EXPECT_NEAR(icp.getFinalTransformation()(0, 0), 0.8806, 2e-2);
  const RegistrationResult last = certified->lastCertificate();
  EXPECT_NE(last.status, RegistrationStatus::kInvalidInput) << last.message();
}

// ICP from bun0, with a quarter of its points repeated 0.25 m aside (scan parts the target does
// not overlap), to bun4, with every nearest neighbour as a correspondence (no distance limit).
// Least squares is pulled far off by the unmatched part; with PCL's trimmed rejector (overlap
// 0.8) it reaches the pose of ICP on the clean pair (PCL's test value); the robust estimator
// (noise bound 0.05) reaches the same pose with no rejector.
TEST(PclIcp, RobustEstimatorNeedsNoRejectorOnPartiallyOverlappingScans) {
  auto bun0 = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  auto bun4 = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  if (!loadShared("bun0.pcd", *bun0) || !loadShared("bun4.pcd", *bun4)) {
    GTEST_SKIP() << "shared data not found at " << sharedDataPath("");
  }
  using Estimator = TransformationEstimationCertified<pcl::PointXYZ, pcl::PointXYZ>;
  const auto run = [&](const pcl::PointCloud<pcl::PointXYZ>::Ptr& source,
                       const std::shared_ptr<Estimator>& estimator, double overlap) {
    pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> icp;
    icp.setInputSource(source);
    icp.setInputTarget(bun4);
    icp.setMaximumIterations(100);
    icp.setTransformationEpsilon(1e-10);
    icp.setTransformationEstimation(estimator);
    if (overlap > 0.0) {
      auto rejector = std::make_shared<pcl::registration::CorrespondenceRejectorTrimmed>();
      rejector->setOverlapRatio(static_cast<float>(overlap));
      icp.addCorrespondenceRejector(rejector);
    }
    pcl::PointCloud<pcl::PointXYZ> aligned;
    icp.align(aligned);
    EXPECT_TRUE(icp.hasConverged());
    return Eigen::Matrix4d(icp.getFinalTransformation().cast<double>());
  };
  const auto degrees = [](const Eigen::Matrix4d& a, const Eigen::Matrix4d& b) {
    return geodesicAngle(a.topLeftCorner<3, 3>(), b.topLeftCorner<3, 3>()) / kDegree;
  };
  const auto metres = [](const Eigen::Matrix4d& a, const Eigen::Matrix4d& b) {
    return (a.topRightCorner<3, 1>() - b.topRightCorner<3, 1>()).norm();
  };
  const Eigen::Matrix4d clean = run(bun0, std::make_shared<Estimator>(), 0.0);
  EXPECT_NEAR(clean(0, 0), 0.8806, 2e-3);  // PCL's own test value for this pair
  auto partial = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>(*bun0);
  for (std::size_t i = 0; i < bun0->size(); i += 4) {
    pcl::PointXYZ aside = (*bun0)[i];
    aside.x += 0.25f;
    partial->push_back(aside);
  }
  const Eigen::Matrix4d least_squares = run(partial, std::make_shared<Estimator>(), 0.0);
  const Eigen::Matrix4d rejected = run(partial, std::make_shared<Estimator>(), 0.8);
  const auto robust = std::make_shared<Estimator>();
  robust->setNoiseBound(0.05);
  int certified_steps = 0;
  int steps = 0;
  robust->setCertificateCallback([&](const RegistrationResult& certificate) {
    ++steps;
    certified_steps += certificate.certified() ? 1 : 0;
  });
  const Eigen::Matrix4d robust_pose = run(partial, robust, 0.0);
  EXPECT_GT(degrees(least_squares, clean), 10.0);
  EXPECT_LE(degrees(rejected, clean), 1e-3);
  EXPECT_LE(degrees(robust_pose, rejected), 1e-3);
  EXPECT_LE(metres(robust_pose, rejected), 1e-5);
  EXPECT_EQ(certified_steps, steps);
  // The last step's inliers: the scan's own points, not the ones set aside.
  const RobustResult last = robust->lastRobustResult();
  ASSERT_FALSE(last.inliers.empty());
  EXPECT_LT(last.inliers.back(), bun0->size());
  EXPECT_GT(last.inliers.size(), bun0->size() * 9 / 10);
}

using XyzEstimator = TransformationEstimationCertified<pcl::PointXYZ, pcl::PointXYZ, double>;

pcl::PointCloud<pcl::PointXYZ> randomCloud(std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> uniform(-1.0f, 1.0f);
  pcl::PointCloud<pcl::PointXYZ> cloud;
  for (std::size_t i = 0; i < n; ++i) cloud.emplace_back(uniform(rng), uniform(rng), uniform(rng));
  return cloud;
}

TEST(PclEstimator, BadInputSetsTheIdentityAndSaysWhy) {
  const pcl::PointCloud<pcl::PointXYZ> cloud = randomCloud(10, 1);
  const pcl::PointCloud<pcl::PointXYZ> moved = transformed(cloud, pclTestPose());
  XyzEstimator estimator;
  Eigen::Matrix4d T = Eigen::Matrix4d::Constant(7.0);
  auto expectIdentityWith = [&](const std::string& message) {
    EXPECT_EQ(T, Eigen::Matrix4d::Identity());
    const RegistrationResult certificate = estimator.lastCertificate();
    EXPECT_EQ(certificate.status, RegistrationStatus::kInvalidInput);
    EXPECT_EQ(certificate.message(), message);
    T = Eigen::Matrix4d::Constant(7.0);
  };
  estimator.estimateRigidTransformation(cloud, moved, pcl::Correspondences{}, T);
  expectIdentityWith("no correspondences");
  estimator.estimateRigidTransformation(cloud, randomCloud(9, 2), T);
  expectIdentityWith("source and target clouds differ in size (10 and 9 points)");
  estimator.estimateRigidTransformation(cloud, pcl::Indices{0, 1}, moved, T);
  expectIdentityWith("source indices and target cloud differ in size (2 and 10)");
  estimator.estimateRigidTransformation(cloud, pcl::Indices{0, 1}, moved, pcl::Indices{0}, T);
  expectIdentityWith("source and target indices differ in size (2 and 1)");
  estimator.estimateRigidTransformation(cloud, pcl::Indices{0, 1, 2}, moved, pcl::Indices{0, 1, 10},
                                        T);
  expectIdentityWith("correspondence 2: index out of range");
  estimator.estimateRigidTransformation(cloud, pcl::Indices{0, 1}, moved, pcl::Indices{0, 1}, T);
  expectIdentityWith(
      "too few correspondences: m_hat = 3 x 2 points + 2 x 0 lines + 0 planes = 6 (at least 7 "
      "needed)");
  estimator.setWeights({1.0, 2.0});
  estimator.estimateRigidTransformation(cloud, moved, T);
  expectIdentityWith("weights: 2 given for 10 correspondences");
  std::vector<double> weights(10, 1.0);
  weights[4] = -1.0;
  estimator.setWeights(weights);
  estimator.estimateRigidTransformation(cloud, moved, T);
  expectIdentityWith("correspondence 4: negative weight");
  estimator.setWeights({});
  estimator.setMetric(Metric::kPointToPlane);
  estimator.estimateRigidTransformation(cloud, moved, T);
  expectIdentityWith("point-to-plane needs target normals: the target point type has none");
  estimator.setMetric(Metric::kMixed);
  estimator.estimateRigidTransformation(cloud, moved, T);
  expectIdentityWith("mixed metric: 0 target primitives for a target cloud of 10 points");
  estimator.setMetric(Metric::kPointToPoint);
  pcl::PointCloud<pcl::PointXYZ> all_nan = cloud;
  for (auto& p : all_nan) p.x = std::numeric_limits<float>::quiet_NaN();
  estimator.estimateRigidTransformation(all_nan, moved, T);
  expectIdentityWith("no finite correspondences (10 skipped)");
}

TEST(PclEstimator, NonFinitePointsAndNormalsAreSkippedNotPropagated) {
  pcl::PointCloud<pcl::PointNormal> source = smoothSurface();
  const Eigen::Isometry3d truth = pclTestPose();
  pcl::PointCloud<pcl::PointNormal> target = transformed(source, truth);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  source[3].x = nan;
  target[10].z = nan;
  target[20].normal_x = nan;
  target[30].getNormalVector3fMap().setZero();
  TransformationEstimationCertified<pcl::PointNormal, pcl::PointNormal, double> estimator;
  Eigen::Matrix4d T;
  estimator.estimateRigidTransformation(source, target, T);
  EXPECT_EQ(estimator.lastSkippedCount(), 4u);
  EXPECT_TRUE(estimator.lastCertificate().certified());
  EXPECT_LE(rotationError(T, truth), 1e-6);
}

TEST(PclEstimator, DegenerateInputStillSetsAPoseAndSaysWhy) {
  // All points identical: the rotation is not observable.
  pcl::PointCloud<pcl::PointXYZ> same(20, 1, pcl::PointXYZ(1.0f, 2.0f, 3.0f));
  XyzEstimator estimator;
  Eigen::Matrix4d T = Eigen::Matrix4d::Constant(7.0);
  estimator.estimateRigidTransformation(same, same, T);
  EXPECT_EQ(estimator.lastCertificate().status, RegistrationStatus::kDegenerate);
  EXPECT_TRUE(T.allFinite());
  EXPECT_LE(
      (T.topLeftCorner<3, 3>().transpose() * T.topLeftCorner<3, 3>() - Eigen::Matrix3d::Identity())
          .norm(),
      1e-12);
}

// Robust mode on 40 correspondences of which 12 are wrong and one has a NaN point: the pose of
// the 27 right ones, their indices among the correspondences, the NaN one skipped; bad bounds are
// errors that give the identity; clearRobust is least squares again.
TEST(PclEstimator, RobustModeFindsTheInliersAmongTheCorrespondences) {
  const pcl::PointCloud<pcl::PointXYZ> source = randomCloud(40, 5);
  pcl::PointCloud<pcl::PointXYZ> target = transformed(source, pclTestPose());
  const pcl::PointCloud<pcl::PointXYZ> wrong = randomCloud(40, 6);
  std::vector<std::size_t> right;
  pcl::Correspondences correspondences;
  for (int k = 0; k < 40; ++k) {
    const int i = 39 - k;  // not in the clouds' order
    correspondences.emplace_back(i, i, 0.0f);
    if (k % 3 == 1) {
      target[i].getVector3fMap() = 3.0f * wrong[i].getVector3fMap();
    } else if (k != 4) {
      right.push_back(static_cast<std::size_t>(k));
    }
  }
  target[35].x = std::numeric_limits<float>::quiet_NaN();  // correspondence k = 4
  XyzEstimator estimator;
  estimator.setNoiseBound(1e-4);
  Eigen::Matrix4d T;
  estimator.estimateRigidTransformation(source, target, correspondences, T);
  const Eigen::Isometry3d truth = pclTestPose();
  EXPECT_LE(geodesicAngle(T.topLeftCorner<3, 3>(), truth.linear()), 1e-5);
  EXPECT_LE((T.topRightCorner<3, 1>() - truth.translation()).norm(), 1e-5);
  EXPECT_TRUE(estimator.lastCertificate().certified()) << estimator.lastCertificate().message();
  EXPECT_EQ(estimator.lastRobustResult().inliers, right);
  EXPECT_EQ(estimator.lastSkippedCount(), 1u);
  Eigen::Matrix4d plain;
  estimator.clearRobust();
  estimator.estimateRigidTransformation(source, target, correspondences, plain);
  EXPECT_GT(geodesicAngle(plain.topLeftCorner<3, 3>(), truth.linear()), 1e-2);
  for (const double bound : {-1.0, std::numeric_limits<double>::infinity()}) {
    estimator.setNoiseBound(bound);
    estimator.estimateRigidTransformation(source, target, correspondences, T);
    EXPECT_EQ(T, Eigen::Matrix4d::Identity());
    EXPECT_EQ(estimator.lastCertificate().status, RegistrationStatus::kInvalidInput);
    EXPECT_EQ(estimator.lastCertificate().reason,
              "the noise bound must be a positive finite number");
  }
}

TEST(PclEstimator, CorrespondenceWeightIsReadOnlyAfterOptIn) {
  const pcl::PointCloud<pcl::PointXYZ> source = randomCloud(30, 3);
  pcl::PointCloud<pcl::PointXYZ> target = transformed(source, pclTestPose());
  std::mt19937 rng(4);
  std::normal_distribution<float> noise(0.0f, 0.05f);
  for (auto& p : target) p.getVector3fMap() += Eigen::Vector3f(noise(rng), noise(rng), noise(rng));
  pcl::Correspondences correspondences;
  std::vector<double> weights;
  for (int i = 0; i < 30; ++i) {
    correspondences.emplace_back(i, i, 0.0f);
    correspondences.back().weight = static_cast<float>(1 + i % 5);  // the union with `distance`
    weights.push_back(1.0 + i % 5);
  }
  XyzEstimator estimator;
  Eigen::Matrix4d ignored, unweighted, opted_in, explicit_weights;
  estimator.estimateRigidTransformation(source, target, correspondences, ignored);
  estimator.estimateRigidTransformation(source, target, unweighted);
  estimator.setUseCorrespondenceWeights(true);
  estimator.estimateRigidTransformation(source, target, correspondences, opted_in);
  estimator.setUseCorrespondenceWeights(false);
  estimator.setWeights(weights);
  estimator.estimateRigidTransformation(source, target, correspondences, explicit_weights);
  EXPECT_LE((ignored - unweighted).norm(), 1e-12);
  EXPECT_LE((opted_in - explicit_weights).norm(), 1e-12);
  EXPECT_GE((opted_in - unweighted).norm(), 1e-6);  // the weights do change the answer
}

TEST(PclEstimator, SeparateInstancesInThreadsGiveTheSerialAnswers) {
  std::vector<pcl::PointCloud<pcl::PointXYZ>> sources, targets;
  for (unsigned k = 0; k < 8; ++k) {
    sources.push_back(randomCloud(50, 10 + k));
    targets.push_back(transformed(sources.back(), pclTestPose()));
  }
  // Each instance solves the whole sequence: a warm start depends on the estimate before.
  auto solveAll = [&](std::vector<Eigen::Matrix4d>& out) {
    XyzEstimator estimator;
    for (std::size_t k = 0; k < sources.size(); ++k) {
      estimator.estimateRigidTransformation(sources[k], targets[k], out[k]);
    }
  };
  std::vector<Eigen::Matrix4d> serial(sources.size());
  solveAll(serial);
  std::vector<std::vector<Eigen::Matrix4d>> parallel(4, serial);
  std::vector<std::thread> threads;
  for (std::size_t t = 0; t < 4; ++t) threads.emplace_back([&, t] { solveAll(parallel[t]); });
  for (std::thread& thread : threads) thread.join();
  for (std::size_t t = 0; t < 4; ++t) {
    for (std::size_t k = 0; k < sources.size(); ++k) EXPECT_EQ(serial[k], parallel[t][k]);
  }
}

TEST(PclPrimitives, PlanesEdgesAndCornersOfABoxAreLabelled) {
  // The outside of a 2 x 2 x 2 box sampled every 0.05: faces, edges and corners.
  pcl::PointCloud<pcl::PointXYZ> box;
  const int n = 40;
  for (int i = 0; i <= n; ++i) {
    for (int j = 0; j <= n; ++j) {
      const float a = -1.0f + 2.0f * static_cast<float>(i) / n;
      const float b = -1.0f + 2.0f * static_cast<float>(j) / n;
      for (const float side : {-1.0f, 1.0f}) {
        box.emplace_back(side, a, b);
        if (std::abs(a) < 1.0f) box.emplace_back(a, side, b);
        if (std::abs(a) < 1.0f && std::abs(b) < 1.0f) box.emplace_back(a, b, side);
      }
    }
  }
  const std::vector<PointPrimitive> labels = classifyPrimitives(box);
  ASSERT_EQ(labels.size(), box.size());
  int face_points = 0, face_planes = 0, good_normals = 0;
  for (std::size_t i = 0; i < box.size(); ++i) {
    const Eigen::Vector3f p = box[i].getVector3fMap();
    const int on_faces = static_cast<int>((p.cwiseAbs().array() > 0.999f).count());
    const bool interior = (p.cwiseAbs().array() < 0.8f).count() == 2;
    if (on_faces == 1 && interior) {
      ++face_points;
      if (labels[i].type == PrimitiveType::kPlane) {
        ++face_planes;
        Eigen::Index axis = 0;
        p.cwiseAbs().maxCoeff(&axis);
        good_normals +=
            std::abs(labels[i].direction.dot(Eigen::Vector3f::Unit(axis))) > 0.999f ? 1 : 0;
      }
    }
  }
  EXPECT_GT(face_points, 1000);
  EXPECT_EQ(face_planes, face_points);
  EXPECT_EQ(good_normals, face_planes);
  // Edges (two faces, l0 / l1 about 0.34 at 20 neighbours) and corners (three faces, about
  // 0.47) are planes under the default plane_ratio, normal on the bisector of the faces; under
  // plane_ratio 0.05 they are points.
  ClassifySettings strict;
  strict.plane_ratio = 0.05;
  const std::vector<PointPrimitive> strict_labels = classifyPrimitives(box, strict);
  int edge_points = 0, corners = 0, planes = 0, bisector_normals = 0, strict_points = 0;
  for (std::size_t i = 0; i < box.size(); ++i) {
    const Eigen::Vector3f p = box[i].getVector3fMap();
    const Eigen::Array3f on_face = (p.cwiseAbs().array() > 0.999f).cast<float>();
    const bool edge_middle = on_face.sum() == 2.0f && (p.cwiseAbs().array() < 0.5f).count() == 1;
    const bool corner = on_face.sum() == 3.0f;
    if (!edge_middle && !corner) continue;
    edge_points += edge_middle ? 1 : 0;
    corners += corner ? 1 : 0;
    const Eigen::Vector3f bisector = (on_face * p.array().sign()).matrix().normalized();
    if (labels[i].type == PrimitiveType::kPlane) {
      ++planes;
      bisector_normals += std::abs(labels[i].direction.dot(bisector)) > 0.99f ? 1 : 0;
    }
    strict_points += strict_labels[i].type == PrimitiveType::kPoint ? 1 : 0;
  }
  EXPECT_GT(edge_points, 100);
  EXPECT_EQ(corners, 8);
  EXPECT_EQ(planes, edge_points + corners);
  EXPECT_EQ(bisector_normals, edge_points + corners);
  EXPECT_EQ(strict_points, edge_points + corners);
  // Lines need a thin structure: a sampled segment.
  pcl::PointCloud<pcl::PointXYZ> segment;
  for (int i = 0; i < 100; ++i) {
    const float s = 0.01f * static_cast<float>(i);
    segment.emplace_back(s, 2.0f * s, -s);
  }
  const std::vector<PointPrimitive> segment_labels = classifyPrimitives(segment);
  const Eigen::Vector3f direction = Eigen::Vector3f(1.0f, 2.0f, -1.0f).normalized();
  for (std::size_t i = 0; i < segment.size(); ++i) {
    EXPECT_EQ(segment_labels[i].type, PrimitiveType::kLine);
    EXPECT_GT(std::abs(segment_labels[i].direction.dot(direction)), 0.999f);
  }
}

TEST(PclEstimator, ASinglePointIsTooFewAndGivesTheIdentity) {
  const pcl::PointCloud<pcl::PointXYZ> one(1, 1, pcl::PointXYZ(1.0f, 2.0f, 3.0f));
  XyzEstimator estimator;
  Eigen::Matrix4d T = Eigen::Matrix4d::Constant(7.0);
  estimator.estimateRigidTransformation(one, one, T);
  EXPECT_EQ(T, Eigen::Matrix4d::Identity());
  EXPECT_EQ(estimator.lastCertificate().message(),
            "too few correspondences: m_hat = 3 x 1 points + 2 x 0 lines + 0 planes = 3 (at least "
            "7 needed)");
}

TEST(PclEstimator, OrganisedCloudWithHolesIsRegisteredFromItsFinitePoints) {
  // A 40 x 30 organised depth image of a smooth surface with a band of invalid pixels.
  pcl::PointCloud<pcl::PointXYZ> source(40, 30);
  for (std::uint32_t v = 0; v < 30; ++v) {
    for (std::uint32_t u = 0; u < 40; ++u) {
      const float x = 0.05f * static_cast<float>(u);
      const float y = 0.05f * static_cast<float>(v);
      source(u, v) = pcl::PointXYZ(x, y, 1.0f + 0.3f * std::sin(3.0f * x) * std::cos(2.0f * y));
    }
  }
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (std::uint32_t u = 10; u < 20; ++u) {
    for (std::uint32_t v = 0; v < 30; ++v) source(u, v) = pcl::PointXYZ(nan, nan, nan);
  }
  source.is_dense = false;
  const Eigen::Isometry3d truth = pclTestPose();
  const pcl::PointCloud<pcl::PointXYZ> target = transformed(source, truth);
  ASSERT_TRUE(target.isOrganized());
  XyzEstimator estimator;
  Eigen::Matrix4d T;
  estimator.estimateRigidTransformation(source, target, T);
  EXPECT_EQ(estimator.lastSkippedCount(), 300u);
  EXPECT_TRUE(estimator.lastCertificate().certified());
  EXPECT_LE(rotationError(T, truth), 1e-6);
}

using Features = pcl::PointCloud<pcl::FPFHSignature33>;

// Features that identify points: random histograms, the target's a copy of the source's with
// four fifths of them permuted among their points, so that mutual matching gives the true
// match for one point in five and a wrong one for the rest. Source: 300 points in a cube;
// target: the source moved by 150 degrees (no guess) with noise sigma 0.002.
TEST(PclFeatureRegistration, IdentifyingFeaturesWithFourFifthsWrongGiveThePose) {
  std::mt19937_64 rng(120);
  std::uniform_real_distribution<float> cube(-1.0f, 1.0f), unit(0.0f, 1.0f);
  std::normal_distribution<float> noise(0.0f, 0.002f);
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(150.0 * M_PI / 180.0, Eigen::Vector3d(1.0, 2.0, -0.5).normalized())
          .toRotationMatrix();
  const Eigen::Vector3d t(0.3, -0.7, 1.1);
  auto source = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  auto target = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  auto source_features = std::make_shared<Features>();
  for (int i = 0; i < 300; ++i) {
    const pcl::PointXYZ x(cube(rng), cube(rng), cube(rng));
    const Eigen::Vector3f y = (R * x.getVector3fMap().cast<double>() + t).cast<float>() +
                              Eigen::Vector3f(noise(rng), noise(rng), noise(rng));
    source->push_back(x);
    target->push_back(pcl::PointXYZ(y.x(), y.y(), y.z()));
    pcl::FPFHSignature33 feature;
    for (float& bin : feature.histogram) bin = unit(rng);
    source_features->push_back(feature);
  }
  auto target_features = std::make_shared<Features>(*source_features);
  std::vector<std::size_t> wrong;
  for (std::size_t i = 0; i < 300; ++i) {
    if (i % 5 != 0) wrong.push_back(i);
  }
  std::vector<std::size_t> shuffled = wrong;
  std::shuffle(shuffled.begin(), shuffled.end(), rng);
  for (std::size_t k = 0; k < wrong.size(); ++k) {
    (*target_features)[wrong[k]] = (*source_features)[shuffled[k]];
  }
  FeatureRegistration<pcl::PointXYZ, pcl::PointXYZ, pcl::FPFHSignature33> registration;
  registration.setInputSource(source);
  registration.setInputTarget(target);
  registration.setSourceFeatures(source_features);
  registration.setTargetFeatures(target_features);
  registration.setNoiseBound(0.02);
  pcl::PointCloud<pcl::PointXYZ> aligned;
  registration.align(aligned);
  ASSERT_TRUE(registration.hasConverged()) << registration.lastReason();
  EXPECT_EQ(registration.lastMatchCount(), 300u);
  const RobustResult& robust = registration.lastRobustResult();
  EXPECT_EQ(robust.status, RegistrationStatus::kCertified);
  EXPECT_GE(robust.inliers.size(), 60u);
  EXPECT_LE(robust.inliers.size(), 62u);  // a wrong match may fall within the bound
  const Eigen::Matrix4d T = registration.lastTransformation();
  EXPECT_LE(geodesicAngle(T.topLeftCorner<3, 3>(), R), 0.2 * test::kDegree);
  EXPECT_LE((T.topRightCorner<3, 1>() - t).norm(), 0.01);
  EXPECT_TRUE(registration.getFinalTransformation().isApprox(T.cast<float>()));
  // With the certified ICP after it: the same pose, the last step certified.
  registration.setRefinement(20, 0.05);
  registration.align(aligned);
  ASSERT_TRUE(registration.hasConverged()) << registration.lastReason();
  EXPECT_EQ(registration.lastRefinementResult().status, RegistrationStatus::kCertified);
  EXPECT_LE(geodesicAngle(registration.lastTransformation().topLeftCorner<3, 3>(), R),
            0.2 * test::kDegree);

  // Features missing or not one per point: not converged, and why.
  FeatureRegistration<pcl::PointXYZ, pcl::PointXYZ, pcl::FPFHSignature33> unset;
  unset.setInputSource(source);
  unset.setInputTarget(target);
  unset.align(aligned);
  EXPECT_FALSE(unset.hasConverged());
  EXPECT_EQ(unset.lastReason(), "no source or target features set");
  unset.setSourceFeatures(source_features);
  unset.setTargetFeatures(std::make_shared<Features>());
  unset.align(aligned);
  EXPECT_FALSE(unset.hasConverged());
  EXPECT_EQ(unset.lastReason(), "the features are not one per point of their cloud");
}

// alignClouds derives the lengths it is not given from the clouds' size (NaN points ignored),
// keeps the ones it is given, and says why when it cannot try.
TEST(PclCloudAlignment, DerivesUnsetLengthsFromTheSizeAndReportsWhyItCannotTry) {
  std::mt19937_64 rng(121);
  std::uniform_real_distribution<float> box(0.0f, 1.0f);
  pcl::PointCloud<pcl::PointNormal> source, target;
  for (int i = 0; i < 400; ++i) {
    pcl::PointNormal point;
    point.getVector3fMap() = Eigen::Vector3f(2.0f * box(rng), box(rng), 0.5f * box(rng));
    source.push_back(point);
    target.push_back(point);
  }
  // The corners make the bounding box exactly [0, 2] x [0, 1] x [0, 0.5].
  for (const Eigen::Vector3f& corner : {Eigen::Vector3f(0, 0, 0), Eigen::Vector3f(2, 1, 0.5)}) {
    pcl::PointNormal point;
    point.getVector3fMap() = corner;
    target.push_back(point);
  }
  pcl::PointNormal far_nan;
  far_nan.x = std::numeric_limits<float>::quiet_NaN();
  far_nan.y = far_nan.z = 1e6f;
  target.push_back(far_nan);
  const double diagonal = std::sqrt(4.0 + 1.0 + 0.25);
  CloudAlignmentSettings settings;
  settings.icp_iterations = 0;
  settings.noise_bound = 0.07;
  const CloudAlignmentResult result = alignClouds(source, target, settings);
  EXPECT_NEAR(result.diagonal, diagonal, 1e-6);
  const double voxel = diagonal / 40.0;
  EXPECT_NEAR(result.settings.voxel, voxel, 1e-6);
  EXPECT_NEAR(result.settings.normal_radius, 2.0 * voxel, 1e-6);
  EXPECT_NEAR(result.settings.feature_radius, 5.0 * voxel, 1e-6);
  EXPECT_NEAR(result.settings.icp_distance, 1.5 * voxel, 1e-6);
  EXPECT_EQ(result.settings.noise_bound, 0.07);
  EXPECT_LE(result.downsampled_source_points, source.size());
  EXPECT_LE(result.source_points, result.downsampled_source_points);

  CloudAlignmentSettings bad;
  bad.voxel = -1.0;
  const CloudAlignmentResult invalid = alignClouds(source, target, bad);
  EXPECT_FALSE(invalid.converged);
  EXPECT_EQ(invalid.robust.status, RegistrationStatus::kInvalidInput);
  EXPECT_EQ(invalid.diagonal, 0.0);
  EXPECT_NE(invalid.reason.find("invalid settings"), std::string::npos) << invalid.reason;

  pcl::PointCloud<pcl::PointNormal> one_point;
  one_point.push_back(source[0]);
  one_point.push_back(source[0]);
  const CloudAlignmentResult flat = alignClouds(one_point, one_point);
  EXPECT_FALSE(flat.converged);
  EXPECT_EQ(flat.reason, "the clouds have no extent");
  EXPECT_EQ(flat.final_certificate.status, RegistrationStatus::kInvalidInput);
}

}  // namespace
}  // namespace certreg
