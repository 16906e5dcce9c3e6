#include <gtest/gtest.h>
#include <pcl/io/pcd_io.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp.h>
#include <pcl/registration/lum.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <random>

#include "certreg/pcl/multiview_registration.hpp"
#include "certreg/tools/synthetic.hpp"

namespace certreg {
namespace {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;

double angleBetween(const Eigen::Matrix3d& A, const Eigen::Matrix3d& B) {
  return Eigen::AngleAxisd(A.transpose() * B).angle();
}

Eigen::Matrix4d poseOf(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = R;
  T.topRightCorner<3, 1>() = t;
  return T;
}

// Summed rotation (rad) and translation errors of poses 1.. against the truth.
std::pair<double, double> errorsOf(const std::vector<Eigen::Matrix4d>& poses,
                                   const std::vector<Eigen::Matrix4d>& truth) {
  double rotation = 0.0, translation = 0.0;
  for (std::size_t k = 1; k < poses.size(); ++k) {
    rotation += angleBetween(poses[k].topLeftCorner<3, 3>(), truth[k].topLeftCorner<3, 3>());
    translation += (poses[k].topRightCorner<3, 1>() - truth[k].topRightCorner<3, 1>()).norm();
  }
  return {rotation, translation};
}

// Nearest neighbours of source's points (at T_world_source) in target (at T_world_target)
// within `distance`, as LUM's correspondences (query: source, match: target).
pcl::CorrespondencesPtr nearest(const Cloud::Ptr& source, const Cloud::Ptr& target,
                                double distance) {
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(target);
  auto correspondences = std::make_shared<pcl::Correspondences>();
  std::vector<int> index(1);
  std::vector<float> squared(1);
  for (std::size_t k = 0; k < source->size(); ++k) {
    if (tree.nearestKSearch((*source)[k], 1, index, squared) == 1 &&
        squared[0] <= distance * distance) {
      correspondences->emplace_back(static_cast<int>(k), index[0], squared[0]);
    }
  }
  return correspondences;
}

constexpr std::size_t kCrops = 12;
constexpr double kDistance = 0.005;  // pairs within

struct BunnyCrops {
  std::vector<Eigen::Matrix4d> truth, initial;
  std::vector<Cloud::Ptr> crops;
};

// Twelve crops of bun0 by the angle about its viewing (z) axis through the centroid, 75 degrees
// wide every 30 (a loop of overlapping views; the 397 points of PCL's test scan), each point
// seen with its own 0.3 mm noise, in its crop's frame at a known pose; the initial poses 1 degree
// and 2 mm off (fine registration: the scan's points are about 7 mm apart, and from 3 degrees
// and 5 mm the methods compared below drift).
BunnyCrops bunnyCrops(const std::filesystem::path& file) {
  Cloud scan;
  EXPECT_EQ(pcl::io::loadPCDFile(file.string(), scan), 0);
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const pcl::PointXYZ& p : scan) centre += p.getVector3fMap().cast<double>();
  centre /= static_cast<double>(scan.size());
  constexpr double kInitialDegrees = 1.0;
  constexpr double kInitialOffset = 0.002;
  std::mt19937_64 rng(61);
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  BunnyCrops out;
  std::vector<Eigen::Matrix4d>& truth = out.truth;
  std::vector<Eigen::Matrix4d>& initial = out.initial;
  std::vector<Cloud::Ptr>& crops = out.crops;
  truth.resize(kCrops);
  initial.resize(kCrops);
  crops.resize(kCrops);
  for (std::size_t k = 0; k < kCrops; ++k) {
    truth[k] =
        k == 0 ? Eigen::Matrix4d::Identity()
               : poseOf(Eigen::AngleAxisd(0.3 * uniform(rng), Eigen::Vector3d::UnitY()) *
                            Eigen::AngleAxisd(0.2 * normal(rng), Eigen::Vector3d::UnitX()).matrix(),
                        0.02 * Eigen::Vector3d(normal(rng), normal(rng), normal(rng)));
    const Eigen::Matrix4d to_crop = truth[k].inverse();
    crops[k] = std::make_shared<Cloud>();
    const double middle = 2.0 * M_PI * static_cast<double>(k) / kCrops;
    for (const pcl::PointXYZ& p : scan) {
      const Eigen::Vector3d x = p.getVector3fMap().cast<double>();
      const double angle = std::atan2(x.y() - centre.y(), x.x() - centre.x());
      if (std::abs(std::remainder(angle - middle, 2.0 * M_PI)) > 37.5 * M_PI / 180.0) continue;
      const Eigen::Vector3d seen = to_crop.topLeftCorner<3, 3>() * x +
                                   to_crop.topRightCorner<3, 1>() +
                                   3e-4 * Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
      crops[k]->push_back(pcl::PointXYZ(static_cast<float>(seen.x()), static_cast<float>(seen.y()),
                                        static_cast<float>(seen.z())));
    }
    const Eigen::Vector3d w(normal(rng), normal(rng), normal(rng));
    initial[k] =
        k == 0
            ? truth[0]
            : truth[k] *
                  poseOf(Eigen::AngleAxisd(kInitialDegrees * M_PI / 180.0, w.normalized())
                             .toRotationMatrix(),
                         kInitialOffset *
                             Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized());
  }

  return out;
}

TEST(MultiViewRegistration, BunnyCropsCertifiedBelowChainingAndAsCloseAsLum) {
  const std::filesystem::path file = std::filesystem::path(CERTREG_SHARED_DATA_DIR) / "bun0.pcd";
  if (!std::filesystem::exists(file)) {
    GTEST_SKIP() << "no " << file << " (the shared data folder is absent)";
  }
  const auto [truth, initial, crops] = bunnyCrops(file);
  const double distance = kDistance;

  MultiViewRegistration<pcl::PointXYZ> multiview;
  for (std::size_t k = 0; k < kCrops; ++k) multiview.addPointCloud(crops[k], initial[k]);
  MultiViewSettings settings;
  settings.max_correspondence_distance = distance;
  multiview.setSettings(settings);
  const MultiViewResult result = multiview.compute();
  ASSERT_TRUE(result.certified()) << toString(result.status) << ": " << result.reason;
  EXPECT_EQ(result.status, MultiViewStatus::kConverged) << result.reason;
  EXPECT_GE(result.links.size(), kCrops);  // the loop closes

  // Chained pairwise ICP (PCL's), crop k onto crop k - 1 from the initial relative pose.
  std::vector<Eigen::Matrix4d> chained(kCrops, truth[0]);
  for (std::size_t k = 1; k < kCrops; ++k) {
    pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ, double> icp;
    icp.setInputSource(crops[k]);
    icp.setInputTarget(crops[k - 1]);
    icp.setMaxCorrespondenceDistance(distance);
    icp.setMaximumIterations(100);
    icp.setTransformationEpsilon(1e-12);
    Cloud aligned;
    icp.align(aligned, initial[k - 1].inverse() * initial[k]);
    chained[k] = chained[k - 1] * icp.getFinalTransformation();
  }

  // LUM on the clouds at the initial poses, its correspondences found again at its poses for
  // five rounds of at most 20 iterations.
  std::vector<Cloud::Ptr> placed(kCrops);
  pcl::registration::LUM<pcl::PointXYZ> lum;
  for (std::size_t k = 0; k < kCrops; ++k) {
    placed[k] = std::make_shared<Cloud>();
    pcl::transformPointCloud(*crops[k], *placed[k], initial[k]);
    lum.addPointCloud(placed[k]);
  }
  lum.setMaxIterations(20);
  lum.setConvergenceThreshold(0.0f);
  for (int round = 0; round < 5; ++round) {
    std::vector<Cloud::Ptr> moved(kCrops);
    for (std::size_t k = 0; k < kCrops; ++k) {
      moved[k] = std::make_shared<Cloud>();
      pcl::transformPointCloud(*placed[k], *moved[k], lum.getTransformation(k));
    }
    for (const auto& [i, j] : result.links) {
      lum.setCorrespondences(j, i, nearest(moved[j], moved[i], distance));
    }
    lum.compute();
  }
  std::vector<Eigen::Matrix4d> lum_poses(kCrops);
  for (std::size_t k = 0; k < kCrops; ++k) {
    lum_poses[k] = lum.getTransformation(k).matrix().cast<double>() * initial[k];
  }

  const auto [rotation, translation] = errorsOf(result.poses, truth);
  const auto [chained_rotation, chained_translation] = errorsOf(chained, truth);
  const auto [lum_rotation, lum_translation] = errorsOf(lum_poses, truth);
  const auto [initial_rotation, initial_translation] = errorsOf(initial, truth);
  // Below chaining's drift; as close to the truth as LUM (the same joint point-to-point
  // objective, solved locally; which is closer varies with the noise, within 15% on seeds 61 to
  // 65); and, on the final point pairs, never costlier than LUM's poses: ours is the certified
  // global optimum there.
  EXPECT_LT(rotation, 0.5 * chained_rotation);
  EXPECT_LT(translation, 0.5 * chained_translation);
  EXPECT_LT(rotation, 1.25 * lum_rotation);
  EXPECT_LT(translation, 1.25 * lum_translation);
  std::vector<Pose> ours(kCrops), theirs(kCrops);
  for (std::size_t k = 0; k < kCrops; ++k) {
    ours[k] = {result.poses[k].topLeftCorner<3, 3>(), result.poses[k].topRightCorner<3, 1>()};
    theirs[k] = {lum_poses[k].topLeftCorner<3, 3>(), lum_poses[k].topRightCorner<3, 1>()};
  }
  const double our_cost = poseGraphCost(result.problem, ours);
  EXPECT_NEAR(our_cost, result.graph.cost, 1e-9 * our_cost);
  EXPECT_LE(result.graph.lower_bound, poseGraphCost(result.problem, theirs));
  EXPECT_LE(our_cost, poseGraphCost(result.problem, theirs));
  std::cout << "summed errors over " << kCrops - 1 << " poses (rad, m): certreg " << rotation
            << ", " << translation << "; chained ICP " << chained_rotation << ", "
            << chained_translation << "; LUM " << lum_rotation << ", " << lum_translation
            << "; initial " << initial_rotation << ", " << initial_translation << "; "
            << result.point_pairs << " point pairs, " << result.iterations << " solves, gap "
            << result.graph.relative_gap << "; joint cost " << result.graph.cost << " (LUM's poses "
            << poseGraphCost(result.problem, theirs) << ")\n";
}

TEST(MultiViewRegistration, GivenCorrespondencesAreSolvedGloballyWhereLumIsLocal) {
  // Fixed correspondences (the nearest neighbours at the true poses), as LUM takes them: the
  // certified joint optimum on them costs no more than LUM's poses, within two solves.
  const std::filesystem::path file = std::filesystem::path(CERTREG_SHARED_DATA_DIR) / "bun0.pcd";
  if (!std::filesystem::exists(file)) {
    GTEST_SKIP() << "no " << file << " (the shared data folder is absent)";
  }
  const auto [truth, initial, crops] = bunnyCrops(file);
  std::vector<Cloud::Ptr> at_truth(kCrops), placed(kCrops);
  pcl::registration::LUM<pcl::PointXYZ> lum;
  for (std::size_t k = 0; k < kCrops; ++k) {
    at_truth[k] = std::make_shared<Cloud>();
    pcl::transformPointCloud(*crops[k], *at_truth[k], truth[k]);
    placed[k] = std::make_shared<Cloud>();
    pcl::transformPointCloud(*crops[k], *placed[k], initial[k]);
    lum.addPointCloud(placed[k]);
  }
  MultiViewRegistration<pcl::PointXYZ> multiview;
  for (std::size_t k = 0; k < kCrops; ++k) multiview.addPointCloud(crops[k], initial[k]);
  for (std::size_t i = 0; i < kCrops; ++i) {
    for (std::size_t j = i + 1; j < kCrops; ++j) {
      const pcl::CorrespondencesPtr matches = nearest(at_truth[j], at_truth[i], kDistance);
      if (matches->size() < 10) continue;
      multiview.setCorrespondences(j, i, *matches);
      lum.setCorrespondences(j, i, matches);
    }
  }
  MultiViewSettings settings;
  settings.max_correspondence_distance = kDistance;
  settings.find_correspondences = false;
  multiview.setSettings(settings);
  const MultiViewResult result = multiview.compute();
  ASSERT_EQ(result.status, MultiViewStatus::kConverged) << result.reason;
  EXPECT_LE(result.iterations, 2);
  lum.setMaxIterations(50);
  lum.compute();
  std::vector<Pose> theirs(kCrops);
  for (std::size_t k = 0; k < kCrops; ++k) {
    const Eigen::Matrix4d T = lum.getTransformation(k).matrix().cast<double>() * initial[k];
    theirs[k] = {T.topLeftCorner<3, 3>(), T.topRightCorner<3, 1>()};
  }
  EXPECT_LE(result.graph.lower_bound, poseGraphCost(result.problem, theirs));
  EXPECT_LE(result.graph.cost, poseGraphCost(result.problem, theirs) * (1.0 + 1e-9));
  std::cout << "given correspondences: " << result.point_pairs << " point pairs, certified cost "
            << result.graph.cost << ", LUM's poses " << poseGraphCost(result.problem, theirs)
            << "\n";
  MultiViewRegistration<pcl::PointXYZ> bad;
  bad.addPointCloud(crops[0]);
  bad.addPointCloud(crops[1]);
  bad.setCorrespondences(1, 0, pcl::Correspondences{pcl::Correspondence(100000, 0, 0.0f)});
  bad.setSettings(settings);
  EXPECT_EQ(bad.compute().reason,
            "correspondences between clouds 0 and 1: a cloud or point index out of range");
}

TEST(MultiViewRegistration, RejectsWhatItCannotSolve) {
  MultiViewRegistration<pcl::PointXYZ> multiview;
  EXPECT_EQ(multiview.compute().status, MultiViewStatus::kInvalidInput);
  auto cloud = std::make_shared<Cloud>();
  for (int k = 0; k < 10; ++k) cloud->push_back(pcl::PointXYZ(static_cast<float>(k), 0.0f, 1.0f));
  multiview.addPointCloud(cloud);
  multiview.addPointCloud(cloud, poseOf(Eigen::Matrix3d::Identity(), Eigen::Vector3d(100, 0, 0)));
  MultiViewResult result = multiview.compute();
  EXPECT_EQ(result.status, MultiViewStatus::kInvalidInput);
  EXPECT_EQ(result.reason,
            "max_correspondence_distance must be positive and finite, min_overlap in [0, 1], "
            "max_iterations at least 1");
  MultiViewSettings settings;
  settings.max_correspondence_distance = 0.5;
  multiview.setSettings(settings);
  result = multiview.compute();  // 100 apart: no pairs, not one graph
  EXPECT_EQ(result.status, MultiViewStatus::kInvalidInput);
  EXPECT_NE(result.reason.find("do not make one graph"), std::string::npos) << result.reason;
}

}  // namespace
}  // namespace certreg
