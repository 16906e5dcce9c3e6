"""certreg solve against Clarabel on the same relaxation SDPs, over 500 small problem files.

The files: `certreg generate` problems (m_hat 7 to 60, sigma 0 or 1e-3 to 1e3), then scaled by
1e-3 to 1e3, both point sets offset from the origin by up to 1e3 times the scale, and weighted
1e-2 to 1e2. certreg: the whole process of `certreg solve --json` over the 500 files (start,
reading, solving, writing), per problem; and one process per file. Clarabel: the strengthened
relaxation's primal SDP (min tr(Q X), X >= 0, the 20 rotation constraints and X_99 = 1, eqs. 43
to 46) of each file's marginalised form, built here in numpy, Q scaled to unit norm as certreg
scales it; Clarabel's own solve_time, default settings. Its optimal value against certreg's
lower bound (relative to |Q|_F, Clarabel's tolerances' scale) checks that both solved the same
SDP.

Needs clarabel and scipy (pip). Run pinned:
    taskset -c 1 venv/bin/python bench/clarabel_bench.py build/apps/certreg
"""

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import clarabel
import numpy as np
import scipy.sparse as sparse

PROBLEMS = 500
SINGLE_PROCESS_FILES = 100  # files timed one process each


def write_problems(certreg, folder, rng):
    paths = []
    for seed in range(PROBLEMS):
        mhat = int(rng.integers(7, 61))
        sigma = 0.0 if rng.random() < 0.1 else 10.0 ** rng.uniform(-3, 3)
        text = subprocess.run([certreg, "generate", "--mhat", str(mhat), "--sigma", repr(sigma),
                               "--seed", str(seed)], check=True, capture_output=True,
                              text=True).stdout
        scale = 10.0 ** rng.uniform(-3, 3)
        source_offset = rng.normal(size=3) * 10.0 ** rng.uniform(0, 3) * scale
        target_offset = rng.normal(size=3) * 10.0 ** rng.uniform(0, 3) * scale
        rows = []
        for line in text.splitlines():
            if line.startswith("#") or not line.strip():
                continue
            kind, *numbers = line.split()
            values = np.array(numbers, dtype=float)
            values[0:3] = values[0:3] * scale + source_offset
            values[3:6] = values[3:6] * scale + target_offset
            weight = float(10.0 ** rng.uniform(-2, 2))
            rows.append(" ".join([kind] + [repr(float(v)) for v in values] + [repr(weight)]))
        path = folder / f"problem_{seed:03d}.txt"
        path.write_text("\n".join(rows) + "\n")
        paths.append(path)
    return paths


def read_form(path):
    """M of eq. 5 in tau = [vec(R); t; 1], the data centred on its means."""
    rows = [line.split() for line in path.read_text().splitlines()]
    x = np.array([[float(v) for v in row[1:4]] for row in rows])
    y = np.array([[float(v) for v in row[4:7]] for row in rows])
    x -= x.mean(axis=0)
    y -= y.mean(axis=0)
    M = np.zeros((13, 13))
    for row, xi, yi in zip(rows, x, y):
        weight = float(row[-1])
        if row[0] == "point":
            C = np.eye(3)
        else:
            d = np.array([float(v) for v in row[7:10]])
            d /= np.linalg.norm(d)
            C = np.eye(3) - np.outer(d, d) if row[0] == "line" else np.outer(d, d)
        A = np.hstack([np.kron(xi, np.eye(3)), np.eye(3), -yi[:, None]])
        M += weight * A.T @ C @ A
    return M


def marginalised(M):
    """Q of eq. 10 in r~ = [vec(R); 1]."""
    r = list(range(9)) + [12]
    t = [9, 10, 11]
    return M[np.ix_(r, r)] - M[np.ix_(r, t)] @ np.linalg.solve(M[np.ix_(t, t)], M[np.ix_(t, r)])


def constraint_matrices():
    """The strengthened relaxation's (A_i, b_i): columns, rows (one implied, dropped),
    handedness and the homogenisation, eqs. 43 to 46."""
    def entry(row, col):
        return 3 * col + row

    def product(pairs):
        A = np.zeros((10, 10))
        for a, b, value in pairs:
            A[a, b] += 0.5 * value
            A[b, a] += 0.5 * value
        return A

    constraints = []
    for j in range(3):
        for k in range(j, 3):
            pairs = [(entry(i, j), entry(i, k), 1.0) for i in range(3)]
            constraints.append((product(pairs + ([(9, 9, -1.0)] if j == k else [])), 0.0))
    for i in range(3):
        for k in range(i, 3):
            if i == 2 and k == 2:
                continue
            pairs = [(entry(i, j), entry(k, j), 1.0) for j in range(3)]
            constraints.append((product(pairs + ([(9, 9, -1.0)] if i == k else [])), 0.0))
    for first in range(3):
        i, j, k = first, (first + 1) % 3, (first + 2) % 3
        for l in range(3):
            l1, l2 = (l + 1) % 3, (l + 2) % 3
            pairs = [(entry(l1, i), entry(l2, j), 1.0), (entry(l2, i), entry(l1, j), -1.0),
                     (entry(l, k), 9, -1.0)]
            constraints.append((product(pairs), 0.0))
    constraints.append((product([(9, 9, 1.0)]), 1.0))
    return constraints


def svec(S):
    """Clarabel's PSD triangle: the upper triangle by columns, off-diagonals times sqrt(2)."""
    return np.array([S[i, j] * (1.0 if i == j else np.sqrt(2.0))
                     for j in range(S.shape[0]) for i in range(j + 1)])


def clarabel_solve(Q, constraints):
    scale = np.linalg.norm(Q)
    n = 55
    A_eq = np.array([svec(A) for A, _ in constraints])
    b_eq = np.array([b for _, b in constraints])
    A = sparse.vstack([sparse.csc_matrix(A_eq), -sparse.identity(n, format="csc")]).tocsc()
    b = np.concatenate([b_eq, np.zeros(n)])
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    solver = clarabel.DefaultSolver(sparse.csc_matrix((n, n)), svec(Q / scale), A, b,
                                    [clarabel.ZeroConeT(len(constraints)),
                                     clarabel.PSDTriangleConeT(10)], settings)
    solution = solver.solve()
    return solution.solve_time * 1e6, solution.obj_val * scale, str(solution.status), scale


def main():
    certreg = str(Path(sys.argv[1] if len(sys.argv) > 1 else "build/apps/certreg").resolve())
    rng = np.random.default_rng(29)
    with tempfile.TemporaryDirectory() as folder:
        paths = write_problems(certreg, Path(folder), rng)
        files = [str(p) for p in paths]
        batch_us = []
        for _ in range(5):
            start = time.perf_counter()
            output = subprocess.run([certreg, "solve", "--json"] + files,
                                    capture_output=True, text=True).stdout
            batch_us.append((time.perf_counter() - start) * 1e6 / PROBLEMS)
        results = [json.loads(line) for line in output.splitlines()]
        assert len(results) == PROBLEMS, "certreg solve wrote a result a file"
        single_us = []
        for path in files[:SINGLE_PROCESS_FILES]:
            start = time.perf_counter()
            subprocess.run([certreg, "solve", path], capture_output=True)
            single_us.append((time.perf_counter() - start) * 1e6)
        constraints = constraint_matrices()
        clarabel_us, differences, solved = [], [], 0
        for path, result in zip(paths, results):
            micros, value, status, scale = clarabel_solve(marginalised(read_form(path)),
                                                          constraints)
            clarabel_us.append(micros)
            if status == "Solved":
                solved += 1
                differences.append(abs(value - result["lower_bound"]) / scale)
    certified = sum(r["status"] == "certified" for r in results)
    solve_us = np.median([r["solve_time_us"] for r in results])
    batch, single, peer = np.median(batch_us), np.median(single_us), np.median(clarabel_us)
    print(f"{PROBLEMS} problems, {certified} certified by certreg, {solved} solved by Clarabel")
    print(f"certreg solve, one process for all, a problem    {batch:9.1f} us (median of 5 runs)")
    print(f"certreg solve, one process a file (first {SINGLE_PROCESS_FILES})   {single:9.1f} us")
    print(f"certreg solve_time_us, median                   {solve_us:9.1f} us")
    print(f"Clarabel solve_time, median                     {peer:9.1f} us")
    print(f"Clarabel / certreg process a problem: {peer / batch:.1f} (all in one), "
          f"{peer / single:.2f} (one a file)")
    print(f"|Clarabel optimum - certreg lower bound| / |Q|_F: median {np.median(differences):.1e}, "
          f"max {np.max(differences):.1e}")


if __name__ == "__main__":
    main()
