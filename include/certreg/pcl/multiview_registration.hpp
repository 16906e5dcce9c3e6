#pragma once

// Certified multi-view registration of point clouds, a counterpart of pcl::registration::LUM:
// clouds with initial poses, nearest-neighbour point pairs between every two overlapping clouds,
// and the joint point-to-point cost sum ||T_i p - T_j q||^2 solved globally with a certificate
// (certreg::solvePoseGraph on its point pairs), the pairs found again at the new poses until the
// poses settle (docs/posegraph.md).

#include <pcl/correspondence.h>
#include <pcl/point_cloud.h>

#include <Eigen/Core>
#include <cstddef>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "certreg/posegraph/pose_graph_solver.hpp"

namespace certreg {

struct MultiViewSettings {
  /// Points farther apart than this (in the world frame, at the current poses) are not paired;
  /// must be positive.
  double max_correspondence_distance = 0.0;
  /// Two clouds are linked when at least this fraction of the smaller one's points is paired.
  double min_overlap = 0.1;
  int max_iterations = 30;  ///< pairings and certified solves, at most
  /// Pair the clouds without given correspondences by nearest neighbours; when false only the
  /// given ones (setCorrespondences) are used.
  bool find_correspondences = true;
  /// Converged when no pose moves by more than these between two solves.
  double translation_tolerance = 1e-7;
  double rotation_tolerance = 1e-7;  ///< radians
  PoseGraphSettings graph;
};

enum class MultiViewStatus {
  kConverged,     ///< the poses settled; the last solve certified
  kNotConverged,  ///< max_iterations reached; the last solve certified
  kNotCertified,  ///< a solve was not certified (graph.reason says why); its poses are kept
  kInvalidInput,  ///< no clouds, a bad setting, or clouds not linked into one graph
};
const char* toString(MultiViewStatus status);

struct MultiViewResult {
  MultiViewStatus status = MultiViewStatus::kInvalidInput;
  std::string reason;  ///< why the status is not kConverged
  /// T_world_cloud for each cloud, cloud 0 kept at its initial pose.
  std::vector<Eigen::Matrix4d> poses;
  /// The clouds linked by point pairs in the last solve, (i, j) with i < j.
  std::vector<std::pair<std::size_t, std::size_t>> links;
  std::size_t point_pairs = 0;  ///< in the last solve
  int iterations = 0;
  PoseGraphResult graph;  ///< the last solve: certificate, cost, lower bound, gap
  /// The last solve's problem: its point pairs, in the clouds' frames, poses relative to cloud
  /// 0's initial pose.
  PoseGraph problem;

  bool certified() const {
    return status == MultiViewStatus::kConverged || status == MultiViewStatus::kNotConverged;
  }
};

template <typename PointT>
class MultiViewRegistration {
 public:
  using Cloud = pcl::PointCloud<PointT>;
  using CloudConstPtr = typename Cloud::ConstPtr;

  /// Adds a cloud (in its own frame) with its initial pose T_world_cloud; returns its index.
  std::size_t addPointCloud(const CloudConstPtr& cloud,
                            const Eigen::Matrix4d& initial_pose = Eigen::Matrix4d::Identity());
  /// Fixed correspondences between two clouds, as pcl::registration::LUM takes them: each
  /// query index a point of `source`, its match index a point of `target`. They replace the
  /// nearest-neighbour pairs of that pair of clouds in every solve.
  void setCorrespondences(std::size_t source, std::size_t target,
                          const pcl::Correspondences& correspondences);
  void setSettings(const MultiViewSettings& settings) { settings_ = settings; }
  const MultiViewSettings& settings() const { return settings_; }
  std::size_t size() const { return clouds_.size(); }

  MultiViewResult compute() const;

 private:
  std::vector<CloudConstPtr> clouds_;
  std::vector<Eigen::Matrix4d> initial_poses_;
  // (i, j) with i < j: point pairs (index in cloud i, index in cloud j).
  std::map<std::pair<std::size_t, std::size_t>, std::vector<std::pair<int, int>>> given_;
  MultiViewSettings settings_;
};

}  // namespace certreg

#ifdef PCL_NO_PRECOMPILE
#include "certreg/pcl/impl/multiview_registration.hpp"
#endif
