#include "certreg/posegraph/g2o_file.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <istream>
#include <ostream>
#include <sstream>

namespace certreg {

namespace {

constexpr int kVertexNumbers = 8;  // id, translation, quaternion
constexpr int kEdgeNumbers = 30;   // i, j, translation, quaternion, 21 information entries

// The line's words after the first, as numbers; false at a word that is not one.
bool readNumbers(std::istringstream& words, std::vector<double>& numbers) {
  numbers.clear();
  std::string word;
  while (words >> word) {
    char* end = nullptr;
    const double value = std::strtod(word.c_str(), &end);
    if (end == word.c_str() || *end != '\0') return false;
    numbers.push_back(value);
  }
  return true;
}

// A pose index: a non-negative integer.
bool readIndex(double value, std::size_t& index) {
  if (!(value >= 0.0) || value != std::floor(value) || value > 1e9) return false;
  index = static_cast<std::size_t>(value);
  return true;
}

// The rotation of a quaternion (qx, qy, qz, qw), normalised; false for a zero or non-finite one.
bool readRotation(const double* q, Eigen::Matrix3d& R) {
  const Eigen::Quaterniond quaternion(q[3], q[0], q[1], q[2]);
  const double norm = quaternion.norm();
  if (!(norm > 0.0) || !std::isfinite(norm)) return false;
  R = quaternion.normalized().toRotationMatrix();
  return true;
}

void writeMeasurement(std::ostream& output, const Eigen::Vector3d& t, const Eigen::Matrix3d& R) {
  const Eigen::Quaterniond q(R);
  output << t(0) << ' ' << t(1) << ' ' << t(2) << ' ' << q.x() << ' ' << q.y() << ' ' << q.z()
         << ' ' << q.w();
}

}  // namespace

G2oFile parseG2o(std::istream& input) {
  G2oFile file;
  std::vector<std::optional<Pose>> vertices;
  std::vector<double> numbers;
  std::string line;
  int line_number = 0;
  auto fail = [&](std::string reason) {
    file.error = std::move(reason);
    file.error_line = line_number;
    return file;
  };
  std::size_t largest_index = 0;
  bool any_index = false;
  auto seeIndex = [&](std::size_t index) {
    largest_index = std::max(largest_index, index);
    any_index = true;
  };
  while (std::getline(input, line)) {
    ++line_number;
    if (const std::size_t comment = line.find('#'); comment != std::string::npos) {
      line.resize(comment);
    }
    std::istringstream words(line);
    std::string type;
    if (!(words >> type) || type == "FIX") continue;
    if (type != "VERTEX_SE3:QUAT" && type != "EDGE_SE3:QUAT") {
      return fail("unsupported record " + type + " (VERTEX_SE3:QUAT, EDGE_SE3:QUAT or FIX)");
    }
    if (!readNumbers(words, numbers)) return fail("not a number in " + type);
    const bool vertex = type == "VERTEX_SE3:QUAT";
    const std::size_t expected = vertex ? kVertexNumbers : kEdgeNumbers;
    if (numbers.size() != expected) {
      return fail(type + " needs " + std::to_string(expected) + " numbers, got " +
                  std::to_string(numbers.size()));
    }
    if (!std::all_of(numbers.begin(), numbers.end(), [](double v) { return std::isfinite(v); })) {
      return fail("non-finite value");
    }
    const int first_value = vertex ? 1 : 2;  // after the indices
    Pose measured;
    measured.t =
        Eigen::Vector3d(numbers[first_value], numbers[first_value + 1], numbers[first_value + 2]);
    if (!readRotation(&numbers[first_value + 3], measured.R)) return fail("zero quaternion");
    if (vertex) {
      std::size_t id = 0;
      if (!readIndex(numbers[0], id)) return fail("pose index is not a non-negative integer");
      seeIndex(id);
      if (vertices.size() <= id) vertices.resize(id + 1);
      vertices[id] = measured;
      continue;
    }
    PoseGraphEdge edge;
    if (!readIndex(numbers[0], edge.i) || !readIndex(numbers[1], edge.j)) {
      return fail("pose index is not a non-negative integer");
    }
    seeIndex(edge.i);
    seeIndex(edge.j);
    edge.R_ij = measured.R;
    edge.t_ij = measured.t;
    Eigen::Matrix<double, 6, 6> information;
    for (int row = 0, k = 9; row < 6; ++row) {
      for (int col = row; col < 6; ++col, ++k) {
        information(row, col) = information(col, row) = numbers[static_cast<std::size_t>(k)];
      }
    }
    if (Eigen::LLT<Eigen::Matrix<double, 6, 6>>(information).info() != Eigen::Success) {
      return fail("information matrix is not positive definite");
    }
    const IsotropicWeights weights = isotropicWeights(information);
    edge.kappa = weights.kappa;
    edge.tau = weights.tau;
    file.graph.edges.push_back(edge);
    file.information.push_back(information);
  }
  file.graph.pose_count = any_index ? largest_index + 1 : 0;
  file.initial_poses.resize(file.graph.pose_count);
  for (std::size_t k = 0; k < vertices.size(); ++k) {
    if (vertices[k]) file.initial_poses[k] = *vertices[k];
  }
  return file;
}

G2oFile readG2oFile(const std::string& path) {
  std::ifstream input(path);
  if (!input) {
    G2oFile file;
    file.error = "cannot open the file";
    return file;
  }
  return parseG2o(input);
}

std::string describeError(const std::string& path, const G2oFile& file) {
  if (file.ok()) return "";
  if (file.error_line) return path + ":" + std::to_string(*file.error_line) + ": " + file.error;
  return path + ": " + file.error;
}

void writeG2o(std::ostream& output, const G2oFile& file, const std::vector<Pose>& poses) {
  const std::ios_base::fmtflags flags = output.flags();
  const std::streamsize precision = output.precision(17);
  for (std::size_t k = 0; k < poses.size(); ++k) {
    output << "VERTEX_SE3:QUAT " << k << ' ';
    writeMeasurement(output, poses[k].t, poses[k].R);
    output << '\n';
  }
  for (std::size_t k = 0; k < file.graph.edges.size(); ++k) {
    const PoseGraphEdge& edge = file.graph.edges[k];
    output << "EDGE_SE3:QUAT " << edge.i << ' ' << edge.j << ' ';
    writeMeasurement(output, edge.t_ij, edge.R_ij);
    for (int row = 0; row < 6; ++row) {
      for (int col = row; col < 6; ++col) output << ' ' << file.information[k](row, col);
    }
    output << '\n';
  }
  output.precision(precision);
  output.flags(flags);
}

}  // namespace certreg
