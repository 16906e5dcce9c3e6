"""Two clouds overlaid before and after a registration, in three orthographic views.

    python -m certreg.view SOURCE TARGET [--json RESULT] -o out.png

SOURCE and TARGET are PCD or PLY files (certreg.read_cloud). RESULT is the output of
`certreg icp --json` or `certreg align --json` (its last JSON line is read): the source is drawn
moved by its `transformation`, and the per-iteration cost and relative gap of `certreg icp`'s
`steps` are plotted beside. Without RESULT, only the clouds as they are. Needs matplotlib
(pip install certreg[view]).
"""

import argparse
import json
import math
import sys

import numpy as np

_VIEWS = (("x", "y", 0, 1), ("x", "z", 0, 2), ("y", "z", 1, 2))


def read_result(path):
    """The last line of the file that is a JSON object, as a dict."""
    with open(path, encoding="utf-8") as file:
        lines = file.read().splitlines()
    for line in reversed(lines):
        if line.lstrip().startswith("{"):
            return json.loads(line)
    raise ValueError(f"{path}: no JSON object (run certreg icp or align with --json)")


def _subsample(points, count, rng):
    if len(points) <= count:
        return points
    return points[rng.choice(len(points), count, replace=False)]


def _steps_of(result):
    steps = result.get("steps") if result else None
    return steps if steps else None


def _as_dict(result):
    """A --json result as it is; a certreg.IcpResult or AlignResult as the same keys."""
    if result is None or isinstance(result, dict):
        return result
    out = {"converged": result.converged,
           "final_certificate": {"status": result.final_certificate.status}}
    if hasattr(result, "steps"):  # IcpResult
        out.update(iterations=result.iterations, certified_steps=result.certified_steps,
                   steps=result.steps)
    if hasattr(result, "matches"):  # AlignResult
        out.update(inliers=result.inliers, correspondences=result.matches)
    return out


def draw(source, target, T=None, result=None, max_points=20000):
    """A matplotlib Figure: the (N, 3) source and (M, 3) target overlaid in the x-y, x-z and y-z
    planes, as given and, with the 4 x 4 T_target_source T, with the source moved by T. result:
    a certreg icp/align --json dict, or a certreg.IcpResult or AlignResult; with steps (icp), the
    cost and relative gap of each step are drawn too. At most max_points a cloud (a random
    subset)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    result = _as_dict(result)
    rng = np.random.default_rng(0)
    source = _subsample(np.asarray(source, dtype=float), max_points, rng)
    target = _subsample(np.asarray(target, dtype=float), max_points, rng)
    rows = [("before", source)]
    if T is not None:
        T = np.asarray(T, dtype=float)
        rows.append(("after", source @ T[:3, :3].T + T[:3, 3]))
    steps = _steps_of(result)
    row_count = len(rows) + (steps is not None)
    figure, axes = plt.subplots(row_count, 3, squeeze=False, figsize=(12, 3.5 * row_count))
    everything = np.vstack([target] + [moved for _, moved in rows])
    low, high = everything.min(axis=0), everything.max(axis=0)
    margin = 0.05 * float(np.max(high - low))
    for row, (name, moved) in enumerate(rows):
        for column, (a_name, b_name, a, b) in enumerate(_VIEWS):
            axis = axes[row][column]
            axis.scatter(target[:, a], target[:, b], s=0.5, c="tab:blue", label="target")
            axis.scatter(moved[:, a], moved[:, b], s=0.5, c="tab:orange", alpha=0.4,
                         label="source")
            axis.set_xlim(low[a] - margin, high[a] + margin)
            axis.set_ylim(low[b] - margin, high[b] + margin)
            axis.set_aspect("equal")
            axis.set_title(f"{name}: {a_name}-{b_name}")
            axis.set_xlabel(a_name)
            axis.set_ylabel(b_name)
    axes[0][0].legend(loc="upper right", markerscale=10)
    if steps is not None:
        _draw_steps(axes[-1], steps)
    if result:
        figure.suptitle(_summary(result))
    figure.tight_layout()
    return figure


def _draw_steps(axes, steps):
    iterations = np.arange(1, len(steps) + 1)
    cost = np.array([float(step.get("cost") or math.nan) for step in steps])
    gap = np.array([float(step.get("relative_gap") or math.nan) for step in steps])
    certified = np.array([step.get("status") == "certified" for step in steps])
    axes[0].semilogy(iterations, cost, "o-", ms=3)
    axes[0].set_title("cost of each step")
    axes[0].set_xlabel("iteration")
    # A zero gap has no logarithm: drawn at the smallest positive one (or 1e-16).
    positive = gap[np.isfinite(gap) & (gap > 0)]
    floor = positive.min() if positive.size else 1e-16
    shown = np.where(np.isfinite(gap), np.maximum(gap, floor), np.nan)
    axes[1].semilogy(iterations, shown, "-", c="grey")
    axes[1].scatter(iterations[certified], shown[certified], s=12, c="tab:green", label="certified",
                    zorder=3)
    axes[1].scatter(iterations[~certified], shown[~certified], s=12, c="tab:red",
                    label="not certified", zorder=3)
    axes[1].set_title("relative duality gap of each step")
    axes[1].set_xlabel("iteration")
    axes[1].legend()
    for axis in axes[:2]:
        axis.xaxis.get_major_locator().set_params(integer=True)
    axes[2].axis("off")


def _summary(result):
    parts = []
    if "converged" in result:
        parts.append("converged" if result["converged"] else "not converged")
    if "iterations" in result:
        parts.append(f"{result.get('certified_steps', 0)} of {result['iterations']} steps certified")
    if "inliers" in result:
        parts.append(f"{result['inliers']} inliers of {result.get('correspondences', '?')} matches")
    final = result.get("final_certificate") or {}
    if "status" in final:
        parts.append(f"final step {final['status']}")
    return ", ".join(parts)


def main(argv=None):
    parser = argparse.ArgumentParser(
        prog="python -m certreg.view",
        description="Two clouds overlaid before and after a certreg icp/align --json result.")
    parser.add_argument("source", help="the cloud that was moved (PCD or PLY)")
    parser.add_argument("target", help="the cloud it was registered to")
    parser.add_argument("--json", dest="result", help="the output of certreg icp/align --json")
    parser.add_argument("-o", "--output", required=True, help="the picture to write (PNG, ...)")
    parser.add_argument("--max-points", type=int, default=20000,
                        help="points drawn a cloud at most (a random subset)")
    args = parser.parse_args(argv)
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        parser.exit(2, "certreg.view needs matplotlib: pip install matplotlib\n")
    from . import read_cloud

    try:
        source, _ = read_cloud(args.source)
        target, _ = read_cloud(args.target)
        result = read_result(args.result) if args.result else None
    except (OSError, ValueError) as error:
        parser.exit(2, f"certreg.view: {error}\n")
    if args.max_points < 1:
        parser.exit(2, "certreg.view: --max-points must be at least 1\n")
    T = result.get("transformation") if result else None
    figure = draw(source, target, T, result, args.max_points)
    try:
        figure.savefig(args.output, dpi=100)
    except (OSError, ValueError) as error:
        parser.exit(2, f"certreg.view: {args.output}: {error}\n")
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
