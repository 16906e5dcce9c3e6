#!/usr/bin/env python3
"""Writes random feasible, bounded SDPs in SDPA sparse format and records their optimal values as
computed by CSDP (Debian's coinor-csdp), the golden values of the SDP solver tests.

Problem (our convention): min <C, X> s.t. <A_k, X> = b_k, X PSD. CSDP maximises tr(C X), so the
files hold -C and the golden value is minus CSDP's primal objective.
Run from this folder: python3 make_golden_sdps.py
"""
import os
import random
import subprocess
import tempfile


def random_symmetric(n, rng):
    m = [[rng.gauss(0, 1) for _ in range(n)] for _ in range(n)]
    return [[0.5 * (m[i][j] + m[j][i]) for j in range(n)] for i in range(n)]


def random_pd(n, rng):
    g = [[rng.gauss(0, 1) for _ in range(n)] for _ in range(n)]
    return [[sum(g[i][k] * g[j][k] for k in range(n)) + (1.0 if i == j else 0.0)
             for j in range(n)] for i in range(n)]


def inner(a, b):
    return sum(a[i][j] * b[i][j] for i in range(len(a)) for j in range(len(a)))


def write_problem(path, n, m, rng):
    A = [random_symmetric(n, rng) for _ in range(m)]
    X0 = random_pd(n, rng)  # strictly feasible primal point
    S0 = random_pd(n, rng)  # strictly feasible dual slack
    y0 = [rng.gauss(0, 1) for _ in range(m)]
    b = [inner(A[k], X0) for k in range(m)]
    C = [[S0[i][j] + sum(y0[k] * A[k][i][j] for k in range(m)) for j in range(n)]
         for i in range(n)]
    with open(path, "w") as f:
        f.write(f"{m}\n1\n{n}\n")
        f.write(" ".join(f"{v:.17g}" for v in b) + "\n")
        for k, M in enumerate([[[-c for c in row] for row in C]] + A):
            for i in range(n):
                for j in range(i, n):
                    if M[i][j] != 0.0:
                        f.write(f"{k} 1 {i + 1} {j + 1} {M[i][j]:.17g}\n")
    return C, b


def main():
    rng = random.Random(20261213)
    # CSDP reads its tolerances from param.csdp in its working folder: tighten them.
    work = tempfile.mkdtemp()
    with open(os.path.join(work, "param.csdp"), "w") as f:
        f.write("axtol=1.0e-12\natytol=1.0e-12\nobjtol=1.0e-12\npinftol=1.0e8\n"
                "dinftol=1.0e8\nmaxiter=200\nminstepfrac=0.90\nmaxstepfrac=0.97\n"
                "minstepp=1.0e-8\nminstepd=1.0e-8\nusexzgap=1\ntweakgap=0\naffine=0\n"
                "printlevel=1\nperturbobj=0\nfastmode=0\n")
    sizes = [(4, 3), (6, 5), (8, 10), (10, 21), (12, 8)]
    with open("random_sdps.txt", "w") as out:
        out.write("# file n m primal_value dual_value (min <C,X>), from the solution CSDP returned\n")
        for index, (n, m) in enumerate(sizes):
            path = f"random_sdp_{index}.dat-s"
            write_problem(path, n, m, rng)
            C, b = write_problem(path, n, m, rng)
            solution = "/tmp/certreg_golden.sol"
            log = subprocess.run(["csdp", os.path.abspath(path), solution], capture_output=True,
                                 text=True, cwd=work).stdout
            assert "Success: SDP solved" in log, log
            # CSDP prints 8 digits; recompute both objectives from its solution file instead.
            with open(solution) as f:
                y = [float(v) for v in f.readline().split()]
                X = [[0.0] * n for _ in range(n)]
                for line in f:
                    matrix, _, i, j, v = line.split()
                    if matrix == "2":
                        X[int(i) - 1][int(j) - 1] = X[int(j) - 1][int(i) - 1] = float(v)
            primal = inner(C, X)
            dual = -sum(bk * yk for bk, yk in zip(b, y))  # CSDP: min b^T y for max tr(-C X)
            assert abs(primal - dual) <= 1e-10 * (1 + abs(primal)), (primal, dual)
            out.write(f"{path} {n} {m} {primal:.15e} {dual:.15e}\n")


if __name__ == "__main__":
    main()
