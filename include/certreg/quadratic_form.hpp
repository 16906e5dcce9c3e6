#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "certreg/correspondence.hpp"

namespace certreg {

using Matrix13d = Eigen::Matrix<double, 13, 13>;
using Matrix10d = Eigen::Matrix<double, 10, 10>;
using Vector10d = Eigen::Matrix<double, 10, 1>;

/// A worst-case bound on the rounding of a computed form: the exact form of the correspondences
/// (their data, exactly centred, in real arithmetic) differs from the computed M entry by entry by
/// at most |M_exact - M|_jk <= relative * h_j h_k + b_j b_k (docs/certificate.md, step 1). All
/// zero for a form taken as exact.
struct FormErrorBound {
  /// Square roots of the magnitude sums: h_j^2 bounds sum_r w_r v_rj^2 over the form's rank-one
  /// terms w_r v_r v_r^T (M_jj for j < 12; for the corner, sum w (sum_b |c_b y_b|)^2).
  Eigen::Matrix<double, 13, 1> h = Eigen::Matrix<double, 13, 1>::Zero();
  /// Square roots of the sums of the metric's own error (line bases, eigendecompositions of
  /// information matrices) times the terms' magnitudes.
  Eigen::Matrix<double, 13, 1> b = Eigen::Matrix<double, 13, 1>::Zero();
  double relative = 0.0;  ///< products' and sums' rounding, relative to h_j h_k

  /// The bound on entry (j, k).
  double entry(int j, int k) const { return relative * h(j) * h(k) + b(j) * b(k); }
};

/// The compressed cost of eq. 9, f(R, t) = tau~^T M tau~ with tau~ = [vec(R); t'; 1], built from
/// data centred on a source and a target centre (notes sec. 3): x' = x - source_centre,
/// y' = y - target_centre, and t' = t + R source_centre - target_centre. Any centres within the
/// data's extent condition M well: buildQuadraticForm uses the centroids.
struct QuadraticForm {
  Matrix13d M = Matrix13d::Zero();  ///< symmetric PSD
  Eigen::Vector3d source_centre = Eigen::Vector3d::Zero();
  Eigen::Vector3d target_centre = Eigen::Vector3d::Zero();
  int effective_count = 0;  ///< m_hat, eq. 18
  /// m_hat by kind: 3 a point, 2 a line, 1 a plane, and the ranks of information matrices
  /// (correspondences of positive weight only).
  int point_count = 0;
  int line_count = 0;
  int plane_count = 0;
  int information_rank = 0;
  FormErrorBound error;  ///< how far M may be from the exact form of the data

  /// Cost of a pose (caller's frames), evaluated through M.
  double cost(const Eigen::Matrix3d& R_target_source, const Eigen::Vector3d& t_target_source) const;
};

/// Accumulates M term by term through moments that the terms share, instead of N^T C N (13x13).
/// With x~ = [x; 1], a rank-1 term c c^T (a plane, half a line, one eigenpair of an information
/// matrix) contributes w (x~ x~^T) kron (c c^T) to the [vec(R); t] block: 10 distinct products of
/// x~ times 6 of c, a 10x6 outer product. A point term contributes w (x~ x~^T) kron I3, the same
/// 10 products of x~ alone. Every term adds -w x~ kron (C y) to the last column and w y^T C y to
/// the corner (eq. 9). Inputs must be valid (validateCorrespondence) and are centred on the given
/// centres.
class QuadraticFormAccumulator {
 public:
  QuadraticFormAccumulator(const Eigen::Vector3d& source_centre,
                           const Eigen::Vector3d& target_centre);

  void addPointToPoint(const Eigen::Vector3d& x, const Eigen::Vector3d& y, double weight = 1.0);
  /// `unit_direction` must have unit norm.
  void addPointToLine(const Eigen::Vector3d& x, const Eigen::Vector3d& y,
                      const Eigen::Vector3d& unit_direction, double weight = 1.0);
  /// The term weight (n^T (R x + t - y))^2: with a unit normal, weight times the squared
  /// distance to the plane. For a normal n of any length, weight / |n|^2 gives the distance
  /// without a square root.
  void addPointToPlane(const Eigen::Vector3d& x, const Eigen::Vector3d& y,
                       const Eigen::Vector3d& normal, double weight = 1.0);
  /// addPointToPlane for every column of x, y and normals (3 x count each), with weight 1 or
  /// the entries of `weights`: the same sums to rounding, faster (where the CPU has AVX-512,
  /// summed in registers two columns at a time; else with AVX2 and FMA, a block of columns at a
  /// time; the columns ahead are prefetched).
  /// Throws std::invalid_argument on mismatched sizes.
  void addPointToPlanes(const Eigen::Ref<const Eigen::Matrix3Xd>& x,
                        const Eigen::Ref<const Eigen::Matrix3Xd>& y,
                        const Eigen::Ref<const Eigen::Matrix3Xd>& normals);
  void addPointToPlanes(const Eigen::Ref<const Eigen::Matrix3Xd>& x,
                        const Eigen::Ref<const Eigen::Matrix3Xd>& y,
                        const Eigen::Ref<const Eigen::Matrix3Xd>& normals,
                        const Eigen::Ref<const Eigen::VectorXd>& weights);
  void addWithInformation(const Eigen::Vector3d& x, const Eigen::Vector3d& y,
                          const Eigen::Matrix3d& information, double weight = 1.0);
  void add(const Correspondence& correspondence);
  /// add() for each correspondence: the same sums to rounding, faster where the CPU has AVX2
  /// and FMA (the point-to-plane terms and each line's two rank-one terms are gathered into
  /// batches for addPointToPlanes' kernel). Precondition: every correspondence is valid
  /// (validateCorrespondence).
  void add(const std::vector<Correspondence>& correspondences);

  /// The form accumulated so far, with its error bound (the accumulator may keep accumulating
  /// afterwards).
  QuadraticForm form() const;

  /// Terms a block. The block's sums are added to the total by Knuth's two-sum, their roundings
  /// kept apart, so that the sums' rounding grows with the block's length, not with the number
  /// of terms (the error bound's gamma_(kBlockTerms + ...), FormErrorBound).
  static constexpr int kBlockTerms = 128;

 private:
  /// A term w c c^T with centred x and y.
  void addRankOne(const Eigen::Vector3d& x, const Eigen::Vector3d& y, const Eigen::Vector3d& c,
                  double weight);
  /// The rank-one terms w_i c_i c_i^T of the columns (x, y uncentred; w_i = 1 when weights is
  /// null) by the AVX-512 kernel or else the AVX2 one, added to the total without counting them
  /// as any primitive; false (nothing added) when the CPU lacks AVX2 or FMA.
  bool addRankOnesSimd(const Eigen::Ref<const Eigen::Matrix3Xd>& x,
                       const Eigen::Ref<const Eigen::Matrix3Xd>& y,
                       const Eigen::Ref<const Eigen::Matrix3Xd>& c, const double* weights);

  /// Sums over the terms, indexed by the upper triangles of x~ x~^T (10) and of c c^T (6), and
  /// the magnitudes that bound their rounding (FormErrorBound).
  template <typename Scalar>
  struct Sums {
    Eigen::Matrix<Scalar, 10, 6> rank_one_moments = Eigen::Matrix<Scalar, 10, 6>::Zero();
    Eigen::Matrix<Scalar, 10, 1> point_moments = Eigen::Matrix<Scalar, 10, 1>::Zero();  // w x~ x~^T
    Eigen::Matrix<Scalar, 4, 3> offsets = Eigen::Matrix<Scalar, 4, 3>::Zero();  // w x~ (C y)^T
    Scalar offset_square = Scalar(0);                                           // w y^T C y
    Scalar target_magnitude = Scalar(0);  // w (sum_b |c_b y_b|)^2 over the rank-one terms
    /// rho w (x0^2, x1^2, x2^2, 1, |y|_1^2) over the terms whose metric has an error rho.
    Eigen::Matrix<Scalar, 5, 1> metric_error = Eigen::Matrix<Scalar, 5, 1>::Zero();
  };
  /// Adds rho w (x~ squared, |y|_1^2) for a term whose metric is off by at most rho an entry.
  void addMetricError(const Eigen::Vector3d& x, const Eigen::Vector3d& y, double rho_weight);
  /// Counts a term of the block, and adds the block to the total when it is full.
  void endTerm() {
    if (++block_terms_ == kBlockTerms) addBlockToTotal();
  }
  void addBlockToTotal();
  /// Adds `sums` to total_ by two-sum, the roundings to total_error_.
  void addToTotal(const Sums<double>& sums);

  Eigen::Vector3d source_centre_;
  Eigen::Vector3d target_centre_;
  Sums<double> block_;        ///< of the latest block_terms_ terms
  Sums<double> total_;        ///< of the blocks before, and of the batches
  Sums<double> total_error_;  ///< the roundings of total_'s additions
  int block_terms_ = 0;
  int longest_block_ = 0;  ///< the most terms any block summed in double, for the error bound
  int point_count_ = 0;
  int line_count_ = 0;
  int plane_count_ = 0;
  int information_rank_ = 0;
  std::int64_t additions_ = 0;  ///< of blocks and batch blocks to the total, for the error bound
};

/// Builds M from valid correspondences, centred on their centroids.
QuadraticForm buildQuadraticForm(const std::vector<Correspondence>& correspondences);

/// The translation marginalised out (Lemma 1, eq. 10): f(R) = r~^T Q r~ with r~ = [vec(R); 1].
struct MarginalForm {
  Matrix10d Q = Matrix10d::Zero();
  Eigen::Matrix3d M_tt = Eigen::Matrix3d::Zero();
  Eigen::Vector3d M_tt_eigenvalues = Eigen::Vector3d::Zero();  ///< ascending
  /// M_tt's inverse on the eigenvalues above tolerance * lambda_max(M_tt), zero on the others:
  /// the minimum-norm solve where the translation is not observable.
  Eigen::Matrix3d M_tt_pseudo_inverse = Eigen::Matrix3d::Zero();
  Eigen::Matrix<double, 3, 10> M_tr = Eigen::Matrix<double, 3, 10>::Zero();
  /// X = M_tt^-1 M_tr, so that the centred optimal translation is -X r~ (eq. 10).
  Eigen::Matrix<double, 3, 10> X = Eigen::Matrix<double, 3, 10>::Zero();
  bool translation_observable = false;  ///< M_tt well conditioned; Q and X are valid only then
};

/// Schur complement of M_tt in M. The translation is observable when
/// lambda_min(M_tt) > tolerance * lambda_max(M_tt).
MarginalForm marginalizeTranslation(const QuadraticForm& form, double tolerance);

/// t*(R) of eq. 10 in the caller's frames (the centring folded back in). Where the translation
/// is not observable, the centred translation is the minimum-norm one (zero along the
/// directions M_tt does not see: the centroids matched there).
Eigen::Vector3d optimalTranslation(const QuadraticForm& form, const MarginalForm& marginal,
                                   const Eigen::Matrix3d& R_target_source);

}  // namespace certreg
