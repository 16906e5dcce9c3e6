// certreg._io: PCD and PLY files as numpy arrays (PCL's readers, which load VTK: a module of
// its own, imported by certreg.read_cloud alone).

#include <pcl/common/point_tests.h>
#include <pcl/console/print.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <optional>
#include <string>

#include "cloud_io.hpp"

namespace py = pybind11;

namespace {

// The finite points of the file, (N, 3) float64, and their normals (N, 3) or None.
py::tuple readCloud(const std::string& path) {
  std::string error;
  // PCL's warnings about the fields a file lacks (normals, curvature) are not the caller's.
  const pcl::console::VERBOSITY_LEVEL verbosity = pcl::console::getVerbosityLevel();
  pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
  const std::optional<certreg::app::LoadedCloud> loaded = certreg::app::loadCloud(path, error);
  pcl::console::setVerbosityLevel(verbosity);
  if (!loaded) throw py::value_error(path + ": " + error);
  const auto n = static_cast<py::ssize_t>(loaded->finite_points);
  py::array_t<double> points({n, py::ssize_t{3}}), normals({n, py::ssize_t{3}});
  double* point = points.mutable_data();
  double* normal = normals.mutable_data();
  for (const pcl::PointNormal& p : *loaded->cloud) {
    if (!pcl::isXYZFinite(p)) continue;
    for (int a = 0; a < 3; ++a) {
      *point++ = p.data[a];
      *normal++ = p.normal[a];
    }
  }
  return py::make_tuple(points, loaded->has_normals ? py::object(normals) : py::none());
}

}  // namespace

PYBIND11_MODULE(_io, m) {
  m.doc() = "certreg's cloud reader (PCL); use certreg.read_cloud.";
  m.def("read_cloud", &readCloud, py::arg("path"),
        "The finite points of a PCD or PLY file, (N, 3) float64, and their normals (N, 3) when\n"
        "the file has them, else None. ValueError with the reason when it cannot be read.");
}
