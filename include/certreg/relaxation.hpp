#pragma once

#include <vector>

#include "certreg/quadratic_form.hpp"
#include "certreg/sdp_solver.hpp"

namespace certreg {

/// Which quadratic description of the rotations the Lagrangian dual uses (paper sec. 4.1).
enum class RelaxationType {
  kStrengthened,  // columns, rows and handedness (eqs. 43-45) plus homogenisation: the paper's
  kOlsson,        // columns only plus homogenisation: an O(3) relaxation, the paper's baseline
};

const char* toString(RelaxationType type);

/// The rotation constraints as symmetric matrices A_k on r~ = [vec(R); y] (10 x 10), each with
/// r~^T A_k r~ = 0 on every rotation with y = +-1. The strengthened set drops the row constraint
/// (R R^T)_33 = y^2: it is the sum of the three diagonal column constraints minus the other two
/// diagonal row constraints (the trace identity), and an interior-point method needs
/// independent constraints. Strengthened: 6 + 5 + 9 = 20 matrices; Olsson: 6.
std::vector<SparseSymmetricMatrix> rotationConstraints(RelaxationType type);

/// The relaxation's constraints: rotationConstraints(type), then the homogenisation
/// r~_10^2 = 1 (e10 e10^T), whose multiplier is gamma.
std::vector<SparseSymmetricMatrix> relaxationConstraints(RelaxationType type);

/// The primal SDP of the relaxation (the Shor relaxation of problem P~): minimise <Q, X> over
/// X PSD with <A_k, X> = 0 for the rotation constraints and X(9,9) = 1 (homogenisation, last):
/// its constraints are relaxationConstraints(type).
/// Its dual is (D): S = Q - sum_k y_k A_k - gamma e10 e10^T PSD, gamma = y.back() maximal.
SdpProblem buildRelaxation(const Matrix10d& Q, RelaxationType type);

}  // namespace certreg
