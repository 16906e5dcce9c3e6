// certreg._core: certreg.solve, solve_robust, load, icp and align on numpy arrays.

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "arrays.hpp"
#ifdef CERTREG_PYTHON_WITH_PCL
#include "align.hpp"
#include "icp.hpp"
#endif
#include "certreg/certreg.hpp"
#include "certreg/tools/correspondence_file.hpp"
#include "certreg/version.hpp"

namespace certreg::python {

namespace {

RelaxationType relaxationNamed(const std::string& name) {
  if (name == "strengthened") return RelaxationType::kStrengthened;
  if (name == "olsson") return RelaxationType::kOlsson;
  throw py::value_error("relaxation must be \"strengthened\" or \"olsson\", got \"" + name + "\"");
}

// One solver a relaxation and thread: its workspace is reused between calls.
Registration& registrationFor(RelaxationType relaxation) {
  thread_local Registration strengthened{[] {
    RegistrationSettings settings;
    settings.relaxation = RelaxationType::kStrengthened;
    return settings;
  }()};
  thread_local Registration olsson{[] {
    RegistrationSettings settings;
    settings.relaxation = RelaxationType::kOlsson;
    return settings;
  }()};
  return relaxation == RelaxationType::kOlsson ? olsson : strengthened;
}

// A group of planes in one batch (QuadraticFormAccumulator::addPointToPlanes), each weight
// divided by |n|^2 for the distance: when every row is valid and every |n|^2 finite and
// positive; else false, nothing added (the rows one by one then find the error). One pass
// checks the rows and computes the weights.
bool addPlanes(const Group& group, QuadraticFormAccumulator& accumulator) {
  thread_local std::vector<double> weights;
  weights.resize(static_cast<std::size_t>(group.count));
  const double* x = group.x.data();
  const double* y = group.y.data();
  const double* n = group.third.data();
  const double* w = group.weighted ? group.weights.data() : nullptr;
  constexpr double kInfinity = std::numeric_limits<double>::infinity();
  bool valid = true;
  for (py::ssize_t k = 0; k < group.count; ++k, x += 3, y += 3, n += 3) {
    const double squared_norm = n[0] * n[0] + n[1] * n[1] + n[2] * n[2];
    const double weight = w ? w[k] : 1.0;
    // NaN fails every comparison: x - x is 0 for finite x only.
    const double finite_check = (x[0] - x[0]) + (x[1] - x[1]) + (x[2] - x[2]) + (y[0] - y[0]) +
                                (y[1] - y[1]) + (y[2] - y[2]);
    valid &= finite_check == 0.0 && squared_norm > 0.0 && squared_norm < kInfinity &&
             weight >= 0.0 && weight < kInfinity;
    weights[static_cast<std::size_t>(k)] = weight / squared_norm;
  }
  if (!valid) return false;
  const Eigen::Map<const Eigen::Matrix3Xd> xs(group.x.data(), 3, group.count);
  const Eigen::Map<const Eigen::Matrix3Xd> ys(group.y.data(), 3, group.count);
  const Eigen::Map<const Eigen::Matrix3Xd> normals(group.third.data(), 3, group.count);
  accumulator.addPointToPlanes(xs, ys, normals,
                               Eigen::Map<const Eigen::VectorXd>(weights.data(), group.count));
  return true;
}

// The groups' solve, the correspondences checked on the way: the centroids in one pass (means
// of the scaled points, as Registration::solve computes them), the accumulation in another. Needs
// no GIL.
RegistrationResult solveGroups(const std::vector<Group>& groups, Registration& registration,
                               std::string& error) {
  const auto start = std::chrono::steady_clock::now();
  py::ssize_t total = 0;
  for (const Group& group : groups) total += group.count;
  if (total == 0) {
    error = "no correspondences";
    return {};
  }
  const double inverse_count = 1.0 / static_cast<double>(total);
  Eigen::Vector3d source = Eigen::Vector3d::Zero(), target = Eigen::Vector3d::Zero();
  for (const Group& group : groups) {  // terms scaled first: no overflow
    source += (inverse_count * Eigen::Map<const Eigen::Matrix3Xd>(group.x.data(), 3, group.count))
                  .rowwise()
                  .sum();
    target += (inverse_count * Eigen::Map<const Eigen::Matrix3Xd>(group.y.data(), 3, group.count))
                  .rowwise()
                  .sum();
  }
  QuadraticFormAccumulator accumulator(source, target);
  for (const Group& group : groups) {
    if (group.type == PrimitiveType::kPlane && !group.information &&
        addPlanes(group, accumulator)) {
      continue;
    }
    for (py::ssize_t k = 0; k < group.count; ++k) {
      const Correspondence c = group.at(k);
      if (const CorrespondenceError invalid = validateCorrespondence(c);
          invalid != CorrespondenceError::kNone) {
        error = group.name + "[" + std::to_string(k) + "]: " + toString(invalid);
        return {};
      }
      accumulator.add(c);
    }
  }
  RegistrationResult result = registration.solve(accumulator.form());
  // As Registration::solve on correspondences: the whole call, validation and accumulation in.
  result.solve_time_us =
      std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count();
  return result;
}

RegistrationResult solveArrays(const py::object& points, const py::object& lines,
                               const py::object& planes, const py::object& information,
                               const py::object& point_weights, const py::object& line_weights,
                               const py::object& plane_weights,
                               const py::object& information_weights,
                               const std::string& relaxation) {
  Registration& registration = registrationFor(relaxationNamed(relaxation));
  const std::vector<Group> groups = readGroups(points, lines, planes, information, point_weights,
                                               line_weights, plane_weights, information_weights);
  std::string error;
  RegistrationResult result;
  {
    py::gil_scoped_release release;
    result = solveGroups(groups, registration, error);
  }
  if (!error.empty()) throw py::value_error(error);
  if (result.status == RegistrationStatus::kInvalidInput) throw py::value_error(result.message());
  return result;
}

RobustResult solveRobustArrays(const py::object& points, const py::object& lines,
                               const py::object& planes, const py::object& information,
                               const py::object& point_weights, const py::object& line_weights,
                               const py::object& plane_weights,
                               const py::object& information_weights, const py::object& noise_bound,
                               double anchor_bound, bool clique_pruning, bool cross_check,
                               const std::string& relaxation) {
  RobustSettings settings;
  settings.registration.relaxation = relaxationNamed(relaxation);
  settings.anchor_bound = anchor_bound;
  settings.clique_pruning = clique_pruning;
  settings.cross_check = cross_check;
  const std::vector<Group> groups = readGroups(points, lines, planes, information, point_weights,
                                               line_weights, plane_weights, information_weights);
  if (py::isinstance<py::float_>(noise_bound) || py::isinstance<py::int_>(noise_bound)) {
    settings.noise_bound = noise_bound.cast<double>();
  } else {
    const DoubleArray bounds = DoubleArray::ensure(noise_bound);
    if (!bounds || bounds.ndim() != 1) {
      PyErr_Clear();
      throw py::value_error("noise_bound must be a number or an array of shape (N,)");
    }
    settings.noise_bounds.assign(bounds.data(), bounds.data() + bounds.shape(0));
  }
  std::string error;
  RobustResult result;
  {
    py::gil_scoped_release release;
    error = firstInvalid(groups);
    if (error.empty()) result = RobustRegistration(settings).solve(correspondencesOf(groups));
  }
  if (!error.empty()) throw py::value_error(error);
  if (result.status == RegistrationStatus::kInvalidInput) {
    throw py::value_error(result.asRegistrationResult().message());
  }
  return result;
}

// The rows of one type of a file as the (x, y[, third]) tuple and weights of certreg.solve.
py::dict loadFile(const std::string& path) {
  const CorrespondenceFile file = readCorrespondenceFile(path);
  if (!file.ok()) throw py::value_error(describeError(path, file));
  struct Columns {
    const char* name;
    const char* weights_name;
    std::vector<const Correspondence*> rows;
  };
  Columns columns[] = {{"points", "point_weights", {}},
                       {"lines", "line_weights", {}},
                       {"planes", "plane_weights", {}},
                       {"information", "information_weights", {}}};
  for (const Correspondence& c : file.correspondences) {
    const int index = c.information ? 3 : static_cast<int>(c.type);
    columns[index].rows.push_back(&c);
  }
  py::dict out;
  for (int index = 0; index < 4; ++index) {
    const std::vector<const Correspondence*>& rows = columns[index].rows;
    if (rows.empty()) continue;
    const auto n = static_cast<py::ssize_t>(rows.size());
    py::array_t<double> x({n, py::ssize_t{3}}), y({n, py::ssize_t{3}}), weights(n);
    py::array_t<double> third = index == 3
                                    ? py::array_t<double>({n, py::ssize_t{3}, py::ssize_t{3}})
                                    : py::array_t<double>({n, py::ssize_t{3}});
    auto x_view = x.mutable_unchecked<2>();
    auto y_view = y.mutable_unchecked<2>();
    for (py::ssize_t k = 0; k < n; ++k) {
      const Correspondence& c = *rows[static_cast<std::size_t>(k)];
      for (py::ssize_t a = 0; a < 3; ++a) {
        x_view(k, a) = c.source_point(a);
        y_view(k, a) = c.target_point(a);
        for (py::ssize_t b = 0; index == 3 && b < 3; ++b) {
          third.mutable_data()[9 * k + 3 * a + b] = (*c.information)(a, b);
        }
        if (index == 1 || index == 2) third.mutable_data()[3 * k + a] = c.target_direction(a);
      }
      weights.mutable_data()[k] = c.weight;
    }
    out[columns[index].name] =
        index == 0 ? py::object(py::make_tuple(x, y)) : py::object(py::make_tuple(x, y, third));
    out[columns[index].weights_name] = weights;
  }
  return out;
}

std::string formatted(const char* format, double value) {
  char text[64];
  std::snprintf(text, sizeof text, format, value);
  return text;
}

std::string describe(const char* kind, const RegistrationResult& result) {
  std::string text = std::string("<certreg.") + kind + " " + toString(result.status) +
                     formatted(", cost %.6g", result.cost) +
                     formatted(", lower_bound %.6g", result.lower_bound) +
                     formatted(", relative_gap %.2e", result.relative_gap) + ", m_hat " +
                     std::to_string(result.effective_count);
  if (!result.reason.empty() && !result.certified()) text += ": " + result.reason;
  return text;
}

// The properties a result shares with the other kind, read through `of`.
template <typename Class, typename Of>
void defineCertificate(Class& cls, Of of) {
  using Bound = typename Class::type;
  cls.def_property_readonly(
         "status", [of](const Bound& r) { return std::string(toString(of(r).status)); },
         "\"certified\", \"not_certified\", \"degenerate\" or \"solver_failed\"")
      .def_property_readonly("certified", [of](const Bound& r) { return of(r).certified(); })
      .def_property_readonly(
          "R", [of](const Bound& r) { return Eigen::Matrix3d(of(r).R_target_source); },
          "R_target_source, 3 x 3")
      .def_property_readonly(
          "t", [of](const Bound& r) { return Eigen::Vector3d(of(r).t_target_source); },
          "t_target_source, (3,)")
      .def_property_readonly(
          "T", [of](const Bound& r) { return Eigen::Matrix4d(of(r).T_target_source()); },
          "T_target_source, 4 x 4 homogeneous")
      .def_property_readonly("cost", [of](const Bound& r) { return of(r).cost; })
      .def_property_readonly("lower_bound", [of](const Bound& r) { return of(r).lower_bound; })
      .def_property_readonly("relative_gap", [of](const Bound& r) { return of(r).relative_gap; })
      .def_property_readonly("absolute_gap", [of](const Bound& r) { return of(r).absolute_gap; })
      .def_property_readonly(
          "certified_by",
          [of](const Bound& r) { return std::string(toString(of(r).certified_by)); })
      .def_property_readonly("min_eigenvalue",
                             [of](const Bound& r) { return of(r).min_eigenvalue; })
      .def_property_readonly("second_eigenvalue",
                             [of](const Bound& r) { return of(r).second_eigenvalue; })
      .def_property_readonly("m_hat", [of](const Bound& r) { return of(r).effective_count; })
      .def_property_readonly("iterations", [of](const Bound& r) { return of(r).iterations; })
      .def_property_readonly("solve_time_us", [of](const Bound& r) { return of(r).solve_time_us; })
      .def_property_readonly(
          "relaxation", [of](const Bound& r) { return std::string(toString(of(r).relaxation)); })
      .def_property_readonly("reason", [of](const Bound& r) { return of(r).message(); });
}

#ifdef CERTREG_PYTHON_WITH_PCL
IcpOutcome icpArrays(const py::object& source, const py::object& target,
                     const py::object& target_normals, const std::string& metric,
                     double max_distance, int max_iterations, const py::object& init, int normal_k,
                     double epsilon) {
  const DoubleArray source_points = pointsArray(source, "source", -1);
  const DoubleArray target_points = pointsArray(target, "target", -1);
  std::optional<DoubleArray> normals;
  if (!target_normals.is_none()) {
    normals = pointsArray(target_normals, "target_normals", target_points.shape(0));
  }
  IcpOptions options;
  options.metric = metric;
  options.max_distance = max_distance;
  options.max_iterations = max_iterations;
  options.normal_k = normal_k;
  options.epsilon = epsilon;
  if (!init.is_none()) {
    const DoubleArray matrix = DoubleArray::ensure(init);
    if (!matrix || matrix.ndim() != 2 || matrix.shape(0) != 4 || matrix.shape(1) != 4) {
      PyErr_Clear();
      throw py::value_error("init must be a 4 x 4 array");
    }
    options.init = Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(matrix.data());
  }
  return runIcp(source_points, target_points, normals, options);
}

// A length argument: None derives it (0 for alignClouds), else a positive finite number.
double lengthOf(const py::object& value, const char* name) {
  if (value.is_none()) return 0.0;
  const double length = value.cast<double>();
  if (!(length > 0.0) || !std::isfinite(length)) {
    throw py::value_error(std::string(name) + " must be a positive finite number or None");
  }
  return length;
}

CloudAlignmentResult alignArrays(const py::object& source, const py::object& target,
                                 const py::object& voxel, const py::object& normal_radius,
                                 const py::object& feature_radius, const py::object& noise_bound,
                                 const std::string& matching, int k, int icp_iterations,
                                 const py::object& icp_distance) {
  CloudAlignmentSettings settings;
  settings.voxel = lengthOf(voxel, "voxel");
  settings.normal_radius = lengthOf(normal_radius, "normal_radius");
  settings.feature_radius = lengthOf(feature_radius, "feature_radius");
  settings.noise_bound = lengthOf(noise_bound, "noise_bound");
  settings.icp_distance = lengthOf(icp_distance, "icp_distance");
  if (matching == "mutual") {
    settings.matching = FeatureMatching::kMutual;
  } else if (matching == "kbest") {
    settings.matching = FeatureMatching::kKBest;
  } else {
    throw py::value_error("matching must be \"mutual\" or \"kbest\", got \"" + matching + "\"");
  }
  if (k < 1) throw py::value_error("k must be at least 1");
  if (icp_iterations < 0) throw py::value_error("icp_iterations must be at least 0");
  settings.k_best = k;
  settings.icp_iterations = icp_iterations;
  return runAlign(pointsArray(source, "source", -1), pointsArray(target, "target", -1), settings);
}

py::dict stageTimes(const CloudAlignmentTimes& times) {
  py::dict out;
  out["downsample"] = times.downsample_ms;
  out["normals"] = times.normals_ms;
  out["features"] = times.features_ms;
  out["matching"] = times.matching_ms;
  out["robust"] = times.robust_ms;
  out["icp"] = times.icp_ms;
  return out;
}
#endif

}  // namespace

}  // namespace certreg::python

PYBIND11_MODULE(_core, m) {
  using namespace certreg;
  using namespace certreg::python;
  m.doc() = "certreg's compiled core; use the certreg package.";
  m.attr("__version__") = CERTREG_VERSION;

  py::class_<RegistrationResult> result(m, "Result",
                                        "A certified (or not) registration; see certreg.solve.");
  defineCertificate(result,
                    [](const RegistrationResult& r) -> const RegistrationResult& { return r; });
  result.def("__repr__", [](const RegistrationResult& r) { return describe("Result", r) + ">"; });

  py::class_<RobustResult> robust(m, "RobustResult",
                                  "A robust registration; see certreg.solve_robust.");
  defineCertificate(robust, [](const RobustResult& r) { return r.asRegistrationResult(); });
  robust
      .def_property_readonly(
          "inliers",
          [](const RobustResult& r) {
            py::array_t<std::int64_t> inliers(static_cast<py::ssize_t>(r.inliers.size()));
            std::copy(r.inliers.begin(), r.inliers.end(), inliers.mutable_data());
            return inliers;
          },
          "indices of the inliers, ascending, into points, lines, planes, information in order")
      .def_property_readonly("tls_cost", [](const RobustResult& r) { return r.tls_cost; })
      .def_property_readonly("gnc_iterations",
                             [](const RobustResult& r) { return r.gnc_iterations; })
      .def_property_readonly("inlier_solves", [](const RobustResult& r) { return r.inlier_solves; })
      .def_property_readonly("warm_starts", [](const RobustResult& r) { return r.warm_starts; })
      .def("__repr__", [](const RobustResult& r) {
        return describe("RobustResult", r.asRegistrationResult()) + ", " +
               std::to_string(r.inliers.size()) + " inliers>";
      });

  m.def("solve", &solveArrays, py::arg("points") = py::none(), py::arg("lines") = py::none(),
        py::arg("planes") = py::none(), py::arg("information") = py::none(), py::kw_only(),
        py::arg("point_weights") = py::none(), py::arg("line_weights") = py::none(),
        py::arg("plane_weights") = py::none(), py::arg("information_weights") = py::none(),
        py::arg("relaxation") = "strengthened",
        "The globally optimal T_target_source of the correspondences, with its certificate.\n"
        "points=(x, y), lines=(x, y, d), planes=(x, y, n), information=(x, y, C); arrays (N, 3),\n"
        "C (N, 3, 3), weights (N,). ValueError for bad input. The GIL is released.");
  m.def("solve_robust", &solveRobustArrays, py::arg("points") = py::none(),
        py::arg("lines") = py::none(), py::arg("planes") = py::none(),
        py::arg("information") = py::none(), py::kw_only(), py::arg("point_weights") = py::none(),
        py::arg("line_weights") = py::none(), py::arg("plane_weights") = py::none(),
        py::arg("information_weights") = py::none(), py::arg("noise_bound"),
        py::arg("anchor_bound") = 0.0, py::arg("clique_pruning") = true,
        py::arg("cross_check") = false, py::arg("relaxation") = "strengthened",
        "Registration under outliers: GNC-TLS with clique pruning, then the certified least\n"
        "squares on the inliers (docs/robust.md). noise_bound: one or one a correspondence.");
#ifdef CERTREG_PYTHON_WITH_PCL
  py::class_<IcpOutcome>(m, "IcpResult", "An ICP run with the certified step; see certreg.icp.")
      .def_property_readonly(
          "T", [](const IcpOutcome& r) { return r.T_target_source; },
          "T_target_source, 4 x 4: every step composed in double")
      .def_readonly("converged", &IcpOutcome::converged)
      .def_readonly("converged_reason", &IcpOutcome::converged_reason)
      .def_readonly("iterations", &IcpOutcome::iterations)
      .def_readonly("certified_steps", &IcpOutcome::certified_steps)
      .def_readonly("warm_steps", &IcpOutcome::warm_steps)
      .def_readonly("fitness", &IcpOutcome::fitness)
      .def_readonly("final_certificate", &IcpOutcome::final_certificate)
      .def_property_readonly(
          "steps",
          [](const IcpOutcome& r) {
            py::list steps;
            for (const IcpStep& step : r.steps) {
              py::dict entry;
              entry["correspondences"] = step.correspondences;
              entry["status"] = toString(step.status);
              entry["cost"] = step.cost;
              entry["relative_gap"] = step.relative_gap;
              entry["warm"] = step.warm;
              steps.append(entry);
            }
            return steps;
          },
          "each step's correspondences, status, cost, relative_gap and warm, as certreg icp "
          "--json's steps")
      .def("__repr__", [](const IcpOutcome& r) {
        return std::string("<certreg.IcpResult ") +
               (r.converged ? "converged (" : "not converged (") + r.converged_reason + ") after " +
               std::to_string(r.iterations) + " iterations, " + std::to_string(r.certified_steps) +
               " certified, " + std::to_string(r.warm_steps) + " warm" +
               formatted(", fitness %.6g>", r.fitness);
      });
  m.def("icp", &icpArrays, py::arg("source"), py::arg("target"), py::kw_only(),
        py::arg("target_normals") = py::none(), py::arg("metric") = "plane",
        py::arg("max_distance") = 1.0, py::arg("max_iterations") = 50, py::arg("init") = py::none(),
        py::arg("normal_k") = 20, py::arg("epsilon") = 1e-8,
        "PCL's IterativeClosestPoint with the certified step: source (N, 3) onto target (M, 3).\n"
        "metric \"plane\" (target normals, estimated from normal_k neighbours when not given) or\n"
        "\"point\"; init a 4 x 4 rigid guess. The GIL is released.");
  py::class_<CloudAlignmentResult>(m, "AlignResult",
                                   "A global registration of two clouds; see certreg.align.")
      .def_readonly("T", &CloudAlignmentResult::T_target_source, "T_target_source, 4 x 4")
      .def_readonly("converged", &CloudAlignmentResult::converged,
                    "the robust estimate certified and, with ICP, ICP converged")
      .def_readonly("reason", &CloudAlignmentResult::reason, "why not converged; empty if it did")
      .def_property_readonly(
          "inliers", [](const CloudAlignmentResult& r) { return r.robust.inliers.size(); },
          "the robust estimate's inlier matches")
      .def_readonly("matches", &CloudAlignmentResult::matches, "feature matches")
      .def_readonly("robust_certificate", &CloudAlignmentResult::robust)
      .def_readonly("final_certificate", &CloudAlignmentResult::final_certificate,
                    "the last ICP step's, or the robust estimate's without ICP")
      .def_property_readonly("voxel",
                             [](const CloudAlignmentResult& r) { return r.settings.voxel; })
      .def_property_readonly("noise_bound",
                             [](const CloudAlignmentResult& r) { return r.settings.noise_bound; })
      .def_property_readonly("stage_times_ms",
                             [](const CloudAlignmentResult& r) { return stageTimes(r.times); })
      .def("__repr__", [](const CloudAlignmentResult& r) {
        return std::string("<certreg.AlignResult ") +
               (r.converged ? "converged" : "not converged: " + r.reason) + ", " +
               std::to_string(r.robust.inliers.size()) + " inliers of " +
               std::to_string(r.matches) + " matches, final step " +
               toString(r.final_certificate.status) + ">";
      });
  m.def("align", &alignArrays, py::arg("source"), py::arg("target"), py::kw_only(),
        py::arg("voxel") = py::none(), py::arg("normal_radius") = py::none(),
        py::arg("feature_radius") = py::none(), py::arg("noise_bound") = py::none(),
        py::arg("matching") = "mutual", py::arg("k") = 3, py::arg("icp_iterations") = 30,
        py::arg("icp_distance") = py::none(),
        "Global registration with no initial guess, as certreg align: source (N, 3) onto target\n"
        "(M, 3) by voxel downsampling, normals, FPFH matches, the robust certified estimate and\n"
        "ICP with the certified step. Lengths None: derived from the voxel (the larger\n"
        "bounding-box diagonal / 40). The GIL is released.");
#endif
  m.attr("has_icp") =
#ifdef CERTREG_PYTHON_WITH_PCL
      true;
#else
      false;
#endif
  m.def("load", &loadFile, py::arg("path"),
        "A correspondence file as keyword arguments of solve: solve(**load(path)).");
}
