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

/// Reads `path` (PCD or PLY, by extension); on failure returns the reason ("is a directory",
/// "cannot open file", "cannot read file", a missing x, y or z field, "empty cloud", "no
/// finite point").
std::optional<LoadedCloud> loadCloud(const std::string& path, std::string& error);

/// Whether `path` can be written (not a directory, its folder writable, the file too if it
/// exists); else the reason in `error` ("is a directory", "cannot write file: ...").
bool writable(const std::string& path, std::string& error);

/// Reads a 4x4 matrix (16 numbers, row-major, '#' comments) from a text file.
std::optional<Eigen::Matrix4d> readMatrix(const std::string& path, std::string& error);

/// A rigid transform is within this of one: |R^T R - I| and |last row - (0 0 0 1)| entrywise
/// (float matrices written with 7 digits pass), det R > 0.
constexpr double kRigidTolerance = 1e-6;

/// readMatrix, then "not a rigid transform: ..." unless the matrix is rigid within
/// kRigidTolerance; the rotation returned is projected onto SO(3) in double.
std::optional<Eigen::Matrix4d> readRigidTransform(const std::string& path, std::string& error);

}  // namespace certreg::app
