#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>

#include "accumulation_kernels.hpp"
#include "certreg/quadratic_form.hpp"
#include "certreg/tools/synthetic.hpp"
#include "form_internals.hpp"
#include "oracle.hpp"
#include "test_utils.hpp"

namespace certreg {
namespace {

using test::formInLongDouble;

std::vector<Correspondence> mixedProblem(std::mt19937_64& rng, double shift) {
  SyntheticSettings settings;
  settings.mix = {4, 3, 5};
  settings.sigma = 0.5;
  std::vector<Correspondence> correspondences = generateProblem(settings, rng).correspondences;
  std::uniform_real_distribution<double> weight(0.1, 5.0);
  const Eigen::Matrix3d G = randomRotation(rng) * Eigen::Vector3d(1.0, 0.5, 0.1).asDiagonal();
  correspondences.push_back(Correspondence::withInformation(
      Eigen::Vector3d(1.0, -2.0, 0.5), Eigen::Vector3d(0.3, 0.2, -1.0), G * G.transpose(), 2.0));
  for (Correspondence& c : correspondences) {
    c.weight *= weight(rng);
    c.source_point.array() += shift;
    c.target_point.array() -= shift;
    if (c.type != PrimitiveType::kPoint) c.target_direction *= 3.0;  // non-unit on purpose
  }
  return correspondences;
}

TEST(QuadraticForm, ReproducesSummedSquaredDistances) {
  std::mt19937_64 rng(1);
  for (int trial = 0; trial < 20; ++trial) {
    const std::vector<Correspondence> correspondences = mixedProblem(rng, 0.0);
    const QuadraticForm form = buildQuadraticForm(correspondences);
    for (int pose = 0; pose < 5; ++pose) {
      const Eigen::Matrix3d R = randomRotation(rng);
      const Eigen::Vector3d t = 10.0 * Eigen::Vector3d::Random();
      const double direct = oracle::directCost(correspondences, R, t);
      EXPECT_NEAR(form.cost(R, t), direct, 1e-11 * direct);
    }
  }
}

// The largest |M_jk - exact M_jk| / sqrt(M_jj M_kk), in units of the double epsilon.
double worstEntryError(const Matrix13d& M, const Eigen::Matrix<long double, 13, 13>& exact) {
  long double worst = 0.0L;
  for (int j = 0; j < 13; ++j) {
    for (int k = 0; k < 13; ++k) {
      worst = std::max(worst, std::abs(static_cast<long double>(M(j, k)) - exact(j, k)) /
                                  std::sqrt(exact(j, j) * exact(k, k)));
    }
  }
  return static_cast<double>(worst) / std::numeric_limits<double>::epsilon();
}

// Summed in double term by term, the entries' rounding grew about as the square root of the
// count (64 eps over these 10^5 terms); summed in blocks added by two-sum, it stays within a few
// eps, for the term-by-term and the batch path.
TEST(QuadraticForm, RoundingOfTheSumsDoesNotGrowWithTheCount) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> coordinate(-10.0, 10.0);
  const Eigen::Index count = 100000;
  Eigen::Matrix3Xd x(3, count), y(3, count), normals(3, count);
  std::vector<Correspondence> mixed, planes;
  for (Eigen::Index i = 0; i < count; ++i) {
    x.col(i) = Eigen::Vector3d(coordinate(rng), coordinate(rng), coordinate(rng));
    normals.col(i) = Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized();
    y.col(i) = x.col(i) + 0.01 * Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
    planes.push_back(Correspondence::pointToPlane(x.col(i), y.col(i), normals.col(i)));
    switch (i % 3) {
      case 0:
        mixed.push_back(Correspondence::pointToPoint(x.col(i), y.col(i), 2.0));
        break;
      case 1:
        mixed.push_back(Correspondence::pointToLine(x.col(i), y.col(i), normals.col(i), 0.5));
        break;
      default:
        mixed.push_back(planes.back());
    }
  }
  const QuadraticForm by_term = buildQuadraticForm(mixed);
  EXPECT_LE(worstEntryError(by_term.M, formInLongDouble(mixed, by_term)), 4.0);
  const QuadraticForm planes_by_term = buildQuadraticForm(planes);
  QuadraticFormAccumulator batch(planes_by_term.source_centre, planes_by_term.target_centre);
  batch.addPointToPlanes(x, y, normals);
  const Eigen::Matrix<long double, 13, 13> exact = formInLongDouble(planes, planes_by_term);
  EXPECT_LE(worstEntryError(planes_by_term.M, exact), 4.0);
  EXPECT_LE(worstEntryError(batch.form().M, exact), 4.0);
}

TEST(QuadraticForm, IsSymmetricPositiveSemidefinite) {
  std::mt19937_64 rng(2);
  const QuadraticForm form = buildQuadraticForm(mixedProblem(rng, 0.0));
  EXPECT_LE((form.M - form.M.transpose()).cwiseAbs().maxCoeff(), 1e-12 * form.M.norm());
  const Eigen::SelfAdjointEigenSolver<Matrix13d> eigen(form.M);
  EXPECT_GE(eigen.eigenvalues()(0), -1e-12 * form.M.norm());
}

TEST(QuadraticForm, CountsEffectiveCorrespondences) {
  std::mt19937_64 rng(3);
  SyntheticSettings settings;
  settings.mix = {2, 3, 4};
  const QuadraticForm form = buildQuadraticForm(generateProblem(settings, rng).correspondences);
  EXPECT_EQ(form.effective_count, 3 * 2 + 2 * 3 + 4);
}

TEST(QuadraticForm, VectorOfCorrespondencesEqualsTheTermByTermSums) {
  // Enough lines and planes to fill several batch chunks, a line at a chunk's edge, zero weights
  // and information matrices among them.
  std::mt19937_64 rng(43);
  std::vector<Correspondence> correspondences;
  for (int i = 0; i < 60; ++i) {
    for (const Correspondence& c : mixedProblem(rng, 10.0 * i)) correspondences.push_back(c);
    if (i % 9 == 0) correspondences.back().weight = 0.0;
  }
  for (int i = 0; i < 257; ++i) {
    Correspondence plane = correspondences[9];
    plane.weight = i % 5 == 0 ? 0.0 : 0.25 * i;
    correspondences.push_back(plane);
  }
  correspondences.push_back(correspondences[5]);
  Eigen::Vector3d source_centre, target_centre;
  centroids(correspondences, source_centre, target_centre);
  QuadraticFormAccumulator batched(source_centre, target_centre);
  QuadraticFormAccumulator single(source_centre, target_centre);
  batched.add(correspondences);
  for (const Correspondence& c : correspondences) single.add(c);
  const QuadraticForm a = batched.form(), b = single.form();
  for (Eigen::Index j = 0; j < 13; ++j) {
    for (Eigen::Index i = 0; i < 13; ++i) {
      EXPECT_NEAR(a.M(i, j), b.M(i, j), 1e-13 * b.M.cwiseAbs().maxCoeff()) << i << ", " << j;
    }
  }
  EXPECT_EQ(a.point_count, b.point_count);
  EXPECT_EQ(a.line_count, b.line_count);
  EXPECT_EQ(a.plane_count, b.plane_count);
  EXPECT_EQ(a.information_rank, b.information_rank);
  EXPECT_EQ(a.effective_count, b.effective_count);
  EXPECT_GT(a.line_count, 100);
  // Both bounds cover the exact form's distance from either computed one.
  const Eigen::Matrix<long double, 13, 13> exact = formInLongDouble(correspondences, a);
  for (const QuadraticForm* form : {&a, &b}) {
    for (Eigen::Index j = 0; j < 13; ++j) {
      for (Eigen::Index i = 0; i < 13; ++i) {
        const long double bound = form->error.relative * form->error.h(i) * form->error.h(j) +
                                  form->error.b(i) * form->error.b(j);
        EXPECT_LE(std::abs(exact(i, j) - static_cast<long double>(form->M(i, j))), bound);
      }
    }
  }
}

TEST(QuadraticForm, BatchOfPlanesEqualsTheTermByTermSums) {
  std::mt19937_64 rng(31);
  std::normal_distribution<double> normal;
  const Eigen::Index count = 500;
  Eigen::Matrix3Xd x(3, count), y(3, count), normals(3, count);
  Eigen::VectorXd weights(count);
  for (Eigen::Index i = 0; i < count; ++i) {
    x.col(i) = Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
    y.col(i) = Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
    normals.col(i) = Eigen::Vector3d(normal(rng), normal(rng), normal(rng));  // any length
    weights(i) = i % 7 == 0 ? 0.0 : std::abs(normal(rng));
  }
  const Eigen::Vector3d source_centre(0.5, -1.0, 2.0), target_centre(-0.2, 0.3, 0.1);
  QuadraticFormAccumulator batch(source_centre, target_centre);
  QuadraticFormAccumulator weighted_batch(source_centre, target_centre);
  QuadraticFormAccumulator single(source_centre, target_centre);
  QuadraticFormAccumulator weighted_single(source_centre, target_centre);
  batch.addPointToPlanes(x, y, normals);
  weighted_batch.addPointToPlanes(x, y, normals, weights);
  for (Eigen::Index i = 0; i < count; ++i) {
    single.addPointToPlane(x.col(i), y.col(i), normals.col(i));
    weighted_single.addPointToPlane(x.col(i), y.col(i), normals.col(i), weights(i));
  }
  // The same sums to rounding (the AVX2 kernel sums in registers, in another order; the
  // portable batch is the term-by-term loop), entry by entry.
  auto expectSameSums = [](const QuadraticForm& a, const QuadraticForm& b) {
    for (Eigen::Index j = 0; j < 13; ++j) {
      for (Eigen::Index i = 0; i < 13; ++i) {
        EXPECT_NEAR(a.M(i, j), b.M(i, j), 1e-13 * b.M.cwiseAbs().maxCoeff()) << i << ", " << j;
      }
    }
  };
  expectSameSums(batch.form(), single.form());
  EXPECT_EQ(batch.form().effective_count, count);
  expectSameSums(weighted_batch.form(), weighted_single.form());
  EXPECT_EQ(weighted_batch.form().effective_count, weighted_single.form().effective_count);
  EXPECT_LT(weighted_batch.form().effective_count, count);
  // Columns of a larger array (an outer stride other than 3) give the batch's sums exactly, and
  // the last column is read without its neighbour past the end (a batch of one).
  Eigen::MatrixXd wide = Eigen::MatrixXd::Zero(5, count);
  wide.topRows<3>() = x;
  QuadraticFormAccumulator strided(source_centre, target_centre);
  strided.addPointToPlanes(wide.topRows<3>(), y, normals);
  EXPECT_EQ(strided.form().M, batch.form().M);
  QuadraticFormAccumulator one(source_centre, target_centre);
  QuadraticFormAccumulator one_single(source_centre, target_centre);
  one.addPointToPlanes(x.rightCols<1>(), y.rightCols<1>(), normals.rightCols<1>());
  one_single.addPointToPlane(x.col(count - 1), y.col(count - 1), normals.col(count - 1));
  expectSameSums(one.form(), one_single.form());
}

#if CERTREG_HAVE_AVX2_KERNELS
// The plane sums from their definition (accumulation_kernels::PlaneSums), term by term.
accumulation_kernels::PlaneSums definedPlaneSums(const Eigen::Matrix3Xd& x,
                                                 const Eigen::Matrix3Xd& y,
                                                 const Eigen::Matrix3Xd& normals,
                                                 const Eigen::VectorXd& weights,
                                                 const Eigen::Vector3d& source_centre,
                                                 const Eigen::Vector3d& target_centre) {
  accumulation_kernels::PlaneSums sums;
  for (Eigen::Index i = 0; i < x.cols(); ++i) {
    Eigen::Vector4d xt;
    xt << x.col(i) - source_centre, 1.0;
    const Eigen::Vector3d c = normals.col(i);
    const double distance = c.dot(y.col(i) - target_centre);
    double p[10], q[6];
    for (int a = 0, k = 0; a < 4; ++a) {
      for (int b = a; b < 4; ++b) p[k++] = xt(a) * xt(b);
    }
    for (int a = 0, k = 0; a < 3; ++a) {
      for (int b = a; b < 3; ++b) q[k++] = c(a) * c(b);
    }
    for (int k = 0; k < 6; ++k) {
      for (int j = 0; j < 10; ++j) sums.moments[10 * k + j] += weights(i) * p[j] * q[k];
    }
    for (int a = 0; a < 3; ++a) {
      for (int j = 0; j < 4; ++j) sums.offsets[4 * a + j] += weights(i) * distance * xt(j) * c(a);
    }
    sums.offset_square += weights(i) * distance * distance;
  }
  return sums;
}

// Every sum of a kernel's to 1e-13 of the largest of its kind in the definition's.
void expectSumsNear(const accumulation_kernels::PlaneSums& sums,
                    const accumulation_kernels::PlaneSums& expected, Eigen::Index count) {
  const Eigen::Map<const Eigen::VectorXd> moments(sums.moments, 60),
      expected_moments(expected.moments, 60), offsets(sums.offsets, 12),
      expected_offsets(expected.offsets, 12);
  EXPECT_LE((moments - expected_moments).cwiseAbs().maxCoeff(),
            1e-13 * expected_moments.cwiseAbs().maxCoeff())
      << count;
  EXPECT_LE((offsets - expected_offsets).cwiseAbs().maxCoeff(),
            1e-13 * expected_offsets.cwiseAbs().maxCoeff())
      << count;
  EXPECT_NEAR(sums.offset_square, expected.offset_square, 1e-13 * expected.offset_square) << count;
}

// Each SIMD kernel, on every count up to 9 and a long batch, contiguous and strided: the sums
// of the definition to rounding, relative to the largest of each group.
template <typename Kernel>
void expectKernelGivesTheDefinedSums(Kernel kernel) {
  std::mt19937_64 rng(47);
  std::normal_distribution<double> normal;
  const Eigen::Vector3d source_centre(0.5, -1.0, 2.0), target_centre(-0.2, 0.3, 0.1);
  for (Eigen::Index count : {1, 2, 3, 4, 5, 6, 7, 8, 9, 1001}) {
    Eigen::MatrixXd wide(5, count);
    wide.setRandom();
    const Eigen::Matrix3Xd x = wide.topRows<3>();
    Eigen::Matrix3Xd y(3, count), normals(3, count);
    Eigen::VectorXd weights(count);
    for (Eigen::Index i = 0; i < count; ++i) {
      y.col(i) = Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
      normals.col(i) = Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
      weights(i) = i % 5 == 0 ? 0.0 : std::abs(normal(rng));
    }
    const accumulation_kernels::PlaneSums expected =
        definedPlaneSums(x, y, normals, weights, source_centre, target_centre);
    const accumulation_kernels::Columns3 strided_x{wide.data(), 5}, ys{y.data(), 3},
        ns{normals.data(), 3};
    accumulation_kernels::PlaneSums sums;
    kernel(strided_x, ys, ns, weights.data(), count, source_centre.data(), target_centre.data(),
           sums);
    expectSumsNear(sums, expected, count);
    // Weight 1 where weights is null.
    const accumulation_kernels::PlaneSums unit_expected =
        definedPlaneSums(x, y, normals, Eigen::VectorXd::Ones(count), source_centre, target_centre);
    accumulation_kernels::PlaneSums unit;
    kernel(strided_x, ys, ns, nullptr, count, source_centre.data(), target_centre.data(), unit);
    expectSumsNear(unit, unit_expected, count);
  }
}

TEST(QuadraticForm, Avx2PlaneKernelGivesTheDefinedSums) {
  if (!sdp_kernels::haveAvx2()) GTEST_SKIP() << "this CPU lacks AVX2 or FMA";
  expectKernelGivesTheDefinedSums(accumulation_kernels::addPlanesAvx2);
}

TEST(QuadraticForm, Avx512PlaneKernelGivesTheDefinedSums) {
  if (!accumulation_kernels::haveAvx512()) GTEST_SKIP() << "this CPU lacks AVX-512 F and VL";
  expectKernelGivesTheDefinedSums(accumulation_kernels::addPlanesAvx512);
}
#endif

TEST(QuadraticForm, BatchOfPlanesRejectsMismatchedSizes) {
  QuadraticFormAccumulator accumulator(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  const Eigen::Matrix3Xd four = Eigen::Matrix3Xd::Ones(3, 4);
  const Eigen::Matrix3Xd five = Eigen::Matrix3Xd::Ones(3, 5);
  try {
    accumulator.addPointToPlanes(four, five, four);
    ADD_FAILURE() << "no exception";
  } catch (const std::invalid_argument& error) {
    EXPECT_STREQ(error.what(), "addPointToPlanes: x, y and normals differ in count");
  }
  try {
    accumulator.addPointToPlanes(four, four, four, Eigen::VectorXd::Ones(5));
    ADD_FAILURE() << "no exception";
  } catch (const std::invalid_argument& error) {
    EXPECT_STREQ(error.what(), "addPointToPlanes: weights and points differ in count");
  }
  EXPECT_EQ(accumulator.form().effective_count, 0);
}

TEST(Marginalization, OptimalTranslationMinimisesTheCost) {
  std::mt19937_64 rng(4);
  const std::vector<Correspondence> correspondences = mixedProblem(rng, 0.0);
  const QuadraticForm form = buildQuadraticForm(correspondences);
  const MarginalForm marginal = marginalizeTranslation(form, 1e-10);
  ASSERT_TRUE(marginal.translation_observable);
  for (int pose = 0; pose < 5; ++pose) {
    const Eigen::Matrix3d R = randomRotation(rng);
    const Eigen::Vector3d t = optimalTranslation(form, marginal, R);
    const Vector10d r = homogeneousRotation(R);
    const double direct = oracle::directCost(correspondences, R, t);
    EXPECT_NEAR(r.dot(marginal.Q * r), direct, 1e-10 * direct);  // eq. 11
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d dt = 1e-3 * Eigen::Vector3d::Unit(k);
      EXPECT_GT(oracle::directCost(correspondences, R, t + dt), direct);
      EXPECT_GT(oracle::directCost(correspondences, R, t - dt), direct);
    }
  }
}

TEST(Marginalization, CentringMakesQInvariantToAFarShift) {
  // The same problem 1e5 away from the origin: Q is exactly shift invariant, and the centred
  // accumulation keeps it so numerically.
  std::mt19937_64 rng_near(5);
  std::mt19937_64 rng_far(5);
  const MarginalForm near =
      marginalizeTranslation(buildQuadraticForm(mixedProblem(rng_near, 0.0)), 1e-10);
  const MarginalForm far =
      marginalizeTranslation(buildQuadraticForm(mixedProblem(rng_far, 1e5)), 1e-10);
  EXPECT_LE((near.Q - far.Q).norm(), 1e-9 * near.Q.norm());
}

TEST(Marginalization, ParallelPlanesLeaveTranslationUnobservable) {
  std::vector<Correspondence> correspondences;
  correspondences.reserve(10);
  for (int i = 0; i < 10; ++i) {
    correspondences.push_back(Correspondence::pointToPlane(
        Eigen::Vector3d::Random(), Eigen::Vector3d::Random(), Eigen::Vector3d::UnitZ()));
  }
  EXPECT_FALSE(
      marginalizeTranslation(buildQuadraticForm(correspondences), 1e-10).translation_observable);
}

}  // namespace
}  // namespace certreg
