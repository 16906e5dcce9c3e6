#include "certreg/quadratic_form.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "accumulation_kernels.hpp"
#include "form_internals.hpp"
#include "rounding.hpp"

namespace certreg {

Vector10d homogeneousRotation(const Eigen::Matrix3d& R) {
  Vector10d r;
  r.head<9>() = Eigen::Map<const Eigen::Matrix<double, 9, 1>>(R.data());
  r(9) = 1.0;
  return r;
}

double QuadraticForm::cost(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) const {
  Eigen::Matrix<double, 13, 1> tau;
  tau.head<9>() = Eigen::Map<const Eigen::Matrix<double, 9, 1>>(R.data());
  tau.segment<3>(9) = t + R * source_centre - target_centre;
  tau(12) = 1.0;
  return tau.dot(M * tau);
}

QuadraticFormAccumulator::QuadraticFormAccumulator(const Eigen::Vector3d& source_centre,
                                                   const Eigen::Vector3d& target_centre)
    : source_centre_(source_centre), target_centre_(target_centre) {}

namespace {

// The upper triangle of w x~ x~^T, x~ = [x; 1], in the order kUpper4 indexes it.
Vector10d upperProducts(const Eigen::Vector3d& x, double weight) {
  const Eigen::Vector3d wx = weight * x;
  Vector10d p;
  p << wx(0) * x(0), wx(0) * x(1), wx(0) * x(2), wx(0), wx(1) * x(1), wx(1) * x(2), wx(1),
      wx(2) * x(2), wx(2), weight;
  return p;
}

constexpr int kUpper4[4][4] = {{0, 1, 2, 3}, {1, 4, 5, 6}, {2, 5, 7, 8}, {3, 6, 8, 9}};
constexpr int kUpper3[3][3] = {{0, 1, 2}, {1, 3, 4}, {2, 4, 5}};  // of c c^T
constexpr int kIdentityUpper3[6] = {1, 0, 0, 1, 0, 1};            // I3 in that order

}  // namespace

void QuadraticFormAccumulator::addRankOne(const Eigen::Vector3d& x, const Eigen::Vector3d& y,
                                          const Eigen::Vector3d& c, double weight) {
  Eigen::Matrix<double, 6, 1> cc;
  cc << c(0) * c(0), c(0) * c(1), c(0) * c(2), c(1) * c(1), c(1) * c(2), c(2) * c(2);
  const double distance = c.dot(y);
  const double w_distance = weight * distance;
  Eigen::Vector4d offset;
  offset << w_distance * x, w_distance;
  block_.rank_one_moments.noalias() += upperProducts(x, weight) * cc.transpose();
  block_.offsets.noalias() += offset * c.transpose();
  block_.offset_square += w_distance * distance;
  const double magnitude = (c.cwiseAbs().cwiseProduct(y.cwiseAbs())).sum();
  block_.target_magnitude += weight * magnitude * magnitude;
  endTerm();
}

void QuadraticFormAccumulator::addMetricError(const Eigen::Vector3d& x, const Eigen::Vector3d& y,
                                              double rho_weight) {
  const double y_norm_1 = y.lpNorm<1>();
  block_.metric_error.head<3>() += rho_weight * x.cwiseAbs2();
  block_.metric_error(3) += rho_weight;
  block_.metric_error(4) += rho_weight * y_norm_1 * y_norm_1;
}

void QuadraticFormAccumulator::addToTotal(const Sums<double>& sums) {
  using accumulation_kernels::twoSum;
  twoSum(sums.rank_one_moments, total_.rank_one_moments, total_error_.rank_one_moments);
  twoSum(sums.point_moments, total_.point_moments, total_error_.point_moments);
  twoSum(sums.offsets, total_.offsets, total_error_.offsets);
  twoSum(sums.offset_square, total_.offset_square, total_error_.offset_square);
  twoSum(sums.target_magnitude, total_.target_magnitude, total_error_.target_magnitude);
  twoSum(sums.metric_error, total_.metric_error, total_error_.metric_error);
  ++additions_;
}

void QuadraticFormAccumulator::addBlockToTotal() {
  longest_block_ = std::max(longest_block_, block_terms_);
  addToTotal(block_);
  block_ = Sums<double>();
  block_terms_ = 0;
}

void QuadraticFormAccumulator::addPointToPoint(const Eigen::Vector3d& x, const Eigen::Vector3d& y,
                                               double weight) {
  const Eigen::Vector3d xc = x - source_centre_;
  const Eigen::Vector3d yc = y - target_centre_;
  Eigen::Vector4d wx;
  wx << weight * xc, weight;
  block_.point_moments += upperProducts(xc, weight);
  block_.offsets.noalias() += wx * yc.transpose();
  const double w_square = weight * yc.squaredNorm();
  block_.offset_square += w_square;
  block_.target_magnitude += w_square;  // the three axes' (sum_b |c_b y_b|)^2 = y_a^2
  endTerm();
  point_count_ += weight > 0.0 ? 1 : 0;
}

void QuadraticFormAccumulator::addPointToLine(const Eigen::Vector3d& x, const Eigen::Vector3d& y,
                                              const Eigen::Vector3d& unit_direction,
                                              double weight) {
  // I - d d^T = e1 e1^T + e2 e2^T for an orthonormal basis {e1, e2} of the plane normal to d.
  const Eigen::Vector3d e1 = unit_direction.unitOrthogonal();
  const Eigen::Vector3d e2 = unit_direction.cross(e1);
  const Eigen::Vector3d xc = x - source_centre_;
  const Eigen::Vector3d yc = y - target_centre_;
  addRankOne(xc, yc, e1, weight);
  addRankOne(xc, yc, e2, weight);
  addMetricError(xc, yc, rounding::kLineBasisError * weight);
  line_count_ += weight > 0.0 ? 1 : 0;
}

void QuadraticFormAccumulator::addPointToPlane(const Eigen::Vector3d& x, const Eigen::Vector3d& y,
                                               const Eigen::Vector3d& normal, double weight) {
  addRankOne(x - source_centre_, y - target_centre_, normal, weight);
  plane_count_ += weight > 0.0 ? 1 : 0;
}

namespace {

// Columns ahead to prefetch in batches: enough to hide the memory latency of three streams.
constexpr Eigen::Index kPrefetchDistance = 64;

// A 3 x count array by its data pointer and outer stride, for both batches (reading columns
// through the Ref measured about 20% slower in cache).
accumulation_kernels::Columns3 columnsOf(const Eigen::Ref<const Eigen::Matrix3Xd>& points) {
  return {points.data(), points.outerStride()};
}

Eigen::Map<const Eigen::Vector3d> column(accumulation_kernels::Columns3 columns, Eigen::Index i) {
  return Eigen::Map<const Eigen::Vector3d>(columns.address(i));
}

void checkPlaneCounts(const Eigen::Ref<const Eigen::Matrix3Xd>& x,
                      const Eigen::Ref<const Eigen::Matrix3Xd>& y,
                      const Eigen::Ref<const Eigen::Matrix3Xd>& normals) {
  if (y.cols() != x.cols() || normals.cols() != x.cols()) {
    throw std::invalid_argument("addPointToPlanes: x, y and normals differ in count");
  }
}

// The portable batch: addPointToPlane term by term, prefetching.
template <typename WeightOf>
void addPlanes(QuadraticFormAccumulator& accumulator, const Eigen::Ref<const Eigen::Matrix3Xd>& x,
               const Eigen::Ref<const Eigen::Matrix3Xd>& y,
               const Eigen::Ref<const Eigen::Matrix3Xd>& normals, WeightOf weight_of) {
  const accumulation_kernels::Columns3 xs = columnsOf(x), ys = columnsOf(y),
                                       ns = columnsOf(normals);
  const Eigen::Index count = x.cols();
  for (Eigen::Index i = 0; i < count; ++i) {
#if defined(__GNUC__)
    if (i + kPrefetchDistance < count) {
      __builtin_prefetch(xs.address(i + kPrefetchDistance));
      __builtin_prefetch(ys.address(i + kPrefetchDistance));
      __builtin_prefetch(ns.address(i + kPrefetchDistance));
    }
#endif
    accumulator.addPointToPlane(column(xs, i), column(ys, i), column(ns, i), weight_of(i));
  }
}

}  // namespace

bool QuadraticFormAccumulator::addRankOnesSimd(const Eigen::Ref<const Eigen::Matrix3Xd>& x,
                                               const Eigen::Ref<const Eigen::Matrix3Xd>& y,
                                               const Eigen::Ref<const Eigen::Matrix3Xd>& c,
                                               const double* weights) {
#if CERTREG_HAVE_AVX2_KERNELS
  if (!sdp_kernels::haveAvx2()) return false;
  accumulation_kernels::PlaneSums sums;
  const auto kernel = accumulation_kernels::haveAvx512() ? accumulation_kernels::addPlanesAvx512
                                                         : accumulation_kernels::addPlanesAvx2;
  kernel(columnsOf(x), columnsOf(y), columnsOf(c), weights, x.cols(), source_centre_.data(),
         target_centre_.data(), sums);
  using Moments = Eigen::Matrix<double, 10, 6>;
  using Offsets = Eigen::Matrix<double, 4, 3>;
  Sums<double> batch;
  batch.rank_one_moments = Eigen::Map<const Moments>(sums.moments);
  batch.offsets = Eigen::Map<const Offsets>(sums.offsets);
  batch.offset_square = sums.offset_square;
  batch.target_magnitude = sums.target_magnitude;
  addToTotal(batch);
  total_error_.rank_one_moments += Eigen::Map<const Moments>(sums.moments_error);
  total_error_.offsets += Eigen::Map<const Offsets>(sums.offsets_error);
  total_error_.offset_square += sums.offset_square_error;
  total_error_.target_magnitude += sums.target_magnitude_error;
  additions_ += (x.cols() + accumulation_kernels::kBlock - 1) / accumulation_kernels::kBlock;
  longest_block_ =
      std::max(longest_block_,
               static_cast<int>(std::min<Eigen::Index>(x.cols(), accumulation_kernels::kBlock)));
  return true;
#else
  static_cast<void>(x);
  static_cast<void>(y);
  static_cast<void>(c);
  static_cast<void>(weights);
  return false;
#endif
}

void QuadraticFormAccumulator::addPointToPlanes(const Eigen::Ref<const Eigen::Matrix3Xd>& x,
                                                const Eigen::Ref<const Eigen::Matrix3Xd>& y,
                                                const Eigen::Ref<const Eigen::Matrix3Xd>& normals) {
  checkPlaneCounts(x, y, normals);
  if (addRankOnesSimd(x, y, normals, nullptr)) {
    plane_count_ += static_cast<int>(x.cols());
    return;
  }
  addPlanes(*this, x, y, normals, [](Eigen::Index) { return 1.0; });
}

void QuadraticFormAccumulator::addPointToPlanes(const Eigen::Ref<const Eigen::Matrix3Xd>& x,
                                                const Eigen::Ref<const Eigen::Matrix3Xd>& y,
                                                const Eigen::Ref<const Eigen::Matrix3Xd>& normals,
                                                const Eigen::Ref<const Eigen::VectorXd>& weights) {
  checkPlaneCounts(x, y, normals);
  if (weights.size() != x.cols()) {
    throw std::invalid_argument("addPointToPlanes: weights and points differ in count");
  }
  if (addRankOnesSimd(x, y, normals, weights.data())) {
    plane_count_ += static_cast<int>((weights.array() > 0.0).count());
    return;
  }
  addPlanes(*this, x, y, normals, [&weights](Eigen::Index i) { return weights(i); });
}

void QuadraticFormAccumulator::addWithInformation(const Eigen::Vector3d& x,
                                                  const Eigen::Vector3d& y,
                                                  const Eigen::Matrix3d& information,
                                                  double weight) {
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(information);
  const double largest = eigen.eigenvalues()(2);
  const Eigen::Vector3d xc = x - source_centre_;
  const Eigen::Vector3d yc = y - target_centre_;
  // The metric the rank-one terms sum, against the given one in long double: its largest entry,
  // with that evaluation's rounding, bounds the eigendecomposition's error (docs/certificate.md).
  Eigen::Matrix<long double, 3, 3> residual = information.cast<long double>();
  long double magnitude = information.cwiseAbs().maxCoeff();
  for (int k = 0; k < 3; ++k) {
    const double lambda = eigen.eigenvalues()(k);
    if (!(lambda > 0.0)) continue;
    const Eigen::Vector3d v = eigen.eigenvectors().col(k);
    addRankOne(xc, yc, v, weight * lambda);
    residual -= static_cast<long double>(lambda) *
                (v.cast<long double>() * v.cast<long double>().transpose());
    magnitude += lambda;
    information_rank_ += (weight > 0.0 && lambda > kInformationTolerance * largest) ? 1 : 0;
  }
  const long double rho =
      residual.cwiseAbs().maxCoeff() + rounding::gamma<long double>(8) * magnitude;
  addMetricError(xc, yc, static_cast<double>(rounding::roundedUp(rho)) * weight);
}

void QuadraticFormAccumulator::add(const Correspondence& c) {
  if (c.information) {
    addWithInformation(c.source_point, c.target_point, *c.information, c.weight);
    return;
  }
  switch (c.type) {
    case PrimitiveType::kPoint:
      addPointToPoint(c.source_point, c.target_point, c.weight);
      break;
    case PrimitiveType::kLine:
      addPointToLine(c.source_point, c.target_point, c.target_direction.normalized(), c.weight);
      break;
    case PrimitiveType::kPlane:
      addPointToPlane(c.source_point, c.target_point, c.target_direction.normalized(), c.weight);
      break;
  }
}

namespace {

// The worst-case bound on the form's rounding (docs/certificate.md, step 1), from the computed
// diagonal of M (the magnitudes h_j^2 of its rank-one terms, for j < 12), the sums of the
// corner's and of the metrics' magnitudes, and the number of additions to the total.
FormErrorBound formErrorBound(const Matrix13d& M, long double target_magnitude,
                              const Eigen::Matrix<long double, 5, 1>& metric_error,
                              std::int64_t additions, int longest_block) {
  using rounding::gamma;
  using rounding::roundedUp;
  using rounding::unitRoundoff;
  const long double u = unitRoundoff<double>();
  const long double blocks = static_cast<long double>(additions) + 4.0L;
  // Each term's roundings and a block's sum of n terms in any order (Higham eq. 4.4,
  // gamma_(n-1)), the two-sum's error terms summed in double, the parts added in long double,
  // and the final rounding to double.
  const long double relative =
      gamma<double>(std::max(longest_block - 1, 0) + rounding::kTermRoundings) +
      2.0L * blocks * blocks * u * u + 8.0L * unitRoundoff<long double>() + 2.0L * u;
  // The computed sums of non-negative terms are at least (1 - relative) times the exact ones.
  const long double exact_per_computed = 1.0L / (1.0L - relative);
  FormErrorBound bound;
  bound.relative = static_cast<double>(roundedUp(relative));
  for (int j = 0; j < 13; ++j) {
    const long double magnitude = j < 12 ? static_cast<long double>(M(j, j)) : target_magnitude;
    const long double metric = metric_error(j < 12 ? j / 3 : 4);
    bound.h(j) =
        static_cast<double>(roundedUp(std::sqrt(std::max(magnitude, 0.0L) * exact_per_computed)));
    bound.b(j) =
        static_cast<double>(roundedUp(std::sqrt(std::max(metric, 0.0L) * exact_per_computed)));
  }
  return bound;
}

}  // namespace

QuadraticForm QuadraticFormAccumulator::form() const {
  // The three parts of every sum added in long double, rounded to double once.
  Sums<long double> sums;
  for (const Sums<double>* part : {&total_, &total_error_, &block_}) {
    sums.rank_one_moments += part->rank_one_moments.cast<long double>();
    sums.point_moments += part->point_moments.cast<long double>();
    sums.offsets += part->offsets.cast<long double>();
    sums.offset_square += part->offset_square;
    sums.target_magnitude += part->target_magnitude;
    sums.metric_error += part->metric_error.cast<long double>();
  }
  // Entry 3 i + a of tau~ (i < 4, a < 3) multiplies x~_i in component a of R x + t - y.
  QuadraticForm result;
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) {
      const int x_pair = kUpper4[i][j];
      for (int a = 0; a < 3; ++a) {
        for (int b = 0; b < 3; ++b) {
          const int c_pair = kUpper3[a][b];
          result.M(3 * i + a, 3 * j + b) =
              static_cast<double>(sums.rank_one_moments(x_pair, c_pair) +
                                  kIdentityUpper3[c_pair] * sums.point_moments(x_pair));
        }
      }
    }
    for (int a = 0; a < 3; ++a) {
      result.M(3 * i + a, 12) = -static_cast<double>(sums.offsets(i, a));
      result.M(12, 3 * i + a) = result.M(3 * i + a, 12);
    }
  }
  result.M(12, 12) = static_cast<double>(sums.offset_square);
  result.source_centre = source_centre_;
  result.target_centre = target_centre_;
  result.effective_count = 3 * point_count_ + 2 * line_count_ + plane_count_ + information_rank_;
  result.point_count = point_count_;
  result.line_count = line_count_;
  result.plane_count = plane_count_;
  result.information_rank = information_rank_;
  result.error = formErrorBound(result.M, sums.target_magnitude, sums.metric_error, additions_,
                                std::max(longest_block_, block_terms_));
  return result;
}

void centroids(const std::vector<Correspondence>& correspondences, Eigen::Vector3d& source_centroid,
               Eigen::Vector3d& target_centroid) {
  CentroidSum sum(correspondences.size());
  for (const Correspondence& c : correspondences) sum.add(c);
  source_centroid = sum.source;
  target_centroid = sum.target;
}

QuadraticForm buildQuadraticForm(const std::vector<Correspondence>& correspondences) {
  Eigen::Vector3d source_centroid;
  Eigen::Vector3d target_centroid;
  centroids(correspondences, source_centroid, target_centroid);
  QuadraticFormAccumulator accumulator(source_centroid, target_centroid);
  accumulator.add(correspondences);
  return accumulator.form();
}

}  // namespace certreg
