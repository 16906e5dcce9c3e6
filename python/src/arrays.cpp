#include "arrays.hpp"

namespace certreg::python {

namespace {

std::string shapeOf(const py::array& array) {
  std::string text = "(";
  for (py::ssize_t i = 0; i < array.ndim(); ++i) {
    text += (i > 0 ? ", " : "") + std::to_string(array.shape(i));
  }
  return text + (array.ndim() == 1 ? ",)" : ")");
}

// `object` as a float64 array of shape (rows, trailing...), rows -1 for any.
DoubleArray checkedArray(const py::handle& object, const std::string& name,
                         std::vector<py::ssize_t> trailing, py::ssize_t rows) {
  DoubleArray array = DoubleArray::ensure(object);
  if (!array) {
    PyErr_Clear();
    throw py::value_error(name + ": not convertible to a float64 array");
  }
  std::string wanted = "(N";
  for (const py::ssize_t size : trailing) wanted += ", " + std::to_string(size);
  wanted += trailing.empty() ? ",)" : ")";
  bool matches = array.ndim() == static_cast<py::ssize_t>(trailing.size()) + 1;
  for (std::size_t i = 0; matches && i < trailing.size(); ++i) {
    matches = array.shape(static_cast<py::ssize_t>(i) + 1) == trailing[i];
  }
  if (!matches) {
    throw py::value_error(name + " must have shape " + wanted + ", got " + shapeOf(array));
  }
  if (rows >= 0 && array.shape(0) != rows) {
    throw py::value_error(name + " has " + std::to_string(array.shape(0)) + " rows, " +
                          std::to_string(rows) + " expected");
  }
  return array;
}

Group readGroup(const py::object& arrays, const py::object& weights, PrimitiveType type,
                bool information, const std::string& name, const std::string& weights_name) {
  const std::size_t wanted = type == PrimitiveType::kPoint && !information ? 2 : 3;
  const char* layout = information                     ? "(x, y, C)"
                       : type == PrimitiveType::kPoint ? "(x, y)"
                       : type == PrimitiveType::kLine  ? "(x, y, d)"
                                                       : "(x, y, n)";
  if (!py::isinstance<py::sequence>(arrays) || py::isinstance<py::str>(arrays) ||
      py::len(arrays) != wanted) {
    throw py::value_error(name + " must be a tuple " + layout + " of arrays");
  }
  const py::sequence parts = arrays.cast<py::sequence>();
  Group group;
  group.type = type;
  group.information = information;
  group.name = name;
  group.x = checkedArray(parts[0], name + "'s x", {3}, -1);
  group.count = group.x.shape(0);
  group.y = checkedArray(parts[1], name + "'s y", {3}, group.count);
  if (wanted == 3) {
    const std::string third = information ? "'s C" : type == PrimitiveType::kLine ? "'s d" : "'s n";
    group.third = information ? checkedArray(parts[2], name + third, {3, 3}, group.count)
                              : checkedArray(parts[2], name + third, {3}, group.count);
  }
  if (!weights.is_none()) {
    group.weights = checkedArray(weights, weights_name, {}, group.count);
    group.weighted = true;
  }
  return group;
}

Eigen::Vector3d row(const DoubleArray& array, py::ssize_t k) {
  const double* p = array.data() + 3 * k;
  return {p[0], p[1], p[2]};
}

}  // namespace

DoubleArray pointsArray(const py::handle& object, const std::string& name, py::ssize_t rows) {
  return checkedArray(object, name, {3}, rows);
}

Correspondence Group::at(py::ssize_t k) const {
  const double weight = weighted ? weights.data()[k] : 1.0;
  if (information) {
    const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> C(third.data() + 9 * k);
    return Correspondence::withInformation(row(x, k), row(y, k), C, weight);
  }
  switch (type) {
    case PrimitiveType::kPoint:
      return Correspondence::pointToPoint(row(x, k), row(y, k), weight);
    case PrimitiveType::kLine:
      return Correspondence::pointToLine(row(x, k), row(y, k), row(third, k), weight);
    case PrimitiveType::kPlane:
      break;
  }
  return Correspondence::pointToPlane(row(x, k), row(y, k), row(third, k), weight);
}

std::vector<Group> readGroups(const py::object& points, const py::object& lines,
                              const py::object& planes, const py::object& information,
                              const py::object& point_weights, const py::object& line_weights,
                              const py::object& plane_weights,
                              const py::object& information_weights) {
  struct Keyword {
    const py::object& arrays;
    const py::object& weights;
    PrimitiveType type;
    bool information;
    const char* name;
    const char* weights_name;
  };
  const Keyword keywords[] = {
      {points, point_weights, PrimitiveType::kPoint, false, "points", "point_weights"},
      {lines, line_weights, PrimitiveType::kLine, false, "lines", "line_weights"},
      {planes, plane_weights, PrimitiveType::kPlane, false, "planes", "plane_weights"},
      {information, information_weights, PrimitiveType::kPoint, true, "information",
       "information_weights"}};
  std::vector<Group> groups;
  for (const Keyword& keyword : keywords) {
    if (keyword.arrays.is_none()) {
      if (!keyword.weights.is_none()) {
        throw py::value_error(std::string(keyword.weights_name) + " given without " + keyword.name);
      }
      continue;
    }
    groups.push_back(readGroup(keyword.arrays, keyword.weights, keyword.type, keyword.information,
                               keyword.name, keyword.weights_name));
  }
  return groups;
}

std::string firstInvalid(const std::vector<Group>& groups) {
  for (const Group& group : groups) {
    for (py::ssize_t k = 0; k < group.count; ++k) {
      const CorrespondenceError error = validateCorrespondence(group.at(k));
      if (error != CorrespondenceError::kNone) {
        return group.name + "[" + std::to_string(k) + "]: " + toString(error);
      }
    }
  }
  return "";
}

std::vector<Correspondence> correspondencesOf(const std::vector<Group>& groups) {
  std::vector<Correspondence> correspondences;
  std::size_t total = 0;
  for (const Group& group : groups) total += static_cast<std::size_t>(group.count);
  correspondences.reserve(total);
  for (const Group& group : groups) {
    for (py::ssize_t k = 0; k < group.count; ++k) correspondences.push_back(group.at(k));
  }
  return correspondences;
}

}  // namespace certreg::python
