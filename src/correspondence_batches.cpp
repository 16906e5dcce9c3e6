// QuadraticFormAccumulator::add over a vector of correspondences: the rank-one terms (planes,
// and each line as the two planes of an orthonormal basis normal to it, as addPointToLine adds
// them) gathered into chunks for the batch kernel; points and information matrices term by term.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "certreg/quadratic_form.hpp"
#include "rounding.hpp"

namespace certreg {

namespace {

// Columns a chunk: whole kernel blocks (kBlockTerms), 20 KB of staging, in L1 and L2.
constexpr Eigen::Index kChunkColumns = 2 * QuadraticFormAccumulator::kBlockTerms;

// The staged rank-one terms: columns 0 to count - 1 of x, y (uncentred), c and weights.
struct RankOneChunk {
  Eigen::Matrix<double, 3, kChunkColumns> x;
  Eigen::Matrix<double, 3, kChunkColumns> y;
  Eigen::Matrix<double, 3, kChunkColumns> c;
  Eigen::Matrix<double, kChunkColumns, 1> weights;
  Eigen::Index count = 0;

  void push(const Eigen::Vector3d& source, const Eigen::Vector3d& target,
            const Eigen::Vector3d& normal, double weight) {
    x.col(count) = source;
    y.col(count) = target;
    c.col(count) = normal;
    weights(count) = weight;
    ++count;
  }
};

}  // namespace

void QuadraticFormAccumulator::add(const std::vector<Correspondence>& correspondences) {
  RankOneChunk chunk;
  auto flush = [&] {
    const bool added = addRankOnesSimd(chunk.x.leftCols(chunk.count), chunk.y.leftCols(chunk.count),
                                       chunk.c.leftCols(chunk.count), chunk.weights.data());
    if (!added) {
      for (Eigen::Index i = 0; i < chunk.count; ++i) {
        addRankOne(chunk.x.col(i) - source_centre_, chunk.y.col(i) - target_centre_, chunk.c.col(i),
                   chunk.weights(i));
      }
    }
    chunk.count = 0;
  };
  for (const Correspondence& correspondence : correspondences) {
    if (correspondence.information || correspondence.type == PrimitiveType::kPoint) {
      add(correspondence);
      continue;
    }
    const Eigen::Vector3d direction = correspondence.target_direction.normalized();
    const double weight = correspondence.weight;
    if (correspondence.type == PrimitiveType::kPlane) {
      chunk.push(correspondence.source_point, correspondence.target_point, direction, weight);
      plane_count_ += weight > 0.0 ? 1 : 0;
    } else {
      if (chunk.count + 2 > kChunkColumns) flush();
      const Eigen::Vector3d e1 = direction.unitOrthogonal();
      chunk.push(correspondence.source_point, correspondence.target_point, e1, weight);
      chunk.push(correspondence.source_point, correspondence.target_point, direction.cross(e1),
                 weight);
      addMetricError(correspondence.source_point - source_centre_,
                     correspondence.target_point - target_centre_,
                     rounding::kLineBasisError * weight);
      line_count_ += weight > 0.0 ? 1 : 0;
    }
    if (chunk.count == kChunkColumns) flush();
  }
  if (chunk.count > 0) flush();
}

}  // namespace certreg
