#pragma once

#include <pcl/common/point_tests.h>
#include <pcl/search/kdtree.h>

#include <Eigen/Eigenvalues>

#include "certreg/pcl/primitives.hpp"

namespace certreg {

template <typename PointT>
std::vector<PointPrimitive> classifyPrimitives(const pcl::PointCloud<PointT>& cloud,
                                               const ClassifySettings& settings) {
  std::vector<PointPrimitive> labels(cloud.size());
  if (cloud.empty()) return labels;
  // The search needs a shared cloud; the copy holds the finite points only.
  auto finite = std::make_shared<pcl::PointCloud<PointT>>();
  std::vector<std::size_t> original_index;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (!pcl::isXYZFinite(cloud[i])) continue;
    finite->push_back(cloud[i]);
    original_index.push_back(i);
  }
  if (finite->empty()) return labels;
  pcl::search::KdTree<PointT> tree;
  tree.setInputCloud(finite);
  pcl::Indices neighbours;
  std::vector<float> squared_distances;
  for (std::size_t i = 0; i < finite->size(); ++i) {
    const PointT& query = (*finite)[i];
    if (settings.radius > 0.0) {
      tree.radiusSearch(query, settings.radius, neighbours, squared_distances);
    } else {
      tree.nearestKSearch(query, std::max(1, settings.k_neighbours), neighbours, squared_distances);
    }
    if (static_cast<int>(neighbours.size()) < std::max(3, settings.min_neighbours)) continue;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto index : neighbours)
      mean += (*finite)[index].getVector3fMap().template cast<double>();
    mean /= static_cast<double>(neighbours.size());
    Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
    for (const auto index : neighbours) {
      const Eigen::Vector3d d = (*finite)[index].getVector3fMap().template cast<double>() - mean;
      covariance += d * d.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(covariance);
    const Eigen::Vector3d l = eigen.eigenvalues().cwiseMax(0.0);  // ascending
    PointPrimitive& label = labels[original_index[i]];
    if (l(2) <= 0.0) continue;  // all neighbours coincide
    if (l(1) <= settings.line_ratio * l(2)) {
      label.type = PrimitiveType::kLine;
      label.direction = eigen.eigenvectors().col(2).template cast<float>();
    } else if (l(0) <= settings.plane_ratio * l(1)) {
      label.type = PrimitiveType::kPlane;
      label.direction = eigen.eigenvectors().col(0).template cast<float>();
    }
  }
  return labels;
}

}  // namespace certreg
