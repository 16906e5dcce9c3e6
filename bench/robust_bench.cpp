// certreg_robust_bench: robust registration on the outlier benchmark of TEASER++'s paper (T-RO
// 2020) with our own generator and seeds: the Stanford bunny (../shared/data/bun_zipper_res3.ply)
// centred and scaled into [-0.5, 0.5]^3; N = 1000 vertices sampled; a uniformly random rotation
// and a translation uniform in the cube; Gaussian noise sigma = 0.01 per axis on the targets; a
// fraction of the targets replaced by points uniform in the cube; noise bound 0.05; 20 problems
// a rate; success = rotation error below 5 degrees. Point-to-point and point-to-plane (normals
// from the mesh). Peers: least squares, GNC-TLS with weighted Horn, and TEASER++ when found.
// Each benchmark solves each of the 20 problems once (Iterations(20)); the counters give the
// successes, the median rotation error and the median time (for certreg also the fraction of
// its inner solves certified warm).
#include <benchmark/benchmark.h>

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>
#include <numeric>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "certreg/certreg.hpp"
#include "certreg/tools/synthetic.hpp"

#ifdef CERTREG_HAVE_TEASER
#include <teaser/registration.h>
#endif

namespace {

using namespace certreg;

constexpr int kPoints = 1000;
constexpr int kProblems = 20;
constexpr double kSigma = 0.01;
constexpr double kNoiseBound = 0.05;
constexpr double kSuccessDegrees = 5.0;

struct Mesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3d> normals;  // area-weighted face normals, per vertex, unit
};

// The vertices and faces of an ASCII PLY mesh (x y z first among a vertex's properties).
Mesh readBunny() {
  Mesh mesh;
  std::ifstream file(std::string(CERTREG_SHARED_DATA_DIR) + "/bun_zipper_res3.ply");
  std::string line;
  std::size_t vertices = 0;
  std::size_t faces = 0;
  while (std::getline(file, line) && line != "end_header") {
    std::istringstream words(line);
    std::string keyword, element;
    words >> keyword >> element;
    if (keyword == "element" && element == "vertex") words >> vertices;
    if (keyword == "element" && element == "face") words >> faces;
  }
  for (std::size_t i = 0; i < vertices && std::getline(file, line); ++i) {
    std::istringstream words(line);
    Eigen::Vector3d v;
    words >> v.x() >> v.y() >> v.z();
    mesh.vertices.push_back(v);
  }
  mesh.normals.assign(mesh.vertices.size(), Eigen::Vector3d::Zero());
  for (std::size_t f = 0; f < faces && std::getline(file, line); ++f) {
    std::istringstream words(line);
    std::size_t count = 0, a = 0, b = 0, c = 0;
    words >> count >> a >> b >> c;
    if (count != 3 || a >= vertices || b >= vertices || c >= vertices) continue;
    const Eigen::Vector3d n =
        (mesh.vertices[b] - mesh.vertices[a]).cross(mesh.vertices[c] - mesh.vertices[a]);
    for (const std::size_t v : {a, b, c}) mesh.normals[v] += n;
  }
  // Centred on the bounding box and scaled so that its longest side is 1.
  Eigen::Vector3d low = Eigen::Vector3d::Constant(HUGE_VAL), high = -low;
  for (const Eigen::Vector3d& v : mesh.vertices) {
    low = low.cwiseMin(v);
    high = high.cwiseMax(v);
  }
  const double scale = 1.0 / (high - low).maxCoeff();
  for (Eigen::Vector3d& v : mesh.vertices) v = (v - 0.5 * (low + high)) * scale;
  for (Eigen::Vector3d& n : mesh.normals)
    n = n.norm() > 0.0 ? n.normalized() : Eigen::Vector3d::UnitZ();
  return mesh;
}

struct Problem {
  std::vector<Correspondence> correspondences;
  Eigen::Matrix3d R_target_source;
};

std::vector<Problem> problems(int outlier_percent, PrimitiveType type) {
  static const Mesh mesh = readBunny();
  std::mt19937_64 rng(2020 + outlier_percent + (type == PrimitiveType::kPlane ? 1000 : 0));
  std::vector<Problem> out;
  if (mesh.vertices.size() < kPoints) return out;
  std::uniform_real_distribution<double> cube(-0.5, 0.5);
  std::normal_distribution<double> noise(0.0, kSigma);
  for (int p = 0; p < kProblems; ++p) {
    std::vector<std::size_t> order(mesh.vertices.size());
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::shuffle(order.begin(), order.end(), rng);
    Problem problem;
    problem.R_target_source = randomRotation(rng);
    const Eigen::Vector3d t(cube(rng), cube(rng), cube(rng));
    const int outliers = kPoints * outlier_percent / 100;
    for (int i = 0; i < kPoints; ++i) {
      const Eigen::Vector3d& x = mesh.vertices[order[static_cast<std::size_t>(i)]];
      Eigen::Vector3d y =
          problem.R_target_source * x + t + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
      if (i < outliers) y = Eigen::Vector3d(cube(rng), cube(rng), cube(rng));
      const Eigen::Vector3d n =
          problem.R_target_source * mesh.normals[order[static_cast<std::size_t>(i)]];
      problem.correspondences.push_back(type == PrimitiveType::kPlane
                                            ? Correspondence::pointToPlane(x, y, n)
                                            : Correspondence::pointToPoint(x, y));
    }
    out.push_back(std::move(problem));
  }
  return out;
}

// Runs `solve` (problem -> rotation) once on each problem and reports the successes, the median
// rotation error in degrees and the median time in milliseconds.
template <typename Solve>
void runProblems(benchmark::State& state, PrimitiveType type, Solve solve) {
  const std::vector<Problem> set = problems(static_cast<int>(state.range(0)), type);
  if (set.empty()) {
    state.SkipWithError("../shared/data/bun_zipper_res3.ply not found");
    return;
  }
  std::vector<double> errors, times;
  std::size_t k = 0;
  for (auto _ : state) {
    const Problem& problem = set[k++ % set.size()];
    const auto start = std::chrono::steady_clock::now();
    const Eigen::Matrix3d R = solve(problem);
    times.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
            .count());
    errors.push_back(geodesicAngle(R, problem.R_target_source) * 180.0 / M_PI);
  }
  const auto median = [](std::vector<double> values) {
    std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
    return values[values.size() / 2];
  };
  state.counters["success"] = static_cast<double>(
      std::count_if(errors.begin(), errors.end(), [](double e) { return e < kSuccessDegrees; }));
  state.counters["median_deg"] = median(errors);
  state.counters["median_ms"] = median(times);
}

void outlierRates(benchmark::internal::Benchmark* benchmark) {
  benchmark->ArgName("outliers")->Iterations(kProblems)->Unit(benchmark::kMillisecond);
  for (int rate : {0, 20, 50, 80, 90, 95, 99}) benchmark->Arg(rate);
}

void runCertreg(benchmark::State& state, PrimitiveType type, double anchor_bound = 0.0) {
  RobustSettings settings;
  settings.noise_bound = kNoiseBound;
  settings.anchor_bound = anchor_bound;
  RobustRegistration robust(settings);
  int warm = 0, solves = 0;
  runProblems(state, type, [&](const Problem& problem) {
    const RobustResult result = robust.solve(problem.correspondences);
    warm += result.warm_starts;
    solves += result.gnc_iterations + result.inlier_solves;
    return result.R_target_source;
  });
  // The weighted and inlier solves certified warm from the solve before.
  if (solves > 0) state.counters["warm_fraction"] = static_cast<double>(warm) / solves;
}

void BM_Robust_certreg(benchmark::State& state) { runCertreg(state, PrimitiveType::kPoint); }
BENCHMARK(BM_Robust_certreg)->Apply(outlierRates);

void BM_Robust_LeastSquares(benchmark::State& state) {
  Registration registration;
  runProblems(state, PrimitiveType::kPoint, [&](const Problem& problem) {
    return registration.solve(problem.correspondences).R_target_source;
  });
}
BENCHMARK(BM_Robust_LeastSquares)->Apply(outlierRates);

// Weighted Horn (Umeyama without scale): the rotation minimising sum w |R x + t - y|^2.
Eigen::Matrix3d weightedHorn(const std::vector<Correspondence>& c, const std::vector<double>& w,
                             Eigen::Vector3d& t) {
  double total = 0.0;
  Eigen::Vector3d mx = Eigen::Vector3d::Zero(), my = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < c.size(); ++i) {
    total += w[i];
    mx += w[i] * c[i].source_point;
    my += w[i] * c[i].target_point;
  }
  if (!(total > 0.0)) return Eigen::Matrix3d::Identity();
  mx /= total;
  my /= total;
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < c.size(); ++i) {
    H += w[i] * (c[i].target_point - my) * (c[i].source_point - mx).transpose();
  }
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0 ? -1.0 : 1.0;
  const Eigen::Matrix3d R = svd.matrixU() * D * svd.matrixV().transpose();
  t = my - R * mx;
  return R;
}

// GNC-TLS (Yang et al. 2020: mu from the convexity bound, factor 1.4, at most 100 iterations,
// until the weights are binary) around weighted Horn.
void BM_Robust_GncHorn(benchmark::State& state) {
  runProblems(state, PrimitiveType::kPoint, [](const Problem& problem) {
    const std::vector<Correspondence>& c = problem.correspondences;
    const double c2 = kNoiseBound * kNoiseBound;
    std::vector<double> w(c.size(), 1.0), r2(c.size());
    Eigen::Vector3d t;
    Eigen::Matrix3d R = weightedHorn(c, w, t);
    for (std::size_t i = 0; i < c.size(); ++i) r2[i] = squaredDistance(c[i], R, t);
    double mu = HUGE_VAL;
    for (const double r : r2) {
      if (2.0 * r > c2) mu = std::min(mu, c2 / (2.0 * r - c2));
    }
    for (int iteration = 0; std::isfinite(mu) && iteration < 100; ++iteration) {
      bool binary = true;
      for (std::size_t i = 0; i < c.size(); ++i) {
        const double r = r2[i];
        w[i] = r <= mu / (mu + 1.0) * c2   ? 1.0
               : r >= (mu + 1.0) / mu * c2 ? 0.0
                                           : std::sqrt(c2 / r * mu * (mu + 1.0)) - mu;
        binary = binary && std::min(w[i], 1.0 - w[i]) <= 1e-6;
      }
      R = weightedHorn(c, w, t);
      for (std::size_t i = 0; i < c.size(); ++i) r2[i] = squaredDistance(c[i], R, t);
      if (binary) break;
      mu *= 1.4;
    }
    return R;
  });
}
BENCHMARK(BM_Robust_GncHorn)->Apply(outlierRates);

#ifdef CERTREG_HAVE_TEASER
// TEASER++'s default robust solver (max clique, GNC-TLS rotation, adaptive voting), with the
// parameters of its own examples.
void BM_Robust_TEASER(benchmark::State& state) {
  runProblems(state, PrimitiveType::kPoint, [](const Problem& problem) {
    const auto n = static_cast<Eigen::Index>(problem.correspondences.size());
    Eigen::Matrix<double, 3, Eigen::Dynamic> source(3, n), target(3, n);
    for (Eigen::Index i = 0; i < n; ++i) {
      source.col(i) = problem.correspondences[static_cast<std::size_t>(i)].source_point;
      target.col(i) = problem.correspondences[static_cast<std::size_t>(i)].target_point;
    }
    teaser::RobustRegistrationSolver::Params params;
    params.noise_bound = kNoiseBound;
    params.cbar2 = 1;
    params.estimate_scaling = false;
    params.rotation_max_iterations = 100;
    params.rotation_gnc_factor = 1.4;
    params.rotation_estimation_algorithm =
        teaser::RobustRegistrationSolver::ROTATION_ESTIMATION_ALGORITHM::GNC_TLS;
    params.rotation_cost_threshold = 0.005;
    teaser::RobustRegistrationSolver solver(params);
    solver.solve(source, target);
    return Eigen::Matrix3d(solver.getSolution().rotation);
  });
}
BENCHMARK(BM_Robust_TEASER)->Apply(outlierRates);
#endif

// Point-to-plane correspondences (normals from the mesh, each plane through its target point),
// where TEASER++ has no answer: GNC alone, and with the planes' points as anchors in the pruning
// (anchor bound = noise bound, as the target points carry the same noise).
void BM_RobustPlanes_certreg(benchmark::State& state) { runCertreg(state, PrimitiveType::kPlane); }
BENCHMARK(BM_RobustPlanes_certreg)->Apply(outlierRates);

void BM_RobustPlanes_certregAnchored(benchmark::State& state) {
  runCertreg(state, PrimitiveType::kPlane, kNoiseBound);
}
BENCHMARK(BM_RobustPlanes_certregAnchored)->Apply(outlierRates);

}  // namespace

BENCHMARK_MAIN();
