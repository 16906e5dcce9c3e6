#pragma once

#include <pcl/kdtree/kdtree_flann.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <memory>

#include "certreg/pcl/multiview_registration.hpp"

namespace certreg {

template <typename PointT>
std::size_t MultiViewRegistration<PointT>::addPointCloud(const CloudConstPtr& cloud,
                                                         const Eigen::Matrix4d& initial_pose) {
  clouds_.push_back(cloud);
  initial_poses_.push_back(initial_pose);
  return clouds_.size() - 1;
}

template <typename PointT>
void MultiViewRegistration<PointT>::setCorrespondences(
    std::size_t source, std::size_t target, const pcl::Correspondences& correspondences) {
  std::vector<std::pair<int, int>>& pairs = given_[std::minmax(source, target)];
  pairs.clear();
  for (const pcl::Correspondence& c : correspondences) {
    if (source < target) {
      pairs.emplace_back(c.index_query, c.index_match);
    } else {
      pairs.emplace_back(c.index_match, c.index_query);
    }
  }
}

template <typename PointT>
MultiViewResult MultiViewRegistration<PointT>::compute() const {
  MultiViewResult result;
  const std::size_t n = clouds_.size();
  result.poses = initial_poses_;
  const MultiViewSettings& s = settings_;
  if (n == 0) {
    result.reason = "no clouds";
    return result;
  }
  if (!(s.max_correspondence_distance > 0.0) || !std::isfinite(s.max_correspondence_distance) ||
      !(s.min_overlap >= 0.0 && s.min_overlap <= 1.0) || s.max_iterations < 1) {
    result.reason =
        "max_correspondence_distance must be positive and finite, min_overlap in "
        "[0, 1], max_iterations at least 1";
    return result;
  }
  std::vector<pcl::KdTreeFLANN<PointT>> trees(n);
  for (std::size_t k = 0; k < n; ++k) {
    if (!clouds_[k] || clouds_[k]->empty()) {
      result.reason = "cloud " + std::to_string(k) + " is empty";
      return result;
    }
    trees[k].setInputCloud(clouds_[k]);
  }
  for (const auto& [clouds, pairs] : given_) {
    const auto [i, j] = clouds;
    bool valid = i != j && j < n;
    for (const auto& [a, b] : pairs) {
      valid = valid && a >= 0 && b >= 0 && static_cast<std::size_t>(a) < clouds_[i]->size() &&
              static_cast<std::size_t>(b) < clouds_[j]->size();
    }
    if (!valid) {
      result.reason = "correspondences between clouds " + std::to_string(i) + " and " +
                      std::to_string(j) + ": a cloud or point index out of range";
      return result;
    }
  }
  if (n == 1) {
    result.status = MultiViewStatus::kConverged;
    return result;
  }
  const float squared_distance =
      static_cast<float>(s.max_correspondence_distance * s.max_correspondence_distance);
  // Pose k relative to cloud 0's initial pose, the frame the graph solves in (pose 0 fixed).
  const Eigen::Matrix4d T_world_0 = initial_poses_[0];
  std::vector<Eigen::Matrix4d> T_0_k(n);
  for (std::size_t k = 0; k < n; ++k) T_0_k[k] = T_world_0.inverse() * initial_poses_[k];
  for (int iteration = 0; iteration < s.max_iterations; ++iteration) {
    // Each point of cloud j paired with its nearest neighbour in cloud i at the current poses.
    PoseGraph graph;
    graph.pose_count = n;
    result.links.clear();
    std::vector<int> index(1);
    std::vector<float> distance(1);
    for (std::size_t i = 0; i < n; ++i) {
      for (std::size_t j = i + 1; j < n; ++j) {
        std::vector<PosePointPair> pairs;
        if (const auto given = given_.find({i, j}); given != given_.end()) {
          for (const auto& [a, b] : given->second) {
            PosePointPair pair;
            pair.i = i;
            pair.j = j;
            pair.point_i =
                (*clouds_[i])[static_cast<std::size_t>(a)].getVector3fMap().template cast<double>();
            pair.point_j =
                (*clouds_[j])[static_cast<std::size_t>(b)].getVector3fMap().template cast<double>();
            if (pair.point_i.allFinite() && pair.point_j.allFinite()) pairs.push_back(pair);
          }
          if (pairs.empty()) continue;
          result.links.emplace_back(i, j);
          graph.point_pairs.insert(graph.point_pairs.end(), pairs.begin(), pairs.end());
          continue;
        }
        if (!s.find_correspondences) continue;
        const Eigen::Matrix4d T_i_j = T_0_k[i].inverse() * T_0_k[j];
        for (const PointT& point : *clouds_[j]) {
          if (!std::isfinite(point.x) || !std::isfinite(point.y) || !std::isfinite(point.z)) {
            continue;
          }
          const Eigen::Vector3d in_j = point.getVector3fMap().template cast<double>();
          const Eigen::Vector3d in_i =
              T_i_j.topLeftCorner<3, 3>() * in_j + T_i_j.topRightCorner<3, 1>();
          PointT query = point;
          query.getVector3fMap() = in_i.cast<float>();
          if (trees[i].nearestKSearch(query, 1, index, distance) != 1 ||
              distance[0] > squared_distance) {
            continue;
          }
          PosePointPair pair;
          pair.i = i;
          pair.j = j;
          pair.point_i = (*clouds_[i])[static_cast<std::size_t>(index[0])]
                             .getVector3fMap()
                             .template cast<double>();
          pair.point_j = in_j;
          pairs.push_back(pair);
        }
        const double smaller =
            static_cast<double>(std::min(clouds_[i]->size(), clouds_[j]->size()));
        if (pairs.empty() || static_cast<double>(pairs.size()) < s.min_overlap * smaller) continue;
        result.links.emplace_back(i, j);
        graph.point_pairs.insert(graph.point_pairs.end(), pairs.begin(), pairs.end());
      }
    }
    result.point_pairs = graph.point_pairs.size();
    result.iterations = iteration + 1;
    result.graph = solvePoseGraph(graph, s.graph);
    result.problem = std::move(graph);
    if (result.graph.status == PoseGraphStatus::kInvalidInput) {
      result.status = MultiViewStatus::kInvalidInput;
      result.reason = "the clouds' point pairs do not make one graph: " + result.graph.reason;
      return result;
    }
    double largest_rotation = 0.0, largest_translation = 0.0;
    for (std::size_t k = 0; k < n; ++k) {
      Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
      T.topLeftCorner<3, 3>() = result.graph.poses[k].R;
      T.topRightCorner<3, 1>() = result.graph.poses[k].t;
      const Eigen::Matrix4d change = T_0_k[k].inverse() * T;
      largest_rotation =
          std::max(largest_rotation,
                   Eigen::AngleAxisd(Eigen::Matrix3d(change.topLeftCorner<3, 3>())).angle());
      largest_translation = std::max(largest_translation, change.topRightCorner<3, 1>().norm());
      T_0_k[k] = T;
      result.poses[k] = T_world_0 * T;
    }
    if (!result.graph.certified()) {
      result.status = MultiViewStatus::kNotCertified;
      result.reason =
          "solve " + std::to_string(iteration + 1) + " not certified: " + result.graph.reason;
      return result;
    }
    if (largest_rotation <= s.rotation_tolerance &&
        largest_translation <= s.translation_tolerance) {
      result.status = MultiViewStatus::kConverged;
      return result;
    }
  }
  result.status = MultiViewStatus::kNotConverged;
  result.reason = "max_iterations reached";
  return result;
}

}  // namespace certreg
