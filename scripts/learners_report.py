#!/usr/bin/python3
"""results/learners/README.md from the comparison scripts/learners wrote (seeds.csv, runs.csv,
meta.json) and the training folders (train.csv, eval.csv): per K the learners over their
training seeds beside the planners, the interquartile mean (IQM) against ompl's with a paired
bootstrap interval, the training times, and a "What the tables say" section that
scripts/readme_tables.py copies into the README.

  scripts/learners_report.py OUT TRAIN [--algos ddpg,td3,sac]

A failed run ranks behind every success (its time +inf), as in seeds.csv. The interval of a
ratio of IQMs is a two-level bootstrap: the realizations resampled (the same for both rows,
paired), then the learner's seeds within each, 2000 times (seed 1).
"""
import argparse
import csv
import json
import math
import os
import random
import sys


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def iqm(xs):
    xs = sorted(xs)
    cut = len(xs) // 4
    mid = xs[cut:len(xs) - cut]
    return sum(mid) / len(mid) if mid else math.nan


def ratio(a, b):
    """a / b for IQMs: +inf when a is (too many failures), NaN when b is."""
    if math.isinf(b) or math.isnan(a) or math.isnan(b):
        return math.nan
    return a / b


def cell(v):
    """A number of seeds.csv: an empty cell is an IQM or a bound with too many failures (+inf)."""
    return math.inf if v == "" else float(v)


def fmt(v, f="{:.1f}"):
    return "-" if v is None or (isinstance(v, float) and (math.isnan(v) or math.isinf(v))) else f.format(v)


def train_minutes(d):
    for name in ("train.csv",):
        p = os.path.join(d, name)
        if os.path.exists(p):
            rows = read_csv(p)
            if rows:
                return float(rows[-1]["wall_s"]) / 60
    return math.nan


def folder(train, algo, k, seed):
    return os.path.join(train, f"K{k}") if algo == "ddpg" and seed == 1 else os.path.join(train, f"{algo}-K{k}-s{seed}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out")
    ap.add_argument("train")
    ap.add_argument("--algos", default="ddpg,td3,sac")
    a = ap.parse_args()
    algos = a.algos.split(",")
    seeds_rows = read_csv(os.path.join(a.out, "seeds.csv"))
    runs = read_csv(os.path.join(a.out, "runs.csv"))
    meta = json.load(open(os.path.join(a.out, "meta.json")))
    ks = sorted({int(r["K"]) for r in seeds_rows})
    base = lambda label: label.split(":")[0]

    # times[(K, solver name, seed)][realization] = mission time (+inf when failed)
    times = {}
    for r in runs:
        seed = int(r["train_seed"]) if r.get("train_seed") else 0
        t = float(r["mission_time_s"]) if r["success"] == "1" else math.inf
        times.setdefault((int(r["K"]), base(r["solver"]), seed), {})[int(r["realization"])] = t

    def rows_of(k, name):
        return {s: v for (kk, n, s), v in times.items() if kk == k and n == name}

    def ratio_ci(k, name, ref="ompl", reps=2000):
        """The learner's IQM over ref's, with a two-level bootstrap interval: the realizations
        resampled (the same ones for both rows, paired), then the learner's seeds within each."""
        mine, theirs = rows_of(k, name), rows_of(k, ref)
        if not mine or not theirs:
            return math.nan, math.nan, math.nan
        ref_runs = next(iter(theirs.values()))
        reals = sorted(ref_runs)
        seeds = sorted(mine)
        point = ratio(iqm([mine[s][i] for s in seeds for i in reals]), iqm([ref_runs[i] for i in reals]))
        rng = random.Random(1)
        stats = []
        for _ in range(reps):
            num, den = [], []
            for _ in reals:
                i = rng.choice(reals)
                den.append(ref_runs[i])
                num += [mine[rng.choice(seeds)][i] for _ in seeds]
            stats.append(ratio(iqm(num), iqm(den)))
        stats.sort()
        q = lambda p: stats[min(len(stats) - 1, int(p * (len(stats) - 1) + 0.5))]
        return point, q(0.025), q(0.975)

    lines = ["# The learners over training seeds", "",
             f"`{meta.get('command', '')}`", "",
             f"tdctm {meta.get('tdctm_version', '?')}, commit {meta.get('git_commit', '?')}. "
             "The paper's city, Rician fading, the 25 realizations of `compare` at each K. "
             "`ddpg`, `td3` and `sac` share the observation, action map, reward, shaping and training "
             "loop ([docs/ddpg.md](../../docs/ddpg.md)); each decides by its network alone. "
             "A failed run ranks behind every success (its time +inf), so an IQM is finite while "
             "at most a quarter of the runs fail; `x ompl` is the learner's IQM over ompl's, "
             "with a two-level bootstrap 95 % interval (the realizations resampled, paired with ompl's, then the seeds within each).", ""]
    best = {}
    for k in ks:
        rows = [r for r in seeds_rows if int(r["K"]) == k]
        lines += [f"## K = {k}", "",
                  "| solver | seeds | successes per seed | IQM s [95 % CI] | per-seed mean s | x ompl [95 % CI] | P(better than aco) | P(better than ompl) |",
                  "| --- | --- | --- | --- | --- | --- | --- | --- |"]
        for r in rows:
            name = base(r["solver"])
            rat = ratio_ci(k, name) if name in algos else (math.nan,) * 3
            lines.append(f"| `{name}` | {r['train_seeds'] or '-'} | {r['seed_successes'].replace(' ', ' / ')} of 25 | "
                         f"{fmt(cell(r['iqm_mission_time_s']))} "
                         f"[{fmt(cell(r['iqm_ci_lo_s']))}, {fmt(cell(r['iqm_ci_hi_s']))}] | "
                         f"{' / '.join(fmt(float(x)) if x != '-' else '-' for x in r['seed_mean_mission_time_s'].split())} | "
                         + (f"{fmt(rat[0], '{:.3f}')} [{fmt(rat[1], '{:.3f}')}, {fmt(rat[2], '{:.3f}')}]" if not math.isnan(rat[0]) else "-") +
                         f" | {fmt(float(r['poi_vs_aco']) if r['poi_vs_aco'] else math.nan, '{:.2f}')} | "
                         f"{fmt(float(r['poi_vs_ompl']) if r['poi_vs_ompl'] else math.nan, '{:.2f}')} |")
            if name in algos and r["iqm_mission_time_s"]:
                cur = best.get(k)
                if cur is None or cell(r["iqm_mission_time_s"]) < cur[1]:
                    best[k] = (name, cell(r["iqm_mission_time_s"]), rat, r)
        fig = f"fig_curves_K{k}.png"
        if os.path.exists(os.path.join(a.out, fig)):
            lines += ["", f"![sample efficiency at K = {k}]({fig})"]
        lines.append("")
    # Training times.
    lines += ["## Training", "", "Minutes of each training on one core (the last logged wall time of its train.csv; "
              "two trainings ran side by side on the machine's two cores).", "",
              "| algorithm | " + " | ".join(f"K = {k}" for k in ks) + " |",
              "| --- | " + " | ".join("---" for _ in ks) + " |"]
    all_minutes = {}
    for algo in algos:
        cells = []
        for k in ks:
            seeds = sorted({s for (kk, n, s) in times if kk == k and n == algo})
            ms = [train_minutes(folder(a.train, algo, k, s)) for s in seeds]
            all_minutes[(algo, k)] = ms
            cells.append(" / ".join(fmt(m) for m in ms) or "-")
        lines.append(f"| `{algo}` | " + " | ".join(cells) + " |")
    lines += ["", "## What the tables say", ""]
    for k in ks:
        if k not in best:
            lines.append(f"- At K = {k} no learner has an IQM (over a quarter of its runs failed).")
            continue
        name, v, rat, r = best[k]
        others = []
        for r2 in [x for x in seeds_rows if int(x["K"]) == k and base(x["solver"]) in algos and base(x["solver"]) != name]:
            if r2["iqm_mission_time_s"]:
                sep = ("its interval clear of the best's" if cell(r2["iqm_ci_lo_s"]) > cell(r["iqm_ci_hi_s"])
                       else "the intervals overlap")
                others.append(f"`{base(r2['solver'])}` {fmt(cell(r2['iqm_mission_time_s']))} s ({sep})")
            else:
                others.append(f"`{base(r2['solver'])}` no IQM (over a quarter of its runs failed)")
        worst = min(int(x) for x in r["seed_successes"].split())
        lines.append(f"- At K = {k} the learner with the lowest IQM is `{name}`: {v:.1f} s "
                     f"[{fmt(cell(r['iqm_ci_lo_s']))}, {fmt(cell(r['iqm_ci_hi_s']))}], {fmt(rat[0], '{:.3f}')} x `ompl`'s "
                     f"[{fmt(rat[1], '{:.3f}')}, {fmt(rat[2], '{:.3f}')}], at least {worst}/25 for every seed ({r['train_seeds']})"
                     + (f"; {', '.join(others)}." if others else "."))
    ms = [m for (algo, k), v in all_minutes.items() for m in v if k == max(ks) and not math.isnan(m)]
    if ms:
        lines.append(f"- A training at K = {max(ks)} took {min(ms):.1f} to {max(ms):.1f} min on one core.")
    lines.append("")
    with open(os.path.join(a.out, "README.md"), "w") as f:
        f.write("\n".join(lines))
    print(f"wrote {os.path.join(a.out, 'README.md')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
