#!/usr/bin/env python3
"""A small policy trained in PyTorch on tdctm.VecEnv, then compared against greedy and aco.

The policy sees what the environment gives (SPEC 6's state: woken and served flags, the UAV's
position, the pheromone) and outputs a heading; it flies level at full speed. Training is
DAgger (Ross et al. 2011) from a nearest-unserved-GT teacher: the learner flies (with some
exploration), the teacher labels every visited state, a small MLP is fitted to all labels so
far. It takes a few minutes on one core, then `tdctm.compare` runs it through the same harness,
realizations and tables as the built-in solvers (its rows are labelled "dagger").

Run: PYTHONPATH=build/python /usr/bin/python3 examples/train_and_compare.py [--minutes 3]
Needs Debian's python3-torch (apt-get install python3-torch).
"""
import argparse
import math
import os
import sys
import time

import numpy as np
import torch

root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(root, "build", "python"))
import tdctm  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--minutes", type=float, default=3.0, help="training wall time")
ap.add_argument("--K", type=int, default=8)
ap.add_argument("--envs", type=int, default=32)
ap.add_argument("--out", default="out/example-compare")
ap.add_argument("--seed", type=int, default=1)
a = ap.parse_args()
torch.manual_seed(a.seed)
rng = np.random.default_rng(a.seed)

over = {"gts.count": a.K}
venv = tdctm.VecEnv(a.envs, overrides=over)
gts = tdctm.Env(overrides=over).city()["gts"]
K = a.K


def teacher(obs):
    """Heading (cos, sin) toward the nearest unserved GT, from the state itself."""
    served = obs[:, K:2 * K] > 0.5
    pos = obs[:, 2 * K:2 * K + 2] * 1000.0  # x/D, y/D with D = 1000 m
    d = gts[None, :, :] - pos[:, None, :]
    dist = np.where(served, np.inf, np.hypot(d[..., 0], d[..., 1]))
    j = np.argmin(dist, axis=1)
    v = d[np.arange(len(j)), j]
    n = np.maximum(np.hypot(v[:, 0], v[:, 1]), 1e-9)
    return np.stack([v[:, 0] / n, v[:, 1] / n], axis=1).astype(np.float32)


net = torch.nn.Sequential(torch.nn.Linear(2 * K + 4, 128), torch.nn.Tanh(),
                          torch.nn.Linear(128, 128), torch.nn.Tanh(), torch.nn.Linear(128, 2))
opt = torch.optim.Adam(net.parameters(), lr=1e-3)


def act(obs, explore=0.0):
    with torch.no_grad():
        h = net(torch.as_tensor(obs, dtype=torch.float32)).numpy()
    theta = np.arctan2(h[:, 1], h[:, 0]) + explore * rng.standard_normal(len(h))
    return np.column_stack([np.full(len(h), 20.0), np.full(len(h), math.pi / 2), np.mod(theta, 2 * math.pi)])


X, Y = [], []
obs, _ = venv.reset(seed=1000)  # training realizations 1000+, compare uses 0..24
t0, rounds, done_eps, succ = time.time(), 0, 0, 0
while time.time() - t0 < a.minutes * 60:
    for _ in range(100):  # collect: the learner flies, the teacher labels
        X.append(obs.copy())
        Y.append(teacher(obs))
        obs, _, term, trunc, info = venv.step(act(obs, explore=0.3))
        done_eps += int(np.sum(term | trunc))
        succ += int(np.sum(term))
    xs = torch.as_tensor(np.concatenate(X[-20000:]))
    ys = torch.as_tensor(np.concatenate(Y[-20000:]))
    for _ in range(200):  # fit
        i = torch.randint(0, len(xs), (256,))
        loss = ((net(xs[i]) - ys[i]) ** 2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    rounds += 1
    if rounds % 10 == 0:
        print(f"{time.time() - t0:6.0f} s  round {rounds}  loss {loss.item():.4f}  "
              f"training episodes {done_eps}, completed {succ}", flush=True)


def policy(o, info):
    return act(o[None, :])[0]


rows = tdctm.compare(solvers=["greedy", "aco"], K=[K], realizations=25, policies={"dagger": policy},
                     out=a.out, progress=True)
print(f"\n{'solver':8} {'completed':>9} {'mean mission time (s)':>22}")
for s in ["dagger", "greedy", "aco"]:
    r = [x for x in rows if x["solver"] == s]
    ok = [x["mission_time_s"] for x in r if x["success"]]
    print(f"{s:8} {len(ok):>6}/{len(r)} {np.mean(ok) if ok else float('nan'):>22.1f}")
print(f"tables and figures' inputs in {a.out}/ (runs.csv, summary.md, ...)")
