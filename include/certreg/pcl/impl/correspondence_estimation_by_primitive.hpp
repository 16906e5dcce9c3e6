#pragma once

#include <pcl/common/point_tests.h>

#include "certreg/pcl/correspondence_estimation_by_primitive.hpp"

namespace certreg {

namespace detail {

// Per type, the indices (all of the cloud's, or of `subset`) that carry that label.
template <typename PointT, std::size_t kTypes>
std::array<typename pcl::search::KdTree<PointT>::Ptr, kTypes> treesByType(
    const typename pcl::PointCloud<PointT>::ConstPtr& cloud, const pcl::IndicesConstPtr& subset,
    const std::vector<PointPrimitive>& labels) {
  std::array<pcl::IndicesPtr, kTypes> members;
  for (auto& indices : members) indices = std::make_shared<pcl::Indices>();
  const auto add = [&](pcl::index_t index) {
    members[static_cast<std::size_t>(labels[static_cast<std::size_t>(index)].type)]->push_back(
        index);
  };
  if (subset) {
    for (const pcl::index_t index : *subset) add(index);
  } else {
    for (std::size_t i = 0; i < cloud->size(); ++i) add(static_cast<pcl::index_t>(i));
  }
  std::array<typename pcl::search::KdTree<PointT>::Ptr, kTypes> trees;
  for (std::size_t type = 0; type < kTypes; ++type) {
    if (members[type]->empty()) continue;
    trees[type] = std::make_shared<pcl::search::KdTree<PointT>>();
    trees[type]->setInputCloud(cloud, members[type]);
  }
  return trees;
}

// False (and a PCL_ERROR) unless every index lies in a cloud of `size` points.
inline bool indicesInRange(const pcl::IndicesConstPtr& indices, std::size_t size,
                           const char* caller, const char* which) {
  if (!indices) return true;
  for (const pcl::index_t index : *indices) {
    if (index < 0 || static_cast<std::size_t>(index) >= size) {
      PCL_ERROR(
          "[certreg::CorrespondenceEstimationByPrimitive::%s] %s index %d out of range "
          "for a cloud of %zu points\n",
          caller, which, static_cast<int>(index), size);
      return false;
    }
  }
  return true;
}

}  // namespace detail

template <typename PointSource, typename PointTarget, typename Scalar>
bool CorrespondenceEstimationByPrimitive<PointSource, PointTarget, Scalar>::prepare(
    const char* caller) {
  if (!Base::target_ || !Base::input_) {
    PCL_ERROR("[certreg::CorrespondenceEstimationByPrimitive::%s] no %s cloud given\n", caller,
              Base::input_ ? "target" : "source");
    return false;
  }
  const auto labels_match = [&](const Labels& labels, std::size_t size, const char* which) {
    if (labels && labels->size() == size) return true;
    PCL_ERROR(
        "[certreg::CorrespondenceEstimationByPrimitive::%s] %zu %s primitives for a %s "
        "cloud of %zu points\n",
        caller, labels ? labels->size() : std::size_t{0}, which, which, size);
    return false;
  };
  if (!labels_match(source_primitives_, Base::input_->size(), "source") ||
      !labels_match(target_primitives_, Base::target_->size(), "target") ||
      !detail::indicesInRange(Base::indices_, Base::input_->size(), caller, "source") ||
      !detail::indicesInRange(Base::target_indices_, Base::target_->size(), caller, "target")) {
    return false;
  }
  if (!target_trees_valid_ || Base::target_cloud_updated_) {
    target_trees_ = detail::treesByType<PointTarget, kTypes>(Base::target_, Base::target_indices_,
                                                             *target_primitives_);
    target_trees_valid_ = true;
    Base::target_cloud_updated_ = false;
  }
  return true;
}

template <typename PointSource, typename PointTarget, typename Scalar>
void CorrespondenceEstimationByPrimitive<PointSource, PointTarget, Scalar>::buildSourceTrees() {
  source_trees_ =
      detail::treesByType<PointSource, kTypes>(Base::input_, Base::indices_, *source_primitives_);
}

template <typename PointSource, typename PointTarget, typename Scalar>
bool CorrespondenceEstimationByPrimitive<PointSource, PointTarget, Scalar>::nearestTarget(
    pcl::index_t source_index, pcl::Indices& found, std::vector<float>& squared_distances) const {
  const PointSource& source = (*Base::input_)[static_cast<std::size_t>(source_index)];
  if (!pcl::isXYZFinite(source)) return false;
  const auto type =
      static_cast<std::size_t>((*source_primitives_)[static_cast<std::size_t>(source_index)].type);
  const auto& tree = target_trees_[type];
  return tree && tree->nearestKSearch(source, 1, found, squared_distances) > 0;
}

template <typename PointSource, typename PointTarget, typename Scalar>
void CorrespondenceEstimationByPrimitive<PointSource, PointTarget, Scalar>::collect(
    pcl::Correspondences& correspondences, double max_distance, bool reciprocal,
    const char* caller) {
  correspondences.clear();
  if (!prepare(caller) || !pcl::PCLBase<PointSource>::initCompute()) return;
  if (reciprocal) buildSourceTrees();
  const double max_squared_distance = max_distance * max_distance;
  pcl::Indices found(1);
  pcl::Indices back(1);
  std::vector<float> squared_distances(1);
  std::vector<float> back_squared_distances(1);
  correspondences.reserve(Base::indices_->size());
  for (const pcl::index_t source_index : *Base::indices_) {
    if (!nearestTarget(source_index, found, squared_distances) ||
        squared_distances[0] > max_squared_distance) {
      continue;
    }
    if (reciprocal) {
      // The target point found has the source point's type, so that type's source tree exists.
      const auto type =
          static_cast<std::size_t>((*target_primitives_)[static_cast<std::size_t>(found[0])].type);
      const PointTarget& target = (*Base::target_)[static_cast<std::size_t>(found[0])];
      if (source_trees_[type]->nearestKSearch(target, 1, back, back_squared_distances) < 1 ||
          back[0] != source_index) {
        continue;
      }
    }
    correspondences.emplace_back(source_index, found[0], squared_distances[0]);
  }
  Base::deinitCompute();
}

}  // namespace certreg
