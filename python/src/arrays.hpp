#pragma once

// numpy arrays in: the correspondence groups of certreg.solve (points, lines, planes,
// information), checked and read without a Python object per correspondence.

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <string>
#include <vector>

#include "certreg/correspondence.hpp"

namespace certreg::python {

namespace py = pybind11;

/// A C-contiguous float64 view of any array-like (float32 and strided arrays are converted).
using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

/// One keyword of certreg.solve: (x, y) for points, (x, y, d) for lines, (x, y, n) for planes,
/// (x, y, C) for information matrices; each x, y, d, n of shape (N, 3), C of shape (N, 3, 3),
/// and optional weights of shape (N,). The arrays are held, so the data stays valid without the
/// GIL (a Group itself is created and destroyed with the GIL held).
struct Group {
  PrimitiveType type = PrimitiveType::kPoint;
  bool information = false;
  bool weighted = false;  // weights given; else all 1
  std::string name;       // the keyword, for errors: "planes[3]: zero plane normal"
  py::ssize_t count = 0;
  DoubleArray x, y, third, weights;

  /// Correspondence k (unchecked).
  Correspondence at(py::ssize_t k) const;
};

/// `object` as a float64 array of shape (N, 3) (rows -1 for any N, else exactly rows);
/// ValueError naming it otherwise.
DoubleArray pointsArray(const py::handle& object, const std::string& name, py::ssize_t rows);

/// The groups given (None skipped), their shapes checked: ValueError on a bad shape or length.
std::vector<Group> readGroups(const py::object& points, const py::object& lines,
                              const py::object& planes, const py::object& information,
                              const py::object& point_weights, const py::object& line_weights,
                              const py::object& plane_weights,
                              const py::object& information_weights);

/// The first invalid correspondence as "planes[3]: zero plane normal"; empty when all are valid.
/// Needs no GIL.
std::string firstInvalid(const std::vector<Group>& groups);

/// The correspondences of all groups in order (points, lines, planes, information).
std::vector<Correspondence> correspondencesOf(const std::vector<Group>& groups);

}  // namespace certreg::python
