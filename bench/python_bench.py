"""certreg.solve from Python against the C++ solve it wraps, on the same 1000-plane problems.

For each of 20 problems (planes through noisy targets of a random pose, sigma 0.01), 50 calls:
the median wall time of the Python call (array checks, accumulation of the form, the solve,
the result) beside the median solve_time_us the C++ code reports for the same calls (its
validation, accumulation and solve, with the GIL released). Run pinned: taskset -c 1 venv/bin/python bench/python_bench.py
"""

import os
import time

# One BLAS thread: numpy's idle OpenBLAS threads otherwise spin on the pinned core.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

import certreg  # noqa: E402


def plane_problem(rng, count=1000, sigma=0.01):
    q = rng.normal(size=4)
    w, x, y, z = q / np.linalg.norm(q)
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                  [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                  [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    source = rng.uniform(-10, 10, (count, 3))
    target = source @ R.T + rng.uniform(-5, 5, 3) + sigma * rng.normal(size=(count, 3))
    normals = rng.normal(size=(count, 3))
    return (source, target, normals)


def main():
    rng = np.random.default_rng(2026)
    python_us, solve_us = [], []
    certified = 0
    for _ in range(20):
        planes = plane_problem(rng)
        for _ in range(50):
            start = time.perf_counter()
            result = certreg.solve(planes=planes)
            python_us.append((time.perf_counter() - start) * 1e6)
            solve_us.append(result.solve_time_us)
            certified += result.certified
    python_median, solve_median = np.median(python_us), np.median(solve_us)
    print(f"1000 planes, {len(python_us)} calls ({certified} certified)")
    print(f"certreg.solve (Python call)   median {python_median:8.1f} us")
    print(f"C++ solve_time_us, same calls median {solve_median:8.1f} us")
    print(f"ratio {python_median / solve_median:.2f}")


if __name__ == "__main__":
    main()
