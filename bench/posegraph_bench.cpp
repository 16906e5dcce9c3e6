// certreg_posegraph_bench: certified pose-graph solves (solvePoseGraph) on the g2o benchmark
// graphs of ../shared/data/posegraph, side by side with SE-Sync (Rosen et al., IJRR 2019) when
// built with -DCERTREG_SESYNC_DIR (docs/posegraph.md), on the same objective: SE-Sync's
// isotropic weights from the files' information matrices. Also the dense and the sparse path on
// synthetic loops of 50 to 800 poses, for the crossover (PoseGraphSettings::dense_max_poses).
// The parsed graph is built outside the timed loop; each iteration is one whole solve.
#include <benchmark/benchmark.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "certreg/posegraph/g2o_file.hpp"
#include "certreg/posegraph/pose_graph_solver.hpp"

#ifdef CERTREG_HAVE_SESYNC
#include "SESync/SESync.h"
#include "SESync/SESync_utils.h"
#endif

namespace {

using namespace certreg;

constexpr std::size_t kLargestDense = 400;  // the dense path's benchmarks stop here (20 s at 800)
const char* const kGraphs[] = {"tinyGrid3D", "smallGrid3D", "sphere2500", "parking-garage"};

std::string graphPath(const std::string& name) {
  return std::string(CERTREG_SHARED_DATA_DIR) + "/posegraph/" + name + ".g2o";
}

void reportResult(benchmark::State& state, const PoseGraphResult& result) {
  state.counters["certified"] = result.certified() ? 1.0 : 0.0;
  state.counters["cost"] = result.cost;
  state.counters["relative_gap"] = result.relative_gap;
}

void solveGraph(benchmark::State& state, const PoseGraph& graph, PoseGraphSettings settings) {
  PoseGraphResult result;
  for (auto _ : state) {
    result = solvePoseGraph(graph, settings);
    benchmark::DoNotOptimize(result);
  }
  reportResult(state, result);
}

// A loop of `count` poses on a circle of radius 10 with a chord every third pose, measured
// with `noise` radians of rotation and `noise` units of translation noise.
PoseGraph loopGraph(std::size_t count, double noise) {
  std::mt19937_64 rng(count);
  std::normal_distribution<double> normal;
  std::vector<Pose> truth(count);
  for (std::size_t k = 0; k < count; ++k) {
    const double angle = 2.0 * M_PI * static_cast<double>(k) / static_cast<double>(count);
    truth[k].R = Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    truth[k].t = Eigen::Vector3d(10.0 * std::cos(angle), 10.0 * std::sin(angle), normal(rng));
  }
  PoseGraph graph;
  graph.pose_count = count;
  auto measure = [&](std::size_t i, std::size_t j) {
    PoseGraphEdge edge;
    edge.i = i;
    edge.j = j;
    const Eigen::Vector3d w(normal(rng), normal(rng), normal(rng));
    edge.R_ij = truth[i].R.transpose() * truth[j].R *
                Eigen::AngleAxisd(noise * w.norm(), w.normalized()).toRotationMatrix();
    edge.t_ij = truth[i].R.transpose() * (truth[j].t - truth[i].t) +
                noise * Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
    edge.kappa = 10.0;
    edge.tau = 2.0;
    graph.edges.push_back(edge);
  };
  for (std::size_t k = 0; k < count; ++k) measure(k, (k + 1) % count);
  for (std::size_t k = 0; k + 3 < count; k += 3) measure(k, k + 3);
  return graph;
}

void registerBenchmarks() {
  for (const char* name : kGraphs) {
    const std::string path = graphPath(name);
    if (!std::filesystem::exists(path)) continue;
    const G2oFile file = readG2oFile(path);
    if (!file.ok()) continue;
    benchmark::RegisterBenchmark((std::string("certreg/") + name).c_str(),
                                 [graph = file.graph](benchmark::State& state) {
                                   solveGraph(state, graph, PoseGraphSettings());
                                 })
        ->Unit(benchmark::kMillisecond)
        ->MeasureProcessCPUTime()
        ->UseRealTime();
    if (file.graph.pose_count <= kLargestDense) {
      for (const bool sparse : {false, true}) {
        PoseGraphSettings settings;
        settings.dense_max_poses = sparse ? 0 : file.graph.pose_count;
        benchmark::RegisterBenchmark((std::string(sparse ? "sparse/" : "dense/") + name).c_str(),
                                     [graph = file.graph, settings](benchmark::State& state) {
                                       solveGraph(state, graph, settings);
                                     })
            ->Unit(benchmark::kMillisecond);
      }
    }
#ifdef CERTREG_HAVE_SESYNC
    benchmark::RegisterBenchmark(
        (std::string("SE-Sync/") + name).c_str(),
        [path](benchmark::State& state) {
          std::size_t pose_count = 0;
          const SESync::measurements_t measurements = SESync::read_g2o_file(path, pose_count);
          SESync::SESyncOpts options;
          options.verbose = false;
          options.num_threads = 1;
          SESync::SESyncResult result;
          for (auto _ : state) {
            result = SESync::SESync(measurements, options);
            benchmark::DoNotOptimize(result);
          }
          state.counters["F"] = result.Fxhat;
          state.counters["certified"] = result.status == SESync::GlobalOpt ? 1.0 : 0.0;
        })
        ->Unit(benchmark::kMillisecond)
        ->MeasureProcessCPUTime()
        ->UseRealTime();
#endif
  }
  for (const std::size_t count : {25, 50, 100, 200, 400, 800}) {
    const PoseGraph graph = loopGraph(count, 0.05);
    for (const bool sparse : {false, true}) {
      if (!sparse && count > kLargestDense) continue;
      PoseGraphSettings settings;
      settings.dense_max_poses = sparse ? 0 : count;
      const std::string name =
          std::string(sparse ? "sparse" : "dense") + "/loop" + std::to_string(count);
      benchmark::RegisterBenchmark(name.c_str(), [graph, settings](benchmark::State& state) {
        solveGraph(state, graph, settings);
      })->Unit(benchmark::kMillisecond);
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  registerBenchmarks();
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
