#include "cloud_io.hpp"

#include <pcl/PCLPointCloud2.h>
#include <pcl/common/point_tests.h>
#include <pcl/conversions.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "certreg/so3.hpp"

namespace certreg::app {

namespace {

// "is a directory" when `path` names one.
bool notADirectory(const std::string& path, std::string& error) {
  std::error_code code;
  if (!std::filesystem::is_directory(path, code)) return true;
  error = "is a directory";
  return false;
}

// "cannot open file" or "is a directory" when `path` cannot be read as a file.
bool readable(const std::string& path, std::string& error) {
  if (!notADirectory(path, error)) return false;
  if (!std::ifstream(path).good()) {
    error = "cannot open file";
    return false;
  }
  return true;
}

}  // namespace

bool writable(const std::string& path, std::string& error) {
  if (!notADirectory(path, error)) return false;
  std::error_code code;
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  const std::string folder = parent.empty() ? "." : parent.string();
  const bool exists = std::filesystem::exists(path, code);
  if (::access(folder.c_str(), W_OK) != 0 || (exists && ::access(path.c_str(), W_OK) != 0)) {
    error = std::string("cannot write file: ") + std::strerror(errno);
    return false;
  }
  return true;
}

std::optional<LoadedCloud> loadCloud(const std::string& path, std::string& error) {
  if (!readable(path, error)) return std::nullopt;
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
  const auto has_field = [&](const char* name) {
    return std::any_of(blob.fields.begin(), blob.fields.end(),
                       [&](const pcl::PCLPointField& field) { return field.name == name; });
  };
  for (const char* coordinate : {"x", "y", "z"}) {
    if (!has_field(coordinate)) {
      error = std::string("the file has no ") + coordinate + " field (x, y and z are needed)";
      return std::nullopt;
    }
  }
  loaded.has_normals = has_field("normal_x") && has_field("normal_y") && has_field("normal_z");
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
  if (!readable(path, error)) return std::nullopt;
  std::ifstream file(path);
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

std::optional<Eigen::Matrix4d> readRigidTransform(const std::string& path, std::string& error) {
  const std::optional<Eigen::Matrix4d> matrix = readMatrix(path, error);
  if (!matrix) return std::nullopt;
  const Eigen::Matrix3d R = matrix->topLeftCorner<3, 3>();
  const double orthogonality =
      (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  const double last_row =
      (matrix->row(3) - Eigen::RowVector4d(0.0, 0.0, 0.0, 1.0)).cwiseAbs().maxCoeff();
  char reason[160] = "";
  if (!(orthogonality <= kRigidTolerance)) {
    std::snprintf(reason, sizeof reason, "R^T R differs from the identity by %.3g (tolerance %.0e)",
                  orthogonality, kRigidTolerance);
  } else if (!(R.determinant() > 0.0)) {
    std::snprintf(reason, sizeof reason, "det R = %.3g (a reflection)", R.determinant());
  } else if (!(last_row <= kRigidTolerance)) {
    std::snprintf(reason, sizeof reason, "the last row is not 0 0 0 1 (off by %.3g)", last_row);
  }
  if (reason[0] != '\0') {
    error = std::string("not a rigid transform: ") + reason;
    return std::nullopt;
  }
  // Exactly rigid in double: the rotation projected onto SO(3), the last row set.
  Eigen::Matrix4d rigid = Eigen::Matrix4d::Identity();
  rigid.topLeftCorner<3, 3>() = projectToSO3(R);
  rigid.topRightCorner<3, 1>() = matrix->topRightCorner<3, 1>();
  return rigid;
}

}  // namespace certreg::app
