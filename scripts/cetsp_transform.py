#!/usr/bin/env python3
"""Instances the solver has not seen, with known best lengths: each instance of IN rotated
about the origin, shifted, and its targets shuffled, into OUT/instances/, with IN/../
best_known.csv copied to OUT/ (a rotation and a shift keep every tour's length, and the
order of the targets is no part of the problem). Then `scripts/cetsp --instances
OUT/instances --out DIR` measures the gaps on them.

    scripts/cetsp_transform.py IN OUT [--angle DEG] [--shift M] [--seed N]
"""
import argparse
import math
import os
import random
import shutil


def read(path):
    depot, targets = None, []
    for line in open(path):
        line = line.strip()
        if not line:
            continue
        if line.startswith("//"):
            text = line[2:].strip()
            if text.startswith("Depot"):
                rest = text[5:].lstrip()
                rest = rest[2:] if rest.startswith("is") else rest.lstrip(":")
                depot = tuple(float(v) for v in rest.split(",")[:2])
            continue
        x, y, _z, r, _d = (float(v) for v in line.split())
        targets.append((x, y, r))
    return depot, targets


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("src")
    ap.add_argument("out")
    ap.add_argument("--angle", type=float, default=37.0)
    ap.add_argument("--shift", type=float, default=500.0)
    ap.add_argument("--seed", type=int, default=5)
    a = ap.parse_args()
    th = math.radians(a.angle)
    rng = random.Random(a.seed)
    os.makedirs(os.path.join(a.out, "instances"), exist_ok=True)

    def rot(x, y):
        return (x * math.cos(th) - y * math.sin(th) + a.shift,
                x * math.sin(th) + y * math.cos(th) + a.shift)

    for name in sorted(os.listdir(a.src)):
        if not name.endswith(".txt"):
            continue
        depot, targets = read(os.path.join(a.src, name))
        rng.shuffle(targets)
        with open(os.path.join(a.out, "instances", name), "w") as f:
            f.write(f"// {name} rotated by {a.angle} degrees, shifted by {a.shift}, targets "
                    f"shuffled (seed {a.seed})\n")
            for (x, y, r) in targets:
                X, Y = rot(x, y)
                f.write(f"{X!r} {Y!r} 0 {r!r} 1\n")
            X, Y = rot(*depot)
            f.write(f"//Depot is {X!r}, {Y!r}, 0\n")
    shutil.copy(os.path.join(a.src, "..", "best_known.csv"), os.path.join(a.out, "best_known.csv"))


if __name__ == "__main__":
    main()
