#pragma once

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Core>
#include <optional>
#include <string>

namespace certreg::app {

/// A cloud read from a PCD or PLY file, with whether the file carried normals.
struct LoadedCloud {
  pcl::PointCloud<pcl::PointNormal>::Ptr cloud;
  bool has_normals = false;
  std::size_t finite_points = 0;
};

/// Reads `path` (PCD or PLY, by extension); on failure returns the reason ("cannot read file",
/// "empty cloud", "no finite point").
std::optional<LoadedCloud> loadCloud(const std::string& path, std::string& error);

/// Reads a 4x4 matrix (16 numbers, row-major, '#' comments) from a text file.
std::optional<Eigen::Matrix4d> readMatrix(const std::string& path, std::string& error);

}  // namespace certreg::app
