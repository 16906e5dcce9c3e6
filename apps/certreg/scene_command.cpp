#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include <Eigen/Geometry>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <random>
#include <string>

#include "certreg/tools/scene.hpp"
#include "commands.hpp"
#include "validators.hpp"

namespace certreg::app {

namespace {

struct SceneOptions {
  std::string prefix = "scene";
  SceneLayout layout = SceneLayout::kBlocks;
  std::uint64_t seed = 1;
  double noise = 0.005;
  double spacing = 0.25;
  double rotation_degrees = 10.0;
  double view_offset = 1.0;  // the two scans are centred at (-offset, 0, 0) and (offset, 0, 0)
  double radius = 11.0;      // each scan keeps the scene within this distance of its centre
};

pcl::PointCloud<pcl::PointXYZ> toCloud(const std::vector<ScenePoint>& points) {
  pcl::PointCloud<pcl::PointXYZ> cloud;
  cloud.reserve(points.size());
  for (const ScenePoint& point : points) {
    const Eigen::Vector3f p = point.position.cast<float>();
    cloud.emplace_back(p.x(), p.y(), p.z());
  }
  return cloud;
}

int runScene(const SceneOptions& options) {
  std::mt19937_64 rng(options.seed);
  SceneSettings settings;
  settings.layout = options.layout;
  settings.noise = options.noise;
  settings.spacing = options.spacing;
  const std::vector<ScenePoint> scene = makeBuildingScene(settings, rng);
  Eigen::Isometry3d T_target_source = Eigen::Isometry3d::Identity();
  T_target_source.linear() = Eigen::AngleAxisd(options.rotation_degrees * M_PI / 180.0,
                                               Eigen::Vector3d(0.2, -0.3, 1.0).normalized())
                                 .toRotationMatrix();
  T_target_source.translation() = Eigen::Vector3d(1.5, -0.8, 0.3);
  const ScanPair pair =
      makeScanPair(scene, Eigen::Vector3d(-options.view_offset, 0.0, 0.0),
                   Eigen::Vector3d(options.view_offset, 0.0, 0.0), options.radius, T_target_source);
  const std::string source_path = options.prefix + "_source.pcd";
  const std::string target_path = options.prefix + "_target.pcd";
  const std::string pose_path = options.prefix + "_pose.txt";
  if (pcl::io::savePCDFileBinary(source_path, toCloud(pair.source)) < 0 ||
      pcl::io::savePCDFileBinary(target_path, toCloud(pair.target)) < 0) {
    std::cerr << options.prefix << ": cannot write the clouds\n";
    return 2;
  }
  std::ofstream pose(pose_path);
  pose.precision(17);
  pose << "# T_target_source of " << source_path << " onto " << target_path << " (certreg scene, "
       << toString(settings.layout) << ", seed " << options.seed << "), row-major\n";
  const Eigen::Matrix4d T = T_target_source.matrix();
  for (int i = 0; i < 4; ++i)
    pose << T(i, 0) << ' ' << T(i, 1) << ' ' << T(i, 2) << ' ' << T(i, 3) << "\n";
  if (!pose) {
    std::cerr << pose_path << ": cannot write file\n";
    return 2;
  }
  std::cout << source_path << ": " << pair.source.size() << " points\n"
            << target_path << ": " << pair.target.size() << " points\n"
            << pose_path << ": the true T_target_source\n";
  return 0;
}

}  // namespace

Command addSceneCommand(CLI::App& app) {
  auto options = std::make_shared<SceneOptions>();
  CLI::App* command = app.add_subcommand("scene", kSceneSummary);
  command
      ->add_option("--layout", options->layout,
                   "blocks: an open square with boxes and poles; street: two continuous "
                   "facades and lamp posts")
      ->transform(CLI::CheckedTransformer(
                      std::map<std::string, SceneLayout>{{"blocks", SceneLayout::kBlocks},
                                                         {"street", SceneLayout::kStreet}})
                      .description(""))
      ->type_name("blocks|street")
      ->default_str("blocks");
  command
      ->add_option("-o,--prefix", options->prefix,
                   "Writes PREFIX_source.pcd, PREFIX_target.pcd, PREFIX_pose.txt")
      ->capture_default_str();
  command->add_option("--seed", options->seed, "Random seed")->capture_default_str();
  command->add_option("--noise", options->noise, "Sampling noise (standard deviation)")
      ->check(nonNegativeFinite())
      ->capture_default_str();
  command->add_option("--spacing", options->spacing, "Sampling step")
      ->check(finiteRange(0.01, 10.0))
      ->capture_default_str();
  command->add_option("--rotation", options->rotation_degrees, "Rotation of the true pose (deg)")
      ->capture_default_str();
  command
      ->add_option("--view-offset", options->view_offset,
                   "Scan centres at -offset and +offset along x (less overlap when larger)")
      ->check(nonNegativeFinite())
      ->capture_default_str();
  command->add_option("--radius", options->radius, "Scan radius around each centre")
      ->check(positiveFinite())
      ->capture_default_str();
  return {command, [options] { return runScene(*options); }};
}

}  // namespace certreg::app
