#include "cloud_io.hpp"

#include <pcl/PCLPointCloud2.h>
#include <pcl/common/point_tests.h>
#include <pcl/conversions.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>

#include <algorithm>
#include <fstream>
#include <sstream>

namespace certreg::app {

std::optional<LoadedCloud> loadCloud(const std::string& path, std::string& error) {
  if (!std::ifstream(path).good()) {
    error = "cannot open file";
    return std::nullopt;
  }
  std::string extension = path.substr(path.find_last_of('.') + 1);
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  pcl::PCLPointCloud2 blob;
  int status = -1;
  if (extension == "ply") {
    status = pcl::io::loadPLYFile(path, blob);
  } else {
    // PCL's reader crashes on a header without fields: check the header first.
    pcl::PCDReader reader;
    Eigen::Vector4f origin;
    Eigen::Quaternionf orientation;
    int version = 0;
    int data_type = 0;
    unsigned int data_index = 0;
    status = reader.readHeader(path, blob, origin, orientation, version, data_type, data_index);
    if (status >= 0 && blob.fields.empty()) status = -1;
    if (status >= 0 && blob.width * blob.height == 0) {
      error = "empty cloud";
      return std::nullopt;
    }
    if (status >= 0) status = reader.read(path, blob);
  }
  if (status < 0) {
    error = "cannot read file (not a readable PCD or PLY file)";
    return std::nullopt;
  }
  LoadedCloud loaded;
  loaded.cloud = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  bool has_x = false;
  for (const pcl::PCLPointField& field : blob.fields) {
    has_x = has_x || field.name == "x";
    loaded.has_normals = loaded.has_normals || field.name == "normal_x";
  }
  if (!has_x) {
    error = "the file has no x, y, z fields";
    return std::nullopt;
  }
  pcl::fromPCLPointCloud2(blob, *loaded.cloud);
  if (loaded.cloud->empty()) {
    error = "empty cloud";
    return std::nullopt;
  }
  for (const pcl::PointNormal& point : *loaded.cloud) {
    loaded.finite_points += pcl::isXYZFinite(point) ? 1 : 0;
  }
  if (loaded.finite_points == 0) {
    error = "no finite point";
    return std::nullopt;
  }
  return loaded;
}

std::optional<Eigen::Matrix4d> readMatrix(const std::string& path, std::string& error) {
  std::ifstream file(path);
  if (!file) {
    error = "cannot open file";
    return std::nullopt;
  }
  std::stringstream numbers;
  for (std::string line; std::getline(file, line);)
    numbers << line.substr(0, line.find('#')) << ' ';
  Eigen::Matrix4d matrix;
  for (int i = 0; i < 16; ++i) {
    if (!(numbers >> matrix(i / 4, i % 4))) {
      error = "expected 16 numbers (a 4x4 matrix, row-major)";
      return std::nullopt;
    }
  }
  std::string extra;
  if (numbers >> extra) {
    error = "more than 16 numbers";
    return std::nullopt;
  }
  if (!matrix.allFinite()) {
    error = "non-finite value";
    return std::nullopt;
  }
  return matrix;
}

}  // namespace certreg::app
