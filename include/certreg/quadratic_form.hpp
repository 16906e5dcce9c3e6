#pragma once

#include <Eigen/Core>
#include <vector>

#include "certreg/correspondence.hpp"

namespace certreg {

using Matrix13d = Eigen::Matrix<double, 13, 13>;
using Matrix10d = Eigen::Matrix<double, 10, 10>;
using Vector10d = Eigen::Matrix<double, 10, 1>;

/// The compressed cost of eq. 9, f(R, t) = tau~^T M tau~ with tau~ = [vec(R); t'; 1], built from
/// data centred on the two centroids (notes sec. 3): x' = x - source_centroid,
/// y' = y - target_centroid, and t' = t + R source_centroid - target_centroid.
struct QuadraticForm {
  Matrix13d M = Matrix13d::Zero();  // symmetric PSD
  Eigen::Vector3d source_centroid = Eigen::Vector3d::Zero();
  Eigen::Vector3d target_centroid = Eigen::Vector3d::Zero();
  int effective_count = 0;  // m_hat, eq. 18

  /// Cost of a pose (caller's frames), evaluated through M.
  double cost(const Eigen::Matrix3d& R_target_source, const Eigen::Vector3d& t_target_source) const;
};

/// Accumulates M term by term, exploiting the rank of each term: a plane adds one rank-1 term, a
/// line two, an information matrix up to three, and points go through the Kronecker form
/// (x~ x~^T) kron I3. Rank-1 terms are batched into one symmetric rank-k update.
/// Inputs must be valid (validateCorrespondence) and are centred on the given centroids.
class QuadraticFormAccumulator {
 public:
  QuadraticFormAccumulator(const Eigen::Vector3d& source_centroid,
                           const Eigen::Vector3d& target_centroid);

  void addPointToPoint(const Eigen::Vector3d& x, const Eigen::Vector3d& y, double weight = 1.0);
  /// `unit_direction` must have unit norm.
  void addPointToLine(const Eigen::Vector3d& x, const Eigen::Vector3d& y,
                      const Eigen::Vector3d& unit_direction, double weight = 1.0);
  /// `unit_normal` must have unit norm.
  void addPointToPlane(const Eigen::Vector3d& x, const Eigen::Vector3d& y,
                       const Eigen::Vector3d& unit_normal, double weight = 1.0);
  void addWithInformation(const Eigen::Vector3d& x, const Eigen::Vector3d& y,
                          const Eigen::Matrix3d& information, double weight = 1.0);
  void add(const Correspondence& correspondence);

  /// The form accumulated so far (the accumulator may keep accumulating afterwards).
  QuadraticForm form();

 private:
  static constexpr int kBatch = 64;
  void addRankOne(const Eigen::Vector3d& x, const Eigen::Vector3d& y, const Eigen::Vector3d& c,
                  double sqrt_weight);
  void flush();

  Eigen::Vector3d source_centroid_;
  Eigen::Vector3d target_centroid_;
  Matrix13d rank_one_sum_ = Matrix13d::Zero();  // lower triangle used
  Eigen::Matrix<double, 13, kBatch> batch_;
  int batch_size_ = 0;
  // Point terms: sums of w x~ x~^T, w x~ y^T and w y^T y (centred).
  Eigen::Matrix4d point_xx_ = Eigen::Matrix4d::Zero();
  Eigen::Matrix<double, 4, 3> point_xy_ = Eigen::Matrix<double, 4, 3>::Zero();
  double point_yy_ = 0.0;
  int effective_count_ = 0;
};

/// Mean of the source points and of the target points (computed without overflow).
void centroids(const std::vector<Correspondence>& correspondences, Eigen::Vector3d& source_centroid,
               Eigen::Vector3d& target_centroid);

/// Builds M from valid correspondences, centred on their centroids.
QuadraticForm buildQuadraticForm(const std::vector<Correspondence>& correspondences);

/// The translation marginalised out (Lemma 1, eq. 10): f(R) = r~^T Q r~ with r~ = [vec(R); 1].
struct MarginalForm {
  Matrix10d Q = Matrix10d::Zero();
  Eigen::Matrix3d M_tt = Eigen::Matrix3d::Zero();
  Eigen::Matrix<double, 3, 10> M_tr = Eigen::Matrix<double, 3, 10>::Zero();
  bool translation_observable = false;  // M_tt well conditioned; Q is valid only then
  /// First-order allowance for rounding: M is accumulated in double and Q is its Schur
  /// complement, so r~^T Q r~ may differ from the exact marginal cost by about
  /// 4 eps (||M_rr|| + 2 ||M_tr|| ||X|| + ||M_tt|| ||X||^2) |r~|^2 with X = M_tt^-1 M_tr
  /// (Frobenius norms, |r~|^2 = 4 on rotations). A certificate subtracts it from its bound.
  double rounding = 0.0;
};

/// Schur complement of M_tt in M. The translation is observable when
/// lambda_min(M_tt) > tolerance * lambda_max(M_tt).
MarginalForm marginalizeTranslation(const QuadraticForm& form, double tolerance);

/// t*(R) of eq. 10 in the caller's frames (the centring folded back in).
Eigen::Vector3d optimalTranslation(const QuadraticForm& form, const MarginalForm& marginal,
                                   const Eigen::Matrix3d& R_target_source);

/// r~ = [vec(R); 1], vec column-major.
Vector10d homogeneousRotation(const Eigen::Matrix3d& R);

}  // namespace certreg
