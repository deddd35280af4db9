#!/usr/bin/env python3
"""Throughput of tdctm.VecEnv against the C++ environment.

VecEnv(64) at K = 40 (paper's city, rician), random actions as bench_env's wander (speed 10-20
m/s, pitch 1.2-1.9 rad), stepped for --seconds; prints environment steps per second (all 64
sub-environments together, one core: the stepping loop runs in C++ with the GIL released, one
thread), then runs build/bench/bench_env's K = 40 rician case for the same figure in C++.
Usage: PYTHONPATH=build/python /usr/bin/python3 scripts/bench_python.py [--seconds 5]
"""
import argparse
import os
import re
import subprocess
import sys
import time

import numpy as np

root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(root, "build", "python"))
import tdctm  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--seconds", type=float, default=5.0)
ap.add_argument("--n", type=int, default=64)
ap.add_argument("--repeats", type=int, default=3)
a = ap.parse_args()

venv = tdctm.VecEnv(a.n, overrides={"gts.count": 40})
venv.reset(seed=0)
rng = np.random.default_rng(7)
bank = [np.column_stack([rng.uniform(10, 20, a.n), rng.uniform(1.2, 1.9, a.n), rng.uniform(0, 6.28, a.n)])
        for _ in range(64)]
rates = []
for _ in range(a.repeats):
    steps, t0, i = 0, time.perf_counter(), 0
    while time.perf_counter() - t0 < a.seconds:
        venv.step(bank[i % 64])
        i += 1
        steps += a.n
    rates.append(steps / (time.perf_counter() - t0))
py = sorted(rates)[len(rates) // 2]
print(f"VecEnv(n={a.n}), K=40, rician: {py / 1e6:.3f} M steps/s (median of {a.repeats})")

bench = os.path.join(root, "build", "bench", "bench_env")
out = subprocess.run([bench, "--benchmark_filter=BM_EnvStep/K:40/buildings:144/rician:1$",
                      f"--benchmark_repetitions={a.repeats}", "--benchmark_report_aggregates_only=true"],
                     check=True, capture_output=True, text=True).stdout
m = re.search(r"_median.*?items_per_second=([0-9.]+)([kMG]?)/s", out)
scale = {"": 1, "k": 1e3, "M": 1e6, "G": 1e9}[m.group(2)]
cpp = float(m.group(1)) * scale
print(f"bench_env K=40, 144 buildings, rician: {cpp / 1e6:.3f} M steps/s (median of {a.repeats})")
print(f"ratio C++ / VecEnv: {cpp / py:.2f}")
