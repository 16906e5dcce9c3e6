"""certreg: certifiably globally optimal 3D registration.

The rigid transform T_target_source that minimises the summed squared distances of measured
points to model primitives (points, lines, planes, information matrices), found by the
Lagrangian dual of Briales & Gonzalez-Jimenez (CVPR 2017) and proved globally optimal by a
rigorous lower bound.

    import certreg
    result = certreg.solve(points=(x, y), planes=(x2, y2, normals))
    if result.certified:
        use(result.T)

Arrays are (N, 3) (float64; float32 and strided arrays are converted), weights (N,).
certreg.icp runs PCL's IterativeClosestPoint with the certified step on (N, 3) clouds,
certreg.align registers two clouds with no initial guess, certreg.read_cloud reads PCD and PLY
files, and python -m certreg.view draws a registration.
"""

from ._core import Result, RobustResult, __version__, has_icp, load, solve, solve_robust

__all__ = ["Result", "RobustResult", "__version__", "has_icp", "load", "solve", "solve_robust"]

if has_icp:  # built with PCL (the default)
    from ._core import AlignResult, IcpResult, align, icp

    __all__ += ["AlignResult", "IcpResult", "align", "icp", "read_cloud"]

    def read_cloud(path):
        """The finite points of a PCD or PLY file, (N, 3) float64, and their normals (N, 3) or
        None. ValueError with the reason when the file cannot be read."""
        from ._io import read_cloud as read  # PCL's readers load VTK: only when asked

        return read(str(path))
