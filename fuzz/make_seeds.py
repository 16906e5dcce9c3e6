#!/usr/bin/env python3
"""Writes the seed corpus of fuzz_solve (corpus/solve): small well-formed problems in the
target's encoding (mode 1: 16-bit integers scaled by 2^(e - 24) / 256), one of each mix."""
import os
import random
import struct

random.seed(1)
out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "corpus", "solve")
os.makedirs(out, exist_ok=True)


def number():
    return struct.pack(">h", random.randint(-3000, 3000))


def problem(kinds, header=1, exponent=24):
    data = bytes([header, exponent])
    for kind in kinds:
        data += bytes([kind]) + b"".join(number() for _ in range(6))
        if kind % 4 in (1, 2):
            data += b"".join(number() for _ in range(3))
        if kind % 4 == 3:
            data += b"".join(number() for _ in range(9))
        if kind & 4:
            data += number()
    return data


seeds = {
    "points": problem([0, 0, 0, 0]),
    "planes": problem([2] * 9),
    "lines": problem([1] * 5),
    "mixed": problem([0, 1, 2, 2, 1, 0, 2]),
    "weighted": problem([4, 5, 6, 6, 4 + 16, 6 + 32]),
    "information": problem([3, 3, 3, 2]),
    "olsson": problem([0, 1, 2, 2, 2, 1], header=3),
    "far": problem([0, 2, 2, 1, 0, 2], exponent=44),
    "tiny": problem([0, 2, 2, 1, 0, 2], exponent=4),
}
for name, data in seeds.items():
    with open(os.path.join(out, name), "wb") as handle:
        handle.write(data)
