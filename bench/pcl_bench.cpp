// certreg_pcl_bench: one certified registration step beside PCL's estimators on the same
// correspondences (10^3 to 10^5), and whole ICP runs on a scene of about 10^5 points.
#include <benchmark/benchmark.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp.h>
#include <pcl/registration/transformation_estimation_point_to_plane.h>
#include <pcl/registration/transformation_estimation_point_to_plane_lls.h>
#include <pcl/registration/transformation_estimation_svd.h>

#include <Eigen/Geometry>
#include <cmath>
#include <map>
#include <random>
#include <string>

#include "certreg/pcl/correspondence_estimation_by_primitive.hpp"
#include "certreg/pcl/primitives.hpp"
#include "certreg/pcl/transformation_estimation_certified.hpp"
#include "certreg/tools/scene.hpp"

namespace {

using Point = pcl::PointNormal;
using Cloud = pcl::PointCloud<Point>;

// n points of a smooth surface with analytic normals (source), and the target: the source moved
// by a small pose plus 1 mm noise; correspondences are i <-> i.
struct StepProblem {
  Cloud source;
  Cloud target;
  pcl::Correspondences correspondences;
};

const StepProblem& stepProblem(std::size_t n) {
  static std::map<std::size_t, StepProblem> cache;
  auto found = cache.find(n);
  if (found != cache.end()) return found->second;
  StepProblem& problem = cache[n];
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  std::normal_distribution<float> noise(0.0f, 0.001f);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() =
      Eigen::AngleAxisd(0.1, Eigen::Vector3d(0.3, -0.5, 0.8).normalized()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(0.05, -0.02, 0.03);
  for (std::size_t i = 0; i < n; ++i) {
    const double x = uniform(rng);
    const double y = uniform(rng);
    const double z = 0.3 * std::sin(2.0 * x) * std::cos(1.5 * y) + 0.2 * x * x;
    const Eigen::Vector3d normal =
        Eigen::Vector3d(-(0.6 * std::cos(2.0 * x) * std::cos(1.5 * y) + 0.4 * x),
                        0.45 * std::sin(2.0 * x) * std::sin(1.5 * y), 1.0)
            .normalized();
    Point source;
    source.getVector3fMap() = Eigen::Vector3d(x, y, z).cast<float>();
    source.getNormalVector3fMap() = normal.cast<float>();
    Point target;
    target.getVector3fMap() = (T * Eigen::Vector3d(x, y, z)).cast<float>() +
                              Eigen::Vector3f(noise(rng), noise(rng), noise(rng));
    target.getNormalVector3fMap() = (T.linear() * normal).cast<float>();
    problem.source.push_back(source);
    problem.target.push_back(target);
    problem.correspondences.emplace_back(static_cast<int>(i), static_cast<int>(i), 0.0f);
  }
  return problem;
}

template <typename Estimator>
void runStep(benchmark::State& state, const Estimator& estimator) {
  const StepProblem& problem = stepProblem(static_cast<std::size_t>(state.range(0)));
  Eigen::Matrix4f T;
  for (auto _ : state) {
    estimator.estimateRigidTransformation(problem.source, problem.target, problem.correspondences,
                                          T);
    benchmark::DoNotOptimize(T);
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
}

// The certified steps cold, as from a fresh estimator: a warm start would certify the repeated
// problem from the step before (BM_Step_CertifiedPointToPlaneWarm).
void BM_Step_CertifiedPointToPlane(benchmark::State& state) {
  certreg::TransformationEstimationCertified<Point, Point> estimator;
  estimator.setMetric(certreg::Metric::kPointToPlane);
  estimator.setWarmStart(false);
  runStep(state, estimator);
  state.counters["certified"] = estimator.lastCertificate().certified() ? 1 : 0;
}

void BM_Step_CertifiedPointToPlaneWarm(benchmark::State& state) {
  certreg::TransformationEstimationCertified<Point, Point> estimator;
  estimator.setMetric(certreg::Metric::kPointToPlane);
  runStep(state, estimator);
  state.counters["certified"] = estimator.lastCertificate().certified() ? 1 : 0;
}

void BM_Step_PclPointToPlaneLLS(benchmark::State& state) {
  runStep(state, pcl::registration::TransformationEstimationPointToPlaneLLS<Point, Point>());
}

void BM_Step_PclPointToPlaneLM(benchmark::State& state) {
  runStep(state, pcl::registration::TransformationEstimationPointToPlane<Point, Point>());
}

void BM_Step_CertifiedPointToPoint(benchmark::State& state) {
  certreg::TransformationEstimationCertified<Point, Point> estimator;
  estimator.setMetric(certreg::Metric::kPointToPoint);
  estimator.setWarmStart(false);
  runStep(state, estimator);
  state.counters["certified"] = estimator.lastCertificate().certified() ? 1 : 0;
}

void BM_Step_PclPointToPointSVD(benchmark::State& state) {
  runStep(state, pcl::registration::TransformationEstimationSVD<Point, Point>());
}

BENCHMARK(BM_Step_CertifiedPointToPlane)
    ->RangeMultiplier(10)
    ->Range(1000, 100000)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Step_CertifiedPointToPlaneWarm)
    ->RangeMultiplier(10)
    ->Range(1000, 100000)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Step_PclPointToPlaneLLS)
    ->RangeMultiplier(10)
    ->Range(1000, 100000)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Step_PclPointToPlaneLM)
    ->RangeMultiplier(10)
    ->Range(1000, 100000)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Step_CertifiedPointToPoint)
    ->RangeMultiplier(10)
    ->Range(1000, 100000)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Step_PclPointToPointSVD)
    ->RangeMultiplier(10)
    ->Range(1000, 100000)
    ->Unit(benchmark::kMicrosecond);

// Two scans of the building scene sampled every 6 cm (about 10^5 points each), target normals
// estimated once; ICP point-to-plane from the true pose perturbed by 3 degrees and 10 cm.
struct IcpProblem {
  Cloud::Ptr source = std::make_shared<Cloud>();
  Cloud::Ptr target = std::make_shared<Cloud>();
  Eigen::Matrix4f guess;
};

// The scene's points as a PCL cloud (normals left for PCL to estimate, as from a scanner).
Cloud::Ptr cloudOf(const std::vector<certreg::ScenePoint>& points) {
  auto cloud = std::make_shared<Cloud>();
  cloud->reserve(points.size());
  for (const certreg::ScenePoint& scene_point : points) {
    Point point;
    point.getVector3fMap() = scene_point.position.cast<float>();
    cloud->push_back(point);
  }
  return cloud;
}

// Two scans of a building scene (seed 1) sampled every `spacing`, the source moved by the
// demo's pose with a rotation of `radians` (as `certreg scene`).
certreg::ScanPair demoScans(certreg::SceneLayout layout, double spacing, double radians,
                            Eigen::Isometry3d& truth) {
  std::mt19937_64 rng(1);
  certreg::SceneSettings settings;
  settings.layout = layout;
  settings.spacing = spacing;
  const std::vector<certreg::ScenePoint> scene = certreg::makeBuildingScene(settings, rng);
  truth = Eigen::Isometry3d::Identity();
  truth.linear() =
      Eigen::AngleAxisd(radians, Eigen::Vector3d(0.2, -0.3, 1.0).normalized()).toRotationMatrix();
  truth.translation() = Eigen::Vector3d(1.5, -0.8, 0.3);
  return certreg::makeScanPair(scene, {-1.0, 0.0, 0.0}, {1.0, 0.0, 0.0}, 11.0, truth);
}

const IcpProblem& icpProblem() {
  static IcpProblem problem = [] {
    IcpProblem p;
    Eigen::Isometry3d T;
    const certreg::ScanPair pair = demoScans(certreg::SceneLayout::kBlocks, 0.06, 0.17, T);
    p.source = cloudOf(pair.source);
    p.target = cloudOf(pair.target);
    pcl::NormalEstimationOMP<Point, Point> normals;
    normals.setInputCloud(p.target);
    normals.setKSearch(20);
    normals.compute(*p.target);
    Eigen::Isometry3d perturbation = Eigen::Isometry3d::Identity();
    perturbation.linear() =
        Eigen::AngleAxisd(3.0 * M_PI / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    perturbation.translation() = Eigen::Vector3d(0.1, 0.0, 0.0);
    p.guess = (perturbation * T).matrix().cast<float>();
    return p;
  }();
  return problem;
}

// nr_iterations_ is protected in pcl::IterativeClosestPoint: expose it for the report.
struct IterationCount : pcl::IterativeClosestPoint<Point, Point> {
  using pcl::IterativeClosestPoint<Point, Point>::nr_iterations_;
};

template <typename Estimator>
void runIcp(benchmark::State& state, std::shared_ptr<Estimator> estimator) {
  const IcpProblem& problem = icpProblem();
  int iterations = 0;
  double fitness = 0.0;
  for (auto _ : state) {
    IterationCount icp;
    icp.setInputSource(problem.source);
    icp.setInputTarget(problem.target);
    icp.setMaximumIterations(30);
    icp.setMaxCorrespondenceDistance(0.5);
    icp.setTransformationEpsilon(1e-8);
    icp.setTransformationEstimation(estimator);
    Cloud aligned;
    icp.align(aligned, problem.guess);
    iterations = icp.nr_iterations_;
    fitness = icp.getFitnessScore(0.25);
  }
  state.counters["points"] = static_cast<double>(problem.source->size());
  state.counters["icp_iterations"] = iterations;
  state.counters["fitness"] = fitness;
}

void BM_Icp_CertifiedPointToPlane(benchmark::State& state) {
  auto estimator = std::make_shared<certreg::TransformationEstimationCertified<Point, Point>>();
  runIcp(state, estimator);
}

void BM_Icp_PclPointToPlaneLLS(benchmark::State& state) {
  runIcp(
      state,
      std::make_shared<pcl::registration::TransformationEstimationPointToPlaneLLS<Point, Point>>());
}

BENCHMARK(BM_Icp_CertifiedPointToPlane)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_Icp_PclPointToPlaneLLS)->Unit(benchmark::kMillisecond)->Iterations(3);

// Basin of convergence on both layouts (`certreg scene --spacing 0.35 --layout blocks|street`):
// ICP from the true pose rotated by `angle` degrees about a random axis, 100 axes per angle; a
// success ends within 0.5 degrees and 10 cm of the truth. Counters: success rate per metric,
// with PCL's nearest-neighbour correspondences and with like-to-like ones (both clouds labelled
// by classifyPrimitives).
void BM_InitialRotationSweep(benchmark::State& state) {
  const auto layout = static_cast<certreg::SceneLayout>(state.range(0));
  Eigen::Isometry3d truth;
  const certreg::ScanPair pair = demoScans(layout, 0.35, 10.0 * M_PI / 180.0, truth);
  const Cloud::Ptr source = cloudOf(pair.source);
  const Cloud::Ptr target = cloudOf(pair.target);
  pcl::NormalEstimationOMP<Point, Point> normals;
  normals.setInputCloud(target);
  normals.setKSearch(15);
  normals.compute(*target);
  certreg::ClassifySettings classify;
  classify.k_neighbours = 15;
  const auto target_labels = std::make_shared<const std::vector<certreg::PointPrimitive>>(
      certreg::classifyPrimitives(*target, classify));
  const auto source_labels = std::make_shared<const std::vector<certreg::PointPrimitive>>(
      certreg::classifyPrimitives(*source, classify));
  const double angle = static_cast<double>(state.range(1)) * M_PI / 180.0;
  constexpr int kTrials = 100;
  struct Variant {
    const char* counter;
    certreg::Metric metric;
    bool like_to_like;
  };
  const Variant variants[] = {{"point_success", certreg::Metric::kPointToPoint, false},
                              {"plane_success", certreg::Metric::kPointToPlane, false},
                              {"mixed_success", certreg::Metric::kMixed, false},
                              {"plane_like_success", certreg::Metric::kPointToPlane, true},
                              {"mixed_like_success", certreg::Metric::kMixed, true}};
  std::map<std::string, int> successes;
  for (auto _ : state) {
    std::mt19937_64 axes(static_cast<std::uint64_t>(state.range(1)));
    std::normal_distribution<double> normal;
    for (int trial = 0; trial < kTrials; ++trial) {
      const Eigen::Vector3d axis =
          Eigen::Vector3d(normal(axes), normal(axes), normal(axes)).normalized();
      const Eigen::Matrix4f guess =
          (Eigen::Isometry3d(Eigen::AngleAxisd(angle, axis)) * truth).matrix().cast<float>();
      for (const Variant& variant : variants) {
        auto estimator =
            std::make_shared<certreg::TransformationEstimationCertified<Point, Point>>();
        estimator->setMetric(variant.metric);
        estimator->setTargetPrimitives(target_labels);
        pcl::IterativeClosestPoint<Point, Point> icp;
        icp.setInputSource(source);
        icp.setInputTarget(target);
        if (variant.like_to_like) {
          auto matching =
              std::make_shared<certreg::CorrespondenceEstimationByPrimitive<Point, Point>>();
          matching->setSourcePrimitives(source_labels);
          matching->setTargetPrimitives(target_labels);
          icp.setCorrespondenceEstimation(matching);
        }
        icp.setMaximumIterations(60);
        icp.setMaxCorrespondenceDistance(1.0);
        icp.setTransformationEpsilon(1e-8);
        icp.setTransformationEstimation(estimator);
        Cloud aligned;
        icp.align(aligned, guess);
        const Eigen::Matrix4d T = icp.getFinalTransformation().cast<double>();
        const Eigen::AngleAxisd error(
            Eigen::Matrix3d(truth.linear().transpose() * T.topLeftCorner<3, 3>()));
        const double translation_error = (T.topRightCorner<3, 1>() - truth.translation()).norm();
        successes[variant.counter] +=
            error.angle() < 0.5 * M_PI / 180.0 && translation_error < 0.1 ? 1 : 0;
      }
    }
  }
  state.SetLabel(certreg::toString(layout));
  for (const auto& [counter, count] : successes) {
    state.counters[counter] = count / static_cast<double>(kTrials);
  }
  int counts[3] = {0, 0, 0};
  for (const certreg::PointPrimitive& label : *target_labels) {
    ++counts[static_cast<int>(label.type)];
  }
  state.counters["target_points"] = counts[0];
  state.counters["target_lines"] = counts[1];
  state.counters["target_planes"] = counts[2];
}

BENCHMARK(BM_InitialRotationSweep)
    ->ArgsProduct({{static_cast<int>(certreg::SceneLayout::kBlocks),
                    static_cast<int>(certreg::SceneLayout::kStreet)},
                   benchmark::CreateDenseRange(15, 90, 15)})
    ->Iterations(1)
    ->Unit(benchmark::kSecond);

}  // namespace

BENCHMARK_MAIN();
