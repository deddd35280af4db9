#!/usr/bin/python3
"""results/general/README.md and fig_general.{png,svg} from the comparisons of scripts/general.

  scripts/general_report.py OUT TRAIN_DIR ACTOR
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

out, train_dir, actor = sys.argv[1:4]
GROUPS = [("paper-seed1", "the paper's worlds (city seed 1, GT seed 1)"),
          ("paper-seed101", "paper city, city seed 101, GT seed 101"),
          ("urban-seed101", "urban city, city seed 101, GT seed 101")]


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def fnum(s):
    return float(s) if s not in ("", None) else math.nan


def role(solver):
    """The row's name in the tables: the general actor, the per-world actor, or the planner."""
    name = solver.split(":")[0]
    if name == "ddpg":
        return "ddpg per-world" if "models_dir=" in solver else "ddpg general"
    return name


ORDER = ["ddpg general", "ddpg per-world", "ompl", "aco", "greedy"]
meta_train = json.load(open(os.path.join(train_dir, "meta.json")))
train = read_csv(os.path.join(train_dir, "train.csv"))
evals = read_csv(os.path.join(train_dir, "eval.csv"))
solver_names = {r["solver"] for g, _ in GROUPS for r in read_csv(os.path.join(out, g, "summary.csv"))}
lines = ["# One policy for unseen worlds (issue 17)", "",
         "Written by `scripts/general` (through `scripts/general_report.py`); do not edit by hand.", ""]
lines += [f"- Command: `{os.environ.get('CMDLINE', 'scripts/general')}`",
          f"- General actor: `{actor}` ({len(train)} training episodes, "
          f"{float(train[-1]['wall_s']) / 60:.1f} min of training wall time on this 2-core machine, "
          "one core; `results/train/general/` holds its curves)",
          "- Trained on: a fresh world per episode, the paper's or the urban city generator, K drawn "
          "in [10, 40], city and GT seeds drawn with bit 62 set (so never seed 1 or 101); "
          "the default profile's state, action, reward and shaping, with `path=true` (the "
          "unserved GTs listed in the order of a short open path from the UAV), `approach=true` (each "
          "listed GT's approach point, a spot in its wake range that sees it on the city map), "
          "`lookahead=true` (that spot chosen on the way to the next listed GT), `rotate=true` (the GTs and the action in the frame turned toward the path's first "
          "GT's approach point), `stay_inside=true` "
          "(a move leaving the flight box is cut back to its face) and `keep_best=true` (the "
          "actor deployed is the one that did best on the trainer's 25 held-out worlds), "
          "training seed 1" + ("; flown with `path_exact=14` (the open path exact, by Held-Karp, "
          "while at most 14 GTs are unserved; the actor was trained with nearest neighbour + 2-opt "
          "paths: README, issue 17)" if any("path_exact=" in f for f in solver_names) else "") +
          ("; and with `path_cover=10` (while at most 10 GTs are unserved, the GTs listed in the "
           "order of the shortest tour over spots that serve them, one spot serving every GT in "
           "its range, and each listed GT's approach point the spot that serves it: README, "
           "issue 17, P8)" if any("path_cover=" in f for f in solver_names) else ""),
          "- Per-world actors: the default profile, 8 000 episodes, seed 1, on exactly the world of "
          "the row (the paper's worlds: issue 12's shipped actors; the fresh worlds: trained by "
          "`scripts/general` into `results/train/perworld-*`)",
          "- Issue 17's goal: at least 24 of 25 completed and a mean mission time within 10 % "
          "of the per-world actor's, with no training for the new world",
          "- Every row below is a world the general actor never flew in training; 25 realizations "
          "(starts and fading of `compare`), the same for every solver of a table.", ""]
if evals:
    last = evals[-1]
    lines.append(f"The trainer's own held-out worlds (25, one start each) at the end: "
                 f"{float(last['success_rate']) * 25:.0f}/25 completed, "
                 f"{float(last['served_mean']):.1f} GTs served per run (mean).")
    lines.append("")

fig, axes = plt.subplots(1, len(GROUPS), figsize=(5 * len(GROUPS), 4), sharey=False)
for ax, (folder, title) in zip(axes, GROUPS):
    path = os.path.join(out, folder, "summary.csv")
    if not os.path.exists(path):
        continue
    rows = [r for r in read_csv(path) if r["solver"] != "lower bound"]
    roles = [x for x in ORDER if any(role(r["solver"]) == x for r in rows)]
    ks = sorted({int(r["K"]) for r in rows})
    lines += [f"## {title[0].upper() + title[1:]}", "",
              "Mean mission time in s over the successful runs [95 % CI] (successes of 25 where fewer):", "",
              "| K | " + " | ".join(roles) + " |", "| --- |" + " --- |" * len(roles)]
    for k in ks:
        cells = []
        for x in roles:
            r = next((r for r in rows if int(r["K"]) == k and role(r["solver"]) == x), None)
            if r is None:
                cells.append("-")
                continue
            n, ok = int(r["runs"]), int(r["successes"])
            t = fnum(r["mission_time_mean_s"])
            c = "-" if ok == 0 else f"{t:.1f} [{fnum(r['mission_time_ci_lo_s']):.1f}, {fnum(r['mission_time_ci_hi_s']):.1f}]"
            if ok < n:
                c += f" ({ok}/{n})"
            cells.append(c)
        lines.append(f"| {k} | " + " | ".join(cells) + " |")
    gen = {int(r["K"]): r for r in rows if role(r["solver"]) == "ddpg general"}
    per = {int(r["K"]): r for r in rows if role(r["solver"]) == "ddpg per-world"}
    if per:
        ratios = [fnum(gen[k]["mission_time_mean_s"]) / fnum(per[k]["mission_time_mean_s"])
                  for k in ks if k in gen and k in per and int(gen[k]["successes"]) and int(per[k]["successes"])]
        if ratios:
            lines += ["", "General actor's mean mission time over the per-world actor's: " +
                      ", ".join(f"K={k}: {fnum(gen[k]['mission_time_mean_s']) / fnum(per[k]['mission_time_mean_s']):.3f}"
                                for k in ks if k in gen and k in per and int(gen[k]["successes"]) and int(per[k]["successes"])) + "."]
        met = [k for k in ks if k in gen and k in per and int(gen[k]["successes"]) >= 24 and int(per[k]["successes"])
               and fnum(gen[k]["mission_time_mean_s"]) <= 1.1 * fnum(per[k]["mission_time_mean_s"])]
        lines += ["", f"Goal (>= 24/25 and within 10 % of the per-world actor) met at {len(met)} of {len(ks)} K"
                  + (": K = " + ", ".join(map(str, met)) if met else "") + "."]
    lines.append("")
    for x in roles:
        rr = sorted((r for r in rows if role(r["solver"]) == x), key=lambda r: int(r["K"]))
        xs = [int(r["K"]) for r in rr if int(r["successes"]) > 0]
        ys = [fnum(r["mission_time_mean_s"]) for r in rr if int(r["successes"]) > 0]
        lo = [fnum(r["mission_time_mean_s"]) - fnum(r["mission_time_ci_lo_s"]) for r in rr if int(r["successes"]) > 0]
        hi = [fnum(r["mission_time_ci_hi_s"]) - fnum(r["mission_time_mean_s"]) for r in rr if int(r["successes"]) > 0]
        style = "-o" if x.startswith("ddpg") else "--s"
        ax.errorbar(xs, ys, yerr=[lo, hi], fmt=style, capsize=3, label=x, lw=2 if x == "ddpg general" else 1)
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("number of GTs K")
    ax.set_ylabel("mean mission time (s)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
try:
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
except OSError:
    commit = "?"
fig.suptitle("The general DDPG actor on worlds it never trained on, against per-world actors and planners", fontsize=10)
fig.text(0.01, 0.005, f"commit {commit}; {os.environ.get('CMDLINE', 'scripts/general')}; 25 realizations per point",
         fontsize=7, color="0.4")
fig.tight_layout(rect=(0, 0.03, 1, 0.95))
for ext in ("png", "svg"):
    fig.savefig(os.path.join(out, f"fig_general.{ext}"), dpi=120)
lines += ["![General actor against per-world actors and planners](fig_general.png)", ""]
open(os.path.join(out, "README.md"), "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
