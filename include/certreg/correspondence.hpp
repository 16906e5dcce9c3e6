#pragma once

#include <Eigen/Core>
#include <optional>

namespace certreg {

/// Kind of model primitive a measured point is matched to (paper eq. 4).
enum class PrimitiveType { kPoint, kLine, kPlane };

/// A measured point x (source frame) matched to a model primitive (target frame). The unknown
/// pose T_target_source = (R, t) maps x onto the primitive: the residual is R x + t - y, measured
/// with the metric C of the primitive (I for a point, I - d d^T for a line, n n^T for a plane),
/// scaled by the weight. An information matrix, when given, replaces C (supplementary sec. 1.4).
struct Correspondence {
  PrimitiveType type = PrimitiveType::kPoint;
  Eigen::Vector3d source_point = Eigen::Vector3d::Zero();  ///< x
  Eigen::Vector3d target_point = Eigen::Vector3d::Zero();  ///< y, any point of the primitive
  /// Line direction or plane normal (target frame); need not be unit, must not be zero.
  Eigen::Vector3d target_direction = Eigen::Vector3d::Zero();
  double weight = 1.0;                         ///< >= 0
  std::optional<Eigen::Matrix3d> information;  ///< symmetric PSD; replaces C when set

  static Correspondence pointToPoint(const Eigen::Vector3d& x, const Eigen::Vector3d& y,
                                     double weight = 1.0);
  static Correspondence pointToLine(const Eigen::Vector3d& x, const Eigen::Vector3d& y,
                                    const Eigen::Vector3d& direction, double weight = 1.0);
  static Correspondence pointToPlane(const Eigen::Vector3d& x, const Eigen::Vector3d& y,
                                     const Eigen::Vector3d& normal, double weight = 1.0);
  /// Point with an anisotropic metric: residual^T * information * residual.
  static Correspondence withInformation(const Eigen::Vector3d& x, const Eigen::Vector3d& y,
                                        const Eigen::Matrix3d& information, double weight = 1.0);
};

/// The metric C of a correspondence, weight included, direction normalised.
/// Precondition: the correspondence passed validation (validateCorrespondence).
Eigen::Matrix3d metricMatrix(const Correspondence& correspondence);

/// Squared distance of R x + t to the primitive, weight included; computed directly, without the
/// quadratic form (a reference for tests and tools).
double squaredDistance(const Correspondence& correspondence, const Eigen::Matrix3d& R_target_source,
                       const Eigen::Vector3d& t_target_source);

/// Effective number of independent point-to-plane constraints of a correspondence (eq. 18):
/// 3 for a point, 2 for a line, 1 for a plane, the rank of an information matrix, 0 at zero weight.
int effectiveCount(const Correspondence& correspondence);

/// Why a correspondence is unusable.
enum class CorrespondenceError {
  kNone,                        ///< usable
  kNonFinite,                   ///< "non-finite value"
  kNegativeWeight,              ///< "negative weight"
  kInformationNotSymmetric,     ///< "information matrix is not symmetric"
  kInformationNotSemidefinite,  ///< "information matrix is not positive semidefinite"
  kZeroLineDirection,           ///< "zero line direction"
  kZeroPlaneNormal,             ///< "zero plane normal"
};

/// The message of an error (quoted beside each value above); "" for kNone.
const char* toString(CorrespondenceError error);

/// Whether a correspondence is usable, and if not why. An information matrix is symmetric and
/// positive semidefinite within kInformationTolerance of its largest entry.
CorrespondenceError validateCorrespondence(const Correspondence& correspondence);

/// The relative tolerance of the information matrix's symmetry and semidefiniteness; an
/// eigenvalue above it (relative to the largest) counts toward the matrix's rank in m_hat.
constexpr double kInformationTolerance = 1e-12;

}  // namespace certreg
