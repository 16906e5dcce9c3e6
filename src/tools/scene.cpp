#include "certreg/tools/scene.hpp"

#include <cmath>

namespace certreg {

namespace {

// Samples the rectangle origin + s u + t v, s in [0, length_u], t in [0, length_v], whose
// outward normal is `normal`.
void sampleRectangle(const Eigen::Vector3d& origin, const Eigen::Vector3d& u, double length_u,
                     const Eigen::Vector3d& v, double length_v, const Eigen::Vector3d& normal,
                     const SceneSettings& settings, std::mt19937_64& rng,
                     std::vector<ScenePoint>& points) {
  std::normal_distribution<double> noise(0.0, settings.noise);
  const int steps_u = static_cast<int>(std::floor(length_u / settings.spacing));
  const int steps_v = static_cast<int>(std::floor(length_v / settings.spacing));
  for (int i = 0; i <= steps_u; ++i) {
    for (int j = 0; j <= steps_v; ++j) {
      ScenePoint point;
      point.position = origin + (i * settings.spacing) * u + (j * settings.spacing) * v +
                       Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
      point.normal = normal;
      points.push_back(point);
    }
  }
}

// A vertical pole of height h standing at `foot`, sampled every quarter spacing.
void samplePole(const Eigen::Vector3d& foot, double h, const SceneSettings& settings,
                std::normal_distribution<double>& noise, std::mt19937_64& rng,
                std::vector<ScenePoint>& points) {
  const double step = settings.spacing / 4.0;
  for (double z = step; z <= h; z += step) {
    ScenePoint point;
    point.position = foot + Eigen::Vector3d(noise(rng), noise(rng), z + noise(rng));
    point.normal = Eigen::Vector3d::UnitX();  // a line has no normal; any perpendicular
    points.push_back(point);
  }
}

std::vector<ScenePoint> makeBlocks(const SceneSettings& settings, std::mt19937_64& rng) {
  std::vector<ScenePoint> points;
  const double half = settings.extent / 2.0;
  sampleRectangle({-half, -half, 0.0}, Eigen::Vector3d::UnitX(), settings.extent,
                  Eigen::Vector3d::UnitY(), settings.extent, Eigen::Vector3d::UnitZ(), settings,
                  rng, points);
  std::uniform_real_distribution<double> position(-0.8 * half, 0.8 * half);
  std::uniform_real_distribution<double> size(1.5, 4.0);
  std::uniform_real_distribution<double> height(1.0, 5.0);
  std::uniform_real_distribution<double> heading(0.0, M_PI / 2.0);
  for (int box = 0; box < settings.boxes; ++box) {
    const double angle = heading(rng);
    const Eigen::Vector3d u(std::cos(angle), std::sin(angle), 0.0);
    const Eigen::Vector3d v(-std::sin(angle), std::cos(angle), 0.0);
    const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
    const double a = size(rng);
    const double b = size(rng);
    const double h = height(rng);
    const Eigen::Vector3d corner(position(rng), position(rng), 0.0);
    // Four walls (outward normals) and the roof. The ground under the box stays sampled: a
    // scanner would not see it, but it does no harm to registration.
    sampleRectangle(corner, u, a, up, h, -v, settings, rng, points);
    sampleRectangle(corner + b * v, u, a, up, h, v, settings, rng, points);
    sampleRectangle(corner, v, b, up, h, -u, settings, rng, points);
    sampleRectangle(corner + a * u, v, b, up, h, u, settings, rng, points);
    sampleRectangle(corner + h * up, u, a, v, b, up, settings, rng, points);
  }
  std::normal_distribution<double> noise(0.0, settings.noise);
  std::uniform_real_distribution<double> pole_height(3.0, 6.0);
  for (int pole = 0; pole < settings.poles; ++pole) {
    const Eigen::Vector3d foot(position(rng), position(rng), 0.0);
    samplePole(foot, pole_height(rng), settings, noise, rng, points);
  }
  return points;
}

std::vector<ScenePoint> makeStreet(const SceneSettings& settings, std::mt19937_64& rng) {
  std::vector<ScenePoint> points;
  const double half_length = settings.street_length / 2.0;
  const double half_width = settings.street_width / 2.0;
  const Eigen::Vector3d x = Eigen::Vector3d::UnitX();
  const Eigen::Vector3d y = Eigen::Vector3d::UnitY();
  const Eigen::Vector3d z = Eigen::Vector3d::UnitZ();
  sampleRectangle({-half_length, -half_width, 0.0}, x, settings.street_length, y,
                  settings.street_width, z, settings, rng, points);
  // The facades face the street.
  sampleRectangle({-half_length, -half_width, 0.0}, x, settings.street_length, z,
                  settings.facade_height, y, settings, rng, points);
  sampleRectangle({-half_length, half_width, 0.0}, x, settings.street_length, z,
                  settings.facade_height, -y, settings, rng, points);
  // Lamp posts evenly along the street, alternating sides, a metre off the facades.
  std::normal_distribution<double> noise(0.0, settings.noise);
  std::uniform_real_distribution<double> pole_height(3.0, 6.0);
  const double first = -half_length + 2.0;
  const double gap =
      settings.poles > 1 ? (settings.street_length - 4.0) / (settings.poles - 1) : 0.0;
  for (int pole = 0; pole < settings.poles; ++pole) {
    const double side = pole % 2 == 0 ? -1.0 : 1.0;
    const Eigen::Vector3d foot(first + pole * gap, side * (half_width - 1.0), 0.0);
    samplePole(foot, pole_height(rng), settings, noise, rng, points);
  }
  return points;
}

}  // namespace

const char* toString(SceneLayout layout) {
  return layout == SceneLayout::kBlocks ? "blocks" : "street";
}

std::vector<ScenePoint> makeBuildingScene(const SceneSettings& settings, std::mt19937_64& rng) {
  return settings.layout == SceneLayout::kBlocks ? makeBlocks(settings, rng)
                                                 : makeStreet(settings, rng);
}

ScanPair makeScanPair(const std::vector<ScenePoint>& scene, const Eigen::Vector3d& target_view,
                      const Eigen::Vector3d& source_view, double radius,
                      const Eigen::Isometry3d& T_target_source) {
  ScanPair pair;
  pair.T_target_source = T_target_source;
  const Eigen::Isometry3d T_source_target = T_target_source.inverse();
  for (const ScenePoint& point : scene) {
    if ((point.position - target_view).norm() <= radius) pair.target.push_back(point);
    if ((point.position - source_view).norm() <= radius) {
      ScenePoint moved;
      moved.position = T_source_target * point.position;
      moved.normal = T_source_target.linear() * point.normal;
      pair.source.push_back(moved);
    }
  }
  return pair;
}

}  // namespace certreg
