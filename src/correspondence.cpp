#include "certreg/correspondence.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>

namespace certreg {

Correspondence Correspondence::pointToPoint(const Eigen::Vector3d& x, const Eigen::Vector3d& y,
                                            double weight) {
  Correspondence c;
  c.type = PrimitiveType::kPoint;
  c.source_point = x;
  c.target_point = y;
  c.weight = weight;
  return c;
}

Correspondence Correspondence::pointToLine(const Eigen::Vector3d& x, const Eigen::Vector3d& y,
                                           const Eigen::Vector3d& direction, double weight) {
  Correspondence c = pointToPoint(x, y, weight);
  c.type = PrimitiveType::kLine;
  c.target_direction = direction;
  return c;
}

Correspondence Correspondence::pointToPlane(const Eigen::Vector3d& x, const Eigen::Vector3d& y,
                                            const Eigen::Vector3d& normal, double weight) {
  Correspondence c = pointToPoint(x, y, weight);
  c.type = PrimitiveType::kPlane;
  c.target_direction = normal;
  return c;
}

Correspondence Correspondence::withInformation(const Eigen::Vector3d& x, const Eigen::Vector3d& y,
                                               const Eigen::Matrix3d& information, double weight) {
  Correspondence c = pointToPoint(x, y, weight);
  c.information = information;
  return c;
}

Eigen::Matrix3d metricMatrix(const Correspondence& c) {
  if (c.information) return c.weight * *c.information;
  switch (c.type) {
    case PrimitiveType::kPoint:
      return c.weight * Eigen::Matrix3d::Identity();
    case PrimitiveType::kLine: {
      const Eigen::Vector3d d = c.target_direction.normalized();
      return c.weight * (Eigen::Matrix3d::Identity() - d * d.transpose());
    }
    case PrimitiveType::kPlane: {
      const Eigen::Vector3d n = c.target_direction.normalized();
      return c.weight * n * n.transpose();
    }
  }
  return Eigen::Matrix3d::Zero();
}

double squaredDistance(const Correspondence& c, const Eigen::Matrix3d& R,
                       const Eigen::Vector3d& t) {
  const Eigen::Vector3d e = R * c.source_point + t - c.target_point;
  if (c.information) return c.weight * e.dot(*c.information * e);
  switch (c.type) {
    case PrimitiveType::kPoint:
      return c.weight * e.squaredNorm();
    case PrimitiveType::kLine: {
      const Eigen::Vector3d d = c.target_direction.normalized();
      return c.weight * (e - d.dot(e) * d).squaredNorm();
    }
    case PrimitiveType::kPlane: {
      const double distance = c.target_direction.normalized().dot(e);
      return c.weight * distance * distance;
    }
  }
  return 0.0;
}

namespace {

int informationRank(const Eigen::Matrix3d& information) {
  const Eigen::Vector3d eigenvalues =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(information, Eigen::EigenvaluesOnly)
          .eigenvalues();
  const double largest = eigenvalues(2);
  int rank = 0;
  for (int i = 0; i < 3; ++i) rank += eigenvalues(i) > kInformationTolerance * largest ? 1 : 0;
  return largest > 0.0 ? rank : 0;
}

}  // namespace

int effectiveCount(const Correspondence& c) {
  if (!(c.weight > 0.0)) return 0;
  if (c.information) return informationRank(*c.information);
  switch (c.type) {
    case PrimitiveType::kPoint:
      return 3;
    case PrimitiveType::kLine:
      return 2;
    case PrimitiveType::kPlane:
      return 1;
  }
  return 0;
}

const char* toString(CorrespondenceError error) {
  switch (error) {
    case CorrespondenceError::kNone:
      return "";
    case CorrespondenceError::kNonFinite:
      return "non-finite value";
    case CorrespondenceError::kNegativeWeight:
      return "negative weight";
    case CorrespondenceError::kInformationNotSymmetric:
      return "information matrix is not symmetric";
    case CorrespondenceError::kInformationNotSemidefinite:
      return "information matrix is not positive semidefinite";
    case CorrespondenceError::kZeroLineDirection:
      return "zero line direction";
    case CorrespondenceError::kZeroPlaneNormal:
      return "zero plane normal";
  }
  return "unknown";
}

CorrespondenceError validateCorrespondence(const Correspondence& c) {
  const bool finite = c.source_point.allFinite() && c.target_point.allFinite() &&
                      std::isfinite(c.weight) &&
                      (c.information ? c.information->allFinite() : c.target_direction.allFinite());
  if (!finite) return CorrespondenceError::kNonFinite;
  if (c.weight < 0.0) return CorrespondenceError::kNegativeWeight;
  if (c.information) {
    const Eigen::Matrix3d& info = *c.information;
    const double scale = info.cwiseAbs().maxCoeff();
    if ((info - info.transpose()).cwiseAbs().maxCoeff() > kInformationTolerance * scale) {
      return CorrespondenceError::kInformationNotSymmetric;
    }
    const double smallest =
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(info, Eigen::EigenvaluesOnly)
            .eigenvalues()(0);
    if (smallest < -kInformationTolerance * scale) {
      return CorrespondenceError::kInformationNotSemidefinite;
    }
    return CorrespondenceError::kNone;
  }
  if (c.type == PrimitiveType::kLine && c.target_direction.squaredNorm() == 0.0) {
    return CorrespondenceError::kZeroLineDirection;
  }
  if (c.type == PrimitiveType::kPlane && c.target_direction.squaredNorm() == 0.0) {
    return CorrespondenceError::kZeroPlaneNormal;
  }
  return CorrespondenceError::kNone;
}

}  // namespace certreg
