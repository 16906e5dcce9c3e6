// certreg_align_bench: global registration of realistic pairs with no initial guess. Each pair
// is made from a real cloud (../shared/data: the bunny mesh, sampled on its surface, and the
// scans bun0, bun4): source and target subsampled independently, the target cropped by a plane
// to about 80% of its points, Gaussian noise of 0.3% of the size (bounding-box diagonal) on both,
// the source moved by a rotation of 60 to 180 degrees about a random axis and a translation up
// to half the size. 12 pairs, written to align_pairs/ in the working directory (PCD, and the true
// T_target_source as text) for the peers outside this program (bench/open3d_align.py).
// Success: rotation within 2 degrees and translation within 2% of the size. Each benchmark
// registers every pair once (Iterations(12)); counters: successes, median time.
//   certreg: `certreg align` with default settings, the whole process (CERTREG_CLI);
//   SampleConsensusPrerejective: PCL's, on the same downsampling, normals and FPFH as certreg
//   align's defaults (voxel = diagonal / 40, radii 2 and 5 voxels), then PCL's ICP, in-process.
#include <benchmark/benchmark.h>
#include <pcl/common/common.h>
#include <pcl/common/transforms.h>
#include <pcl/console/print.h>
#include <pcl/features/fpfh_omp.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/filters/filter.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp.h>
#include <pcl/registration/sample_consensus_prerejective.h>
#include <sys/stat.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "certreg/so3.hpp"
#include "certreg/tools/synthetic.hpp"

namespace {

using Cloud = pcl::PointCloud<pcl::PointNormal>;
constexpr int kPairs = 12;
constexpr double kSuccessDegrees = 2.0;
constexpr double kSuccessSizeFraction = 0.02;

double diagonal(const Cloud& cloud) {
  pcl::PointNormal low, high;
  pcl::getMinMax3D(cloud, low, high);
  return (high.getVector3fMap() - low.getVector3fMap()).cast<double>().norm();
}

// Points sampled uniformly on the mesh's surface (area-weighted triangles).
Cloud surfaceSample(const pcl::PolygonMesh& mesh, int count, std::mt19937_64& rng) {
  pcl::PointCloud<pcl::PointXYZ> vertices;
  pcl::fromPCLPointCloud2(mesh.cloud, vertices);
  std::vector<double> areas;
  for (const pcl::Vertices& face : mesh.polygons) {
    const Eigen::Vector3f a = vertices[face.vertices[0]].getVector3fMap();
    const Eigen::Vector3f b = vertices[face.vertices[1]].getVector3fMap();
    const Eigen::Vector3f c = vertices[face.vertices[2]].getVector3fMap();
    areas.push_back(0.5 * (b - a).cross(c - a).norm());
  }
  std::discrete_distribution<std::size_t> pick(areas.begin(), areas.end());
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  Cloud out;
  for (int i = 0; i < count; ++i) {
    const pcl::Vertices& face = mesh.polygons[pick(rng)];
    double u = unit(rng), v = unit(rng);
    if (u + v > 1.0) u = 1.0 - u, v = 1.0 - v;
    pcl::PointNormal p;
    p.getVector3fMap() = vertices[face.vertices[0]].getVector3fMap() +
                         static_cast<float>(u) * (vertices[face.vertices[1]].getVector3fMap() -
                                                  vertices[face.vertices[0]].getVector3fMap()) +
                         static_cast<float>(v) * (vertices[face.vertices[2]].getVector3fMap() -
                                                  vertices[face.vertices[0]].getVector3fMap());
    out.push_back(p);
  }
  return out;
}

Cloud subsample(const Cloud& cloud, double fraction, std::mt19937_64& rng) {
  std::bernoulli_distribution keep(fraction);
  Cloud out;
  for (const pcl::PointNormal& p : cloud) {
    if (keep(rng)) out.push_back(p);
  }
  return out;
}

// Keeps the points on one side of a plane with a random normal, about `fraction` of them.
Cloud crop(const Cloud& cloud, double fraction, std::mt19937_64& rng) {
  std::normal_distribution<double> gauss(0.0, 1.0);
  const Eigen::Vector3f n =
      Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng)).normalized().cast<float>();
  std::vector<float> heights;
  for (const pcl::PointNormal& p : cloud) heights.push_back(n.dot(p.getVector3fMap()));
  std::vector<float> sorted = heights;
  std::sort(sorted.begin(), sorted.end());
  const float cut =
      sorted[static_cast<std::size_t>(fraction * static_cast<double>(sorted.size() - 1))];
  Cloud out;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (heights[i] <= cut) out.push_back(cloud[i]);
  }
  return out;
}

void addNoise(Cloud& cloud, double sigma, std::mt19937_64& rng) {
  std::normal_distribution<float> noise(0.0f, static_cast<float>(sigma));
  for (pcl::PointNormal& p : cloud)
    p.getVector3fMap() += Eigen::Vector3f(noise(rng), noise(rng), noise(rng));
}

struct Pair {
  std::string source, target, truth_path;
  Eigen::Matrix4d T_target_source;
  double size = 0.0;
};

// Writes the pairs (once per process) and returns them; empty when the shared data is absent.
const std::vector<Pair>& pairs() {
  static const std::vector<Pair> made = [] {
    std::vector<Pair> out;
    const std::string data = CERTREG_SHARED_DATA_DIR;
    pcl::PolygonMesh mesh;
    Cloud bun0, bun4;
    if (pcl::io::loadPLYFile(data + "/bun_zipper_res3.ply", mesh) < 0 ||
        pcl::io::loadPCDFile(data + "/bun0.pcd", bun0) < 0 ||
        pcl::io::loadPCDFile(data + "/bun4.pcd", bun4) < 0) {
      return out;
    }
    mkdir("align_pairs", 0755);
    std::mt19937_64 rng(2024);
    std::uniform_real_distribution<double> angle(60.0, 180.0), unit(-0.5, 0.5);
    std::normal_distribution<double> gauss(0.0, 1.0);
    for (int k = 0; k < kPairs; ++k) {
      const int kind = k % 3;
      Cloud source, target;
      if (kind == 0) {
        source = surfaceSample(mesh, 8000, rng);
        target = surfaceSample(mesh, 8000, rng);
      } else {
        const Cloud& scan = kind == 1 ? bun0 : bun4;
        source = subsample(scan, 0.8, rng);
        target = subsample(scan, 0.8, rng);
      }
      target = crop(target, 0.8, rng);
      Pair pair;
      pair.size = diagonal(target);
      addNoise(source, 0.003 * pair.size, rng);
      addNoise(target, 0.003 * pair.size, rng);
      const Eigen::Vector3d axis = Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng)).normalized();
      const Eigen::Matrix3d R =
          Eigen::AngleAxisd(angle(rng) * M_PI / 180.0, axis).toRotationMatrix();
      const Eigen::Vector3d t(unit(rng) * pair.size, unit(rng) * pair.size, unit(rng) * pair.size);
      // The source moved by the inverse: T_target_source maps it back onto the target.
      Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
      T.topLeftCorner<3, 3>() = R;
      T.topRightCorner<3, 1>() = t;
      Cloud moved;
      pcl::transformPointCloud(source, moved, Eigen::Matrix4d(T.inverse()).cast<float>());
      const std::string stem = "align_pairs/pair" + std::to_string(k);
      pair.source = stem + "_source.pcd";
      pair.target = stem + "_target.pcd";
      pair.truth_path = stem + "_truth.txt";
      pair.T_target_source = T;
      pcl::io::savePCDFileBinary(pair.source, moved);
      pcl::io::savePCDFileBinary(pair.target, target);
      std::ofstream truth(pair.truth_path);
      truth.precision(17);
      truth << T << "\n";
      out.push_back(pair);
    }
    return out;
  }();
  return made;
}

bool success(const Pair& pair, const Eigen::Matrix4d& T) {
  return certreg::geodesicAngle(T.topLeftCorner<3, 3>(),
                                pair.T_target_source.topLeftCorner<3, 3>()) <
             kSuccessDegrees * M_PI / 180.0 &&
         (T.topRightCorner<3, 1>() - pair.T_target_source.topRightCorner<3, 1>()).norm() <
             kSuccessSizeFraction * pair.size;
}

template <typename Align>
void runPairs(benchmark::State& state, Align align) {
  const std::vector<Pair>& set = pairs();
  if (set.empty()) {
    state.SkipWithError("../shared/data (bunny mesh and scans) not found");
    return;
  }
  std::vector<double> times;
  int successes = 0;
  std::size_t k = 0;
  for (auto _ : state) {
    const Pair& pair = set[k++ % set.size()];
    const auto start = std::chrono::steady_clock::now();
    const Eigen::Matrix4d T = align(pair);
    times.push_back(
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    successes += success(pair, T) ? 1 : 0;
  }
  std::nth_element(times.begin(), times.begin() + times.size() / 2, times.end());
  state.counters["success"] = successes;
  state.counters["median_s"] = times[times.size() / 2];
}

void pairIterations(benchmark::internal::Benchmark* benchmark) {
  benchmark->Iterations(kPairs)->Unit(benchmark::kMillisecond);
}

// `certreg align SOURCE TARGET`, default settings, whole process; the 4x4 from its last lines.
void BM_Align_certreg(benchmark::State& state) {
  runPairs(state, [](const Pair& pair) {
    const std::string command =
        std::string(CERTREG_CLI) + " align " + pair.source + " " + pair.target + " 2>&1";
    FILE* pipe = popen(command.c_str(), "r");
    std::string out;
    char buffer[4096];
    for (std::size_t n; (n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0;)
      out.append(buffer, n);
    pclose(pipe);
    Eigen::Matrix4d T = Eigen::Matrix4d::Zero();
    const std::size_t at = out.find("T_target_source =\n");
    if (at == std::string::npos) return T;
    std::istringstream numbers(out.substr(at + 18));
    for (int i = 0; i < 16; ++i) numbers >> T(i / 4, i % 4);
    return T;
  });
}
BENCHMARK(BM_Align_certreg)->Apply(pairIterations);

// PCL's SampleConsensusPrerejective (its tutorial's settings, with the inlier threshold of
// certreg align's noise bound), then point-to-point ICP, on certreg align's default features.
void BM_Align_SampleConsensusPrerejective(benchmark::State& state) {
  pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
  runPairs(state, [](const Pair& pair) {
    Cloud source, target;
    pcl::io::loadPCDFile(pair.source, source);
    pcl::io::loadPCDFile(pair.target, target);
    const double voxel = std::max(diagonal(source), diagonal(target)) / 40.0;
    const auto prepare = [&](const Cloud& cloud, Cloud::Ptr& down,
                             pcl::PointCloud<pcl::FPFHSignature33>::Ptr& features) {
      pcl::VoxelGrid<pcl::PointNormal> grid;
      grid.setInputCloud(std::make_shared<Cloud>(cloud));
      grid.setLeafSize(static_cast<float>(voxel), static_cast<float>(voxel),
                       static_cast<float>(voxel));
      down = std::make_shared<Cloud>();
      grid.filter(*down);
      pcl::NormalEstimationOMP<pcl::PointNormal, pcl::PointNormal> normals;
      normals.setInputCloud(down);
      normals.setRadiusSearch(2.0 * voxel);
      normals.compute(*down);
      pcl::Indices kept;  // points without a normal give FPFH NaN angles
      pcl::removeNaNNormalsFromPointCloud(*down, *down, kept);
      pcl::FPFHEstimationOMP<pcl::PointNormal, pcl::PointNormal, pcl::FPFHSignature33> fpfh;
      fpfh.setInputCloud(down);
      fpfh.setInputNormals(down);
      fpfh.setRadiusSearch(5.0 * voxel);
      features = std::make_shared<pcl::PointCloud<pcl::FPFHSignature33>>();
      fpfh.compute(*features);
    };
    Cloud::Ptr source_down, target_down;
    pcl::PointCloud<pcl::FPFHSignature33>::Ptr source_features, target_features;
    prepare(source, source_down, source_features);
    prepare(target, target_down, target_features);
    pcl::SampleConsensusPrerejective<pcl::PointNormal, pcl::PointNormal, pcl::FPFHSignature33> scp;
    scp.setInputSource(source_down);
    scp.setSourceFeatures(source_features);
    scp.setInputTarget(target_down);
    scp.setTargetFeatures(target_features);
    scp.setMaximumIterations(50000);
    scp.setNumberOfSamples(3);
    scp.setCorrespondenceRandomness(5);
    scp.setSimilarityThreshold(0.9f);
    scp.setMaxCorrespondenceDistance(static_cast<float>(1.5 * voxel));
    scp.setInlierFraction(0.25f);
    Cloud aligned;
    scp.align(aligned);
    pcl::IterativeClosestPoint<pcl::PointNormal, pcl::PointNormal> icp;
    icp.setInputSource(source_down);
    icp.setInputTarget(target_down);
    icp.setMaxCorrespondenceDistance(1.5 * voxel);
    icp.setMaximumIterations(30);
    icp.align(aligned, scp.getFinalTransformation());
    return Eigen::Matrix4d(icp.getFinalTransformation().cast<double>());
  });
}
BENCHMARK(BM_Align_SampleConsensusPrerejective)->Apply(pairIterations);

}  // namespace

BENCHMARK_MAIN();
