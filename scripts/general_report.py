#!/usr/bin/python3
"""results/general/README.md and fig_general.png from the comparisons of scripts/general.

  scripts/general_report.py OUT FREE_TRAIN_DIR FREE_ACTOR PATH_ACTOR

Rows (the solver column of each comparison):
  ddpg general      ddpg:checkpoint=FREE_ACTOR, the planner-free general actor
  ddpg per-world    ddpg:models_dir=..., the actor trained on exactly that world
  ddpg+path         the path-assisted hybrid (a network reading a planner's path every step)
  path-rule         the hybrid's network-free rule
  ompl, aco, greedy the planners
"""
import csv
import json
import math
import os
import subprocess
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

out, free_dir, free_actor, path_actor = sys.argv[1:5]
GROUPS = [("paper-seed1", "the paper's worlds (city seed 1, GT seed 1)"),
          ("paper-seed101", "paper city, city seed 101, GT seed 101"),
          ("urban-seed101", "urban city, city seed 101, GT seed 101")]
ORDER = ["ddpg general", "ddpg per-world", "ddpg+path", "path-rule", "ompl", "aco", "greedy"]
# Student-t 0.975 quantiles for 1..30 degrees of freedom; 1.96 beyond.
T975 = [12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179,
        2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064,
        2.060, 2.056, 2.052, 2.048, 2.045, 2.042]


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def fnum(s):
    return float(s) if s not in ("", None) else math.nan


def role(solver):
    name = solver.split(":")[0]
    if name == "ddpg":
        return "ddpg per-world" if "models_dir=" in solver else "ddpg general"
    return name


def paired(runs, a, b, k):
    """Mean and 95 % interval of time(a) - time(b) over realizations both completed."""
    ta = {r["realization"]: fnum(r["mission_time_s"]) for r in runs
          if role(r["solver"]) == a and int(r["K"]) == k and r["success"] == "1"}
    tb = {r["realization"]: fnum(r["mission_time_s"]) for r in runs
          if role(r["solver"]) == b and int(r["K"]) == k and r["success"] == "1"}
    d = [ta[x] - tb[x] for x in ta if x in tb]
    n = len(d)
    if n < 2:
        return None
    m = sum(d) / n
    sd = math.sqrt(sum((x - m) ** 2 for x in d) / (n - 1))
    h = (T975[n - 2] if n - 1 <= 30 else 1.96) * sd / math.sqrt(n)
    return m, m - h, m + h, n


meta = json.load(open(os.path.join(free_dir, "meta.json")))
evals = read_csv(os.path.join(free_dir, "eval.csv"))
episodes = meta["summary"]["episodes"]
# The training's wall time: its last evaluation row (eval.csv is kept; train.csv is not).
train_min = fnum(evals[-1]["wall_s"]) / 60 if evals and "wall_s" in evals[-1] else math.nan
lines = ["# One policy for unseen worlds", "",
         "Written by `scripts/general` (through `scripts/general_report.py`); do not edit by hand.", "",
         f"- Command: `{os.environ.get('CMDLINE', 'scripts/general')}`",
         f"- `ddpg general`: `ddpg:checkpoint={free_actor}`, the actor plain `ddpg` flies on a world "
         f"with no actor of its own. Its network alone decides, from the 8 nearest unserved GTs as "
         f"vectors (in the frame turned toward the nearest), its own position, step index, share "
         f"unserved and stall count: no planner output, no map query. {episodes} training "
         f"episodes ({train_min:.1f} min on one core), a fresh world per "
         "episode (the paper's or the urban city generator, K in [10, 40], city and GT seeds with "
         "bit 62 set, so never 1 or 101), `rotate=true`, `stay_inside=true`, `keep_best=true`, "
         "training seed 1.",
         f"- `ddpg+path`: the hybrid, `{path_actor}`: the same network kind reading, at every "
         "decision, the order of a path over the unserved GTs (Held-Karp while at most 14 are "
         "unserved, else nearest neighbour + 2-opt), each listed GT's approach point (a spot in "
         "its wake range that sees it on the city map) and, while at most 10 are unserved, the "
         "shortest tour over such spots.",
         "- `path-rule`: no network; flies straight toward the first approach point of "
         "`ddpg+path`'s observation, then the GT. What `ddpg+path` gains over it is what its "
         "network adds.",
         "- `ddpg per-world`: the default profile, 8 000 episodes, seed 1, trained on exactly the "
         "world of the row.",
         "- 25 realizations per row (the starts and fading of `compare`), the same for every "
         "solver of a table; mean mission time in s over the successful runs [95 % CI], "
         "successes of 25 where fewer.", ""]
if evals:
    last = evals[-1]
    lines += [f"The trainer's own held-out worlds (25, one start each) at the end of the "
              f"`ddpg general` training: {float(last['success_rate']) * 25:.0f}/25 completed.", ""]

goal_rows = []   # (group, K, successes, faster than greedy, faster than aco)
paper_sum = {"ddpg general": 0.0, "ddpg per-world": 0.0}
learned = []     # (group, K, paired diff of ddpg+path - path-rule)
fig, axes = plt.subplots(1, len(GROUPS), figsize=(5 * len(GROUPS), 4), sharey=False)
for ax, (folder, title) in zip(axes, GROUPS):
    path = os.path.join(out, folder, "summary.csv")
    if not os.path.exists(path):
        continue
    rows = read_csv(path)
    runs = read_csv(os.path.join(out, folder, "runs.csv"))
    roles = [x for x in ORDER if any(role(r["solver"]) == x for r in rows)]
    ks = sorted({int(r["K"]) for r in rows})
    lines += [f"## {title[0].upper() + title[1:]}", "",
              "| K | " + " | ".join(roles) + " | ddpg+path - path-rule (paired, 95 % CI) |",
              "| --- |" + " --- |" * (len(roles) + 1)]
    by = {(int(r["K"]), role(r["solver"])): r for r in rows}
    for k in ks:
        cells = []
        for x in roles:
            r = by.get((k, x))
            if r is None:
                cells.append("-")
                continue
            n, ok = int(r["runs"]), int(r["successes"])
            c = "-" if ok == 0 else (f"{fnum(r['mission_time_mean_s']):.1f} "
                                     f"[{fnum(r['mission_time_ci_lo_s']):.1f}, {fnum(r['mission_time_ci_hi_s']):.1f}]")
            if ok < n:
                c += f" ({ok}/{n})"
            cells.append(c)
        p = paired(runs, "ddpg+path", "path-rule", k)
        cells.append("-" if p is None else f"{p[0]:+.1f} [{p[1]:+.1f}, {p[2]:+.1f}] (n = {p[3]})")
        if p is not None:
            learned.append((folder, k, p))
        lines.append(f"| {k} | " + " | ".join(cells) + " |")
        g = by.get((k, "ddpg general"))
        if g is not None:
            tg = fnum(g["mission_time_mean_s"])
            fast = {b: (k, b) in by and tg < fnum(by[(k, b)]["mission_time_mean_s"]) for b in ("greedy", "aco")}
            goal_rows.append((folder, k, int(g["successes"]), fast["greedy"], fast["aco"]))
            if folder == "paper-seed1" and (k, "ddpg per-world") in by:
                paper_sum["ddpg general"] += tg
                paper_sum["ddpg per-world"] += fnum(by[(k, "ddpg per-world")]["mission_time_mean_s"])
    lines.append("")
    for x in roles:
        rr = sorted((r for r in rows if role(r["solver"]) == x and int(r["successes"]) > 0), key=lambda r: int(r["K"]))
        xs = [int(r["K"]) for r in rr]
        ys = [fnum(r["mission_time_mean_s"]) for r in rr]
        lo = [fnum(r["mission_time_mean_s"]) - fnum(r["mission_time_ci_lo_s"]) for r in rr]
        hi = [fnum(r["mission_time_ci_hi_s"]) - fnum(r["mission_time_mean_s"]) for r in rr]
        style = "-o" if x.startswith("ddpg") else ("-.^" if x == "path-rule" else "--s")
        ax.errorbar(xs, ys, yerr=[lo, hi], fmt=style, capsize=3, label=x, lw=2 if x == "ddpg general" else 1)
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("number of GTs K")
    ax.set_ylabel("mean mission time (s)")
    ax.grid(alpha=0.3)
    ax.set_xticks(sorted({int(r["K"]) for r in rows}))
fig.legend(*axes[0].get_legend_handles_labels(), loc="lower center", ncol=len(ORDER), fontsize=8)

# What the tables say, derived from them.
n_ok = sum(1 for r in goal_rows if r[2] >= 24)
n_greedy = sum(1 for r in goal_rows if r[3])
n_aco = sum(1 for r in goal_rows if r[4])
ratio = paper_sum["ddpg general"] / paper_sum["ddpg per-world"] if paper_sum["ddpg per-world"] else math.nan
lines += ["## What the tables say", "",
          f"- `ddpg general` (planner-free) completes at least 24 of 25 on {n_ok} of {len(goal_rows)} "
          f"worlds; it is faster than greedy on {n_greedy} and faster than aco on {n_aco} of them, and "
          f"flies {ratio:.3f} x the per-world actors' time summed over the paper's seven worlds."]
wins = [(g, k, p) for g, k, p in learned if p[2] < 0]
losses = [(g, k, p) for g, k, p in learned if p[1] > 0]
lines += [f"- `ddpg+path` against its rule `path-rule` (paired over the realizations both completed): "
          f"faster with a 95 % interval below 0 on {len(wins)} of {len(learned)} worlds"
          + (" (" + ", ".join(f"{g} K = {k}: {p[0]:+.1f} s" for g, k, p in wins) + ")" if wins else "")
          + f", slower with an interval above 0 on {len(losses)}"
          + (" (" + ", ".join(f"{g} K = {k}: {p[0]:+.1f} s" for g, k, p in losses) + ")" if losses else "")
          + "; elsewhere the interval holds 0. The hybrid counts as learned only where it is faster.", ""]
try:
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
except OSError:
    commit = "?"
fig.suptitle("General DDPG actors on worlds they never trained on, against per-world actors, the rule and planners", fontsize=10)
fig.text(0.01, 0.005, f"commit {commit}; {os.environ.get('CMDLINE', 'scripts/general')}; 25 realizations per point",
         fontsize=7, color="0.4")
fig.tight_layout(rect=(0, 0.08, 1, 0.95))
fig.savefig(os.path.join(out, "fig_general.png"), dpi=120)  # PNG only: the tracked tree stays small
lines += ["![General actors against per-world actors, the rule and planners](fig_general.png)", ""]
open(os.path.join(out, "README.md"), "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
