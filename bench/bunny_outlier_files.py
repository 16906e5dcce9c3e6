#!/usr/bin/env python3
"""Correspondence files of the bunny outlier benchmark, for whole-process runs of certreg solve.

The protocol of certreg_robust_bench (TEASER++'s paper) with its own seeds: the Stanford bunny
(../shared/data/bun_zipper_res3.ply) centred and scaled into [-0.5, 0.5]^3, 1000 vertices, a
uniformly random rotation (written in the file's first line as '# R' and 9 numbers, row-major),
a translation in the cube, noise sigma 0.01 per axis, a fraction of the targets replaced by
points uniform in the cube.

  bench/bunny_outlier_files.py write RATE DIR [COUNT]   # DIR/p<RATE>_<k>.txt, k < COUNT (20)
  bench/bunny_outlier_files.py score JSON               # solve --json output: found within 5 deg
"""
import json
import math
import os
import random
import sys

MESH = os.path.join(os.path.dirname(__file__), "..", "..", "shared", "data", "bun_zipper_res3.ply")


def bunny():
    with open(MESH) as ply:
        count = 0
        for line in ply:
            if line.startswith("element vertex"):
                count = int(line.split()[2])
            if line.strip() == "end_header":
                break
        vertices = [[float(v) for v in ply.readline().split()[:3]] for _ in range(count)]
    low = [min(v[i] for v in vertices) for i in range(3)]
    high = [max(v[i] for v in vertices) for i in range(3)]
    centre = [(low[i] + high[i]) / 2 for i in range(3)]
    size = max(high[i] - low[i] for i in range(3))
    return [[(v[i] - centre[i]) / size for i in range(3)] for v in vertices]


def write(rate, folder, count):
    vertices = bunny()
    rng = random.Random(7000 + rate)
    os.makedirs(folder, exist_ok=True)
    for k in range(count):
        q = [rng.gauss(0, 1) for _ in range(4)]
        norm = math.sqrt(sum(x * x for x in q))
        w, x, y, z = [a / norm for a in q]
        R = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
             [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
             [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
        t = [rng.uniform(-0.5, 0.5) for _ in range(3)]
        points = rng.sample(vertices, 1000)
        outliers = 1000 * rate // 100
        with open(os.path.join(folder, f"p{rate}_{k}.txt"), "w") as out:
            out.write("# R " + " ".join(repr(R[i][j]) for i in range(3) for j in range(3)) + "\n")
            for i, v in enumerate(points):
                target = [sum(R[r][j] * v[j] for j in range(3)) + t[r] + rng.gauss(0, 0.01)
                          for r in range(3)]
                if i < outliers:
                    target = [rng.uniform(-0.5, 0.5) for _ in range(3)]
                out.write("point %.9g %.9g %.9g %.9g %.9g %.9g\n" % (*v, *target))


def score(path):
    found = total = 0
    for line in open(path):
        result = json.loads(line)
        total += 1
        R = result["rotation"]
        with open(result["file"]) as problem:
            T = [float(v) for v in problem.readline().split()[2:]]
        trace = sum(R[i][j] * T[3 * i + j] for i in range(3) for j in range(3))
        angle = math.degrees(math.acos(max(-1.0, min(1.0, (trace - 1) / 2))))
        found += angle < 5.0
    print(f"{found}/{total} within 5 degrees")


if __name__ == "__main__":
    if len(sys.argv) >= 4 and sys.argv[1] == "write":
        write(int(sys.argv[2]), sys.argv[3], int(sys.argv[4]) if len(sys.argv) > 4 else 20)
    elif len(sys.argv) == 3 and sys.argv[1] == "score":
        score(sys.argv[2])
    else:
        sys.exit(__doc__)
