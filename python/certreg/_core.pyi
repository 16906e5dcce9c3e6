from typing import Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

ArrayLike = npt.ArrayLike

class Result:
    """One registration: the pose, its cost and the certificate's bound."""

    @property
    def status(self) -> str:
        """"certified", "not_certified", "degenerate" or "solver_failed"."""
    @property
    def certified(self) -> bool: ...
    @property
    def R(self) -> np.ndarray:
        """R_target_source, 3 x 3."""
    @property
    def t(self) -> np.ndarray:
        """t_target_source, (3,)."""
    @property
    def T(self) -> np.ndarray:
        """T_target_source, 4 x 4 homogeneous."""
    @property
    def cost(self) -> float:
        """The summed weighted squared distances at (R, t)."""
    @property
    def lower_bound(self) -> float:
        """Proved: no pose costs less."""
    @property
    def relative_gap(self) -> float: ...
    @property
    def absolute_gap(self) -> float: ...
    @property
    def certified_by(self) -> str:
        """"relative", "absolute_floor" or "none"."""
    @property
    def min_eigenvalue(self) -> float: ...
    @property
    def second_eigenvalue(self) -> float: ...
    @property
    def m_hat(self) -> int:
        """3 a point + 2 a line + 1 a plane (+ information ranks); at least 7 needed."""
    @property
    def iterations(self) -> int:
        """Interior-point iterations."""
    @property
    def solve_time_us(self) -> float:
        """The C++ time of the solve, in microseconds: validation, accumulation, SDP, proof."""
    @property
    def relaxation(self) -> str: ...
    @property
    def reason(self) -> str:
        """Why the status is not certified, when known; "" when certified."""

class RobustResult(Result):
    """A robust registration: the certified least squares on the inliers GNC-TLS found."""

    @property
    def inliers(self) -> np.ndarray:
        """Indices (int64, ascending) into the concatenation of points, lines, planes and
        information, in that order."""
    @property
    def tls_cost(self) -> float:
        """sum_i min(r_i^2, c_i^2) at the returned pose."""
    @property
    def gnc_iterations(self) -> int: ...
    @property
    def inlier_solves(self) -> int: ...
    @property
    def warm_starts(self) -> int:
        """Inner solves certified from the previous one's multipliers (no SDP solved)."""

class IcpResult:
    """An ICP run with the certified step in every iteration."""

    @property
    def T(self) -> np.ndarray:
        """T_target_source, 4 x 4: the steps composed in double."""
    converged: bool
    converged_reason: str
    iterations: int
    certified_steps: int
    warm_steps: int
    fitness: float
    final_certificate: Result
    @property
    def steps(self) -> list:
        """Each step's correspondences, status, cost, relative_gap and warm (dicts), as the
        steps of certreg icp --json."""

has_icp: bool

def icp(
    source: ArrayLike,
    target: ArrayLike,
    *,
    target_normals: Optional[ArrayLike] = None,
    metric: str = "plane",
    max_distance: float = 1.0,
    max_iterations: int = 50,
    init: Optional[ArrayLike] = None,
    normal_k: int = 20,
    epsilon: float = 1e-8,
) -> IcpResult:
    """PCL's IterativeClosestPoint with the certified step: source (N, 3) onto target (M, 3).

    metric "plane" uses target normals (M, 3), estimated from normal_k neighbours when not
    given; "point" is point-to-point. init is a 4 x 4 rigid guess of T_target_source.
    Raises ValueError for bad shapes, non-finite points and bad options. The GIL is released.
    """

class AlignResult:
    """A global registration of two clouds with no initial guess."""

    T: np.ndarray
    """T_target_source, 4 x 4."""
    converged: bool
    """The robust estimate certified and, with ICP, ICP converged."""
    reason: str
    inliers: int
    matches: int
    robust_certificate: RobustResult
    final_certificate: Result
    """The last ICP step's certificate, or the robust estimate's without ICP."""
    voxel: float
    noise_bound: float
    stage_times_ms: dict

def align(
    source: ArrayLike,
    target: ArrayLike,
    *,
    voxel: Optional[float] = None,
    normal_radius: Optional[float] = None,
    feature_radius: Optional[float] = None,
    noise_bound: Optional[float] = None,
    matching: str = "mutual",
    k: int = 3,
    icp_iterations: int = 30,
    icp_distance: Optional[float] = None,
) -> AlignResult:
    """Global registration with no initial guess, as certreg align: source (N, 3) onto target
    (M, 3) by voxel downsampling, normals, FPFH matches ("mutual" nearest neighbours or each
    source feature's k best, "kbest"), the robust certified estimate and ICP with the certified
    step. Lengths None are derived: voxel = the larger bounding-box diagonal / 40, normal_radius
    2 voxels, feature_radius 5, noise_bound and icp_distance 1.5. Raises ValueError for bad
    shapes, non-finite points, bad settings and clouds without extent. The GIL is released.
    """

def solve(
    points: Optional[Tuple[ArrayLike, ArrayLike]] = None,
    lines: Optional[Tuple[ArrayLike, ArrayLike, ArrayLike]] = None,
    planes: Optional[Tuple[ArrayLike, ArrayLike, ArrayLike]] = None,
    information: Optional[Tuple[ArrayLike, ArrayLike, ArrayLike]] = None,
    *,
    point_weights: Optional[ArrayLike] = None,
    line_weights: Optional[ArrayLike] = None,
    plane_weights: Optional[ArrayLike] = None,
    information_weights: Optional[ArrayLike] = None,
    relaxation: str = "strengthened",
) -> Result:
    """The globally optimal T_target_source with its certificate.

    points=(x, y): source points x matched to target points y; lines=(x, y, d): to the lines
    through y along d; planes=(x, y, n): to the planes through y with normal n;
    information=(x, y, C): residuals R x + t - y measured by the 3 x 3 PSD matrices C.
    x, y, d, n of shape (N, 3), C of shape (N, 3, 3), weights of shape (N,), >= 0.
    relaxation: "strengthened" (the paper's) or "olsson" (its O(3) baseline).

    Raises ValueError for bad shapes, non-finite values, negative weights, zero directions and
    too few correspondences (m_hat < 7). The GIL is released during the solve.
    """

def solve_robust(
    points: Optional[Tuple[ArrayLike, ArrayLike]] = None,
    lines: Optional[Tuple[ArrayLike, ArrayLike, ArrayLike]] = None,
    planes: Optional[Tuple[ArrayLike, ArrayLike, ArrayLike]] = None,
    information: Optional[Tuple[ArrayLike, ArrayLike, ArrayLike]] = None,
    *,
    point_weights: Optional[ArrayLike] = None,
    line_weights: Optional[ArrayLike] = None,
    plane_weights: Optional[ArrayLike] = None,
    information_weights: Optional[ArrayLike] = None,
    noise_bound: Union[float, ArrayLike],
    anchor_bound: float = 0.0,
    clique_pruning: bool = True,
    cross_check: bool = False,
    relaxation: str = "strengthened",
) -> RobustResult:
    """Registration under outliers (GNC-TLS with clique pruning, docs/robust.md).

    A correspondence is an inlier when its distance is at most noise_bound (one for all, or
    one a correspondence in the order points, lines, planes, information). The status and
    certificate are those of the least-squares solve on the inliers.
    """

def load(path: str) -> dict:
    """A correspondence file (the certreg CLI's format) as keyword arguments of solve:
    certreg.solve(**certreg.load(path)). Rows are grouped by type; within a type they keep
    the file's order. Raises ValueError with FILE:LINE: reason for a malformed file."""
