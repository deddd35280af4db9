#!/usr/bin/python3
"""OUT/README.md, OUT/fig_belief*.png, OUT/runs.csv and OUT/meta.json from the comparisons of
scripts/belief.

  scripts/belief_report.py WORK OUT

WORK holds the comparison folders K<k>/{drop,none,gt}/ (runs.csv, meta.json; under out/).
OUT/runs.csv keeps the columns the tables need of every run, OUT/meta.json where they came
from; with no folders in WORK the tables are drawn again from OUT/runs.csv alone. Per K: a table of every solver at every belief
(successes, mean mission time [95 % CI] over the successful runs), the planning time of
`ompl` per realization (its plan and every replan during the flight), and the paired
difference of the learned row (`ddpg`) against the best planner at each belief, over the
realizations both completed; then statements read from those numbers.
"""
import csv
import glob
import gzip
import json
import math
import os
import re
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

work, out = sys.argv[1], sys.argv[2]
KEEP = ["scenario", "scenario_hash", "K", "solver", "realization", "success", "mission_time_s",
        "steps", "served", "plan_s", "act_s", "belief", "belief_hash"]
SOLVERS = ["ddpg", "ompl", "aco", "greedy", "scan"]
PLANNERS = ["ompl", "aco", "greedy", "scan"]
# The belief levels, in table order: (key, label, axis, x on that axis).
LEVELS = [("truth", "truth", "map", 0), ("drop=0.1", "10 % of buildings missing", "map", 1),
          ("drop=0.25", "25 % missing", "map", 2), ("drop=0.5", "50 % missing", "map", 3),
          ("map=none", "no map", "map", 4), ("gt_sigma_m=10", "GTs +-10 m", "gt", 10),
          ("gt_sigma_m=25", "GTs +-25 m", "gt", 25), ("gt_sigma_m=50", "GTs +-50 m", "gt", 50)]
T975 = [12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179,
        2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064,
        2.060, 2.056, 2.052, 2.048, 2.045, 2.042]


def t975(df):
    return T975[df - 1] if df <= len(T975) else 1.96


def fnum(s):
    return float(s) if s not in ("", None) else math.nan


def level_of(scenario):
    m = re.search(r"belief\.([a-z_]+)=([^,]+)", scenario)
    if not m:
        return "truth"
    key, value = m.group(1), m.group(2)
    if key == "drop" and float(value) == 0:
        return "truth"
    if key == "gt_sigma_m" and float(value) == 0:
        return "truth"
    return f"{key}={value}"


def mean_ci(xs):
    n = len(xs)
    if n == 0:
        return math.nan, math.nan, math.nan
    m = sum(xs) / n
    if n < 2:
        return m, math.nan, math.nan
    sd = math.sqrt(sum((x - m) ** 2 for x in xs) / (n - 1))
    h = t975(n - 1) * sd / math.sqrt(n)
    return m, m - h, m + h


def opened(path):
    return gzip.open(path, "rt", newline="") if path.endswith(".gz") else open(path, newline="")


# OUT/runs.csv keeps times to the microsecond and planning times to 0.1 ms (the tables print
# tenths of a second; the file is half the size of full doubles).
ROUND = {"mission_time_s": 6, "plan_s": 4, "act_s": 4}


def short(col, v):
    if col not in ROUND or v in ("", None):
        return v
    try:
        return f"{float(v):.{ROUND[col]}f}"
    except ValueError:
        return v


runs = {}  # (K, level, solver) -> {realization: row}
paths = sorted(glob.glob(os.path.join(work, "K*", "*", "runs.csv*")))
fresh = bool(paths)
if not fresh:
    paths = [os.path.join(out, "runs.csv")]
kept = []
for path in paths:
    with opened(path) as f:
        for r in csv.DictReader(f):
            name = r["solver"].split(":")[0]
            if name not in SOLVERS:
                continue
            key = (int(r["K"]), level_of(r["scenario"]), name)
            runs.setdefault(key, {})[r["realization"]] = r
            kept.append({c: short(c, r[c]) for c in KEEP})
ks = sorted({k for k, _, _ in runs})
levels = [lv for lv in LEVELS if any((k, lv[0], s) in runs for k in ks for s in SOLVERS)]


def stats(k, lv, s):
    rs = runs.get((k, lv, s), {})
    ok = [fnum(r["mission_time_s"]) for r in rs.values() if r["success"] == "1"]
    m, lo, hi = mean_ci(ok)
    return {"runs": len(rs), "ok": len(ok), "mean": m, "lo": lo, "hi": hi}


def cell(st):
    if st["runs"] == 0:
        return "-"
    if st["ok"] == 0:
        return f"- (0/{st['runs']})"
    text = f"{st['mean']:.1f} [{st['lo']:.1f}, {st['hi']:.1f}]"
    return text + ("" if st["ok"] == st["runs"] else f" ({st['ok']}/{st['runs']})")


def paired(k, lv, a, b):
    ra, rb = runs.get((k, lv, a), {}), runs.get((k, lv, b), {})
    d = [fnum(ra[x]["mission_time_s"]) - fnum(rb[x]["mission_time_s"]) for x in ra
         if x in rb and ra[x]["success"] == "1" and rb[x]["success"] == "1"]
    m, lo, hi = mean_ci(d)
    return {"n": len(d), "mean": m, "lo": lo, "hi": hi}


def best_planner(k, lv):
    """The planner of least mean among those completing at least 24 of 25 (else the most)."""
    cand = []
    for s in PLANNERS:
        st = stats(k, lv, s)
        if st["runs"]:
            cand.append((-(st["ok"] >= 0.96 * st["runs"]), st["mean"], s))
    return min(cand)[2] if cand else None


def plan_time(k, lv):
    """ompl's planning time per realization: its plan before the flight and every replan during
    it (plan_s + act_s of each run, s): mean and max."""
    rs = runs.get((k, lv, "ompl"), {})
    t = [fnum(r["plan_s"]) + fnum(r["act_s"]) for r in rs.values()]
    return (sum(t) / len(t), max(t)) if t else (math.nan, math.nan)


os.makedirs(out, exist_ok=True)
if fresh:
    with open(os.path.join(out, "runs.csv"), "w", newline="") as f:
        wr = csv.DictWriter(f, fieldnames=KEEP)
        wr.writeheader()
        wr.writerows(kept)
    # Where the runs came from: each comparison's command, commit and scenario hashes.
    prov = {"command": os.environ.get("CMDLINE", "scripts/belief"), "comparisons": []}
    for mp in sorted(glob.glob(os.path.join(work, "K*", "*", "meta.json*"))):
        with opened(mp) as f:
            m = json.load(f)
        prov["comparisons"].append({
            "folder": os.path.relpath(os.path.dirname(mp), work),
            "command": m.get("command"), "git_commit": m.get("git_commit"),
            "tdctm_version": m.get("tdctm_version"), "realizations": m.get("realizations"),
            "scenarios": [{k: sc.get(k) for k in ("label", "scenario_hash", "world_hash", "belief",
                                                  "belief_hash") if k in sc}
                          for sc in m.get("scenarios", [])]})
    with open(os.path.join(out, "meta.json"), "w") as f:
        json.dump(prov, f, indent=1)
with open(os.path.join(out, "meta.json")) as f:
    prov = json.load(f)
meta = prov["comparisons"][0] if prov.get("comparisons") else {}
lines = ["# What each solver is told, and what that knowledge is worth", "",
         "<!-- written by scripts/belief_report.py from the runs.csv files below; do not edit by hand -->",
         "",
         f"`{prov.get('command', 'scripts/belief')}` (tdctm commit "
         f"{str(meta.get('git_commit', '?'))[:12]}): the paper's city, Rician fading, every solver planning on "
         "what it is told and every run flown and scored in the truth (docs/model.md section 10). "
         "`ddpg` flies the per-world actor in the truth, the planner-free general actor under "
         "the map beliefs (the per-world actor belongs to the true world), and the general actor "
         "trained under GT position errors (`ddpg:profile=general:gt_noise_m=50`, its network "
         "alone deciding from the believed positions) when told GT positions with an error. "
         "`ompl` plans with the line-of-sight probability of the city generator's statistics "
         "when told no map, with the GT positions' stated accuracy as slack, searches for a GT "
         "that slept where its model said it would wake, and replans more lightly when its "
         "model is stated or found inexact (`replan_effort=adaptive`, docs/planners.md); `aco`, "
         "`greedy` and `scan` read no map, and their follower searches around a GT that stays "
         "asleep overhead.", ""]
statements = []
for k in ks:
    lines += [f"## K = {k}", "",
              "Mean mission time in s [95 % CI] over the successful runs (successes where fewer "
              "than all); `ompl` planning: its plan and replans per realization, mean (max) s; "
              "`ddpg` - best planner: paired over the realizations both completed, mean [95 % CI].",
              "", "| belief | " + " | ".join(SOLVERS) + " | ompl planning s | best planner | "
              "ddpg - best planner |",
              "| --- |" + " --- |" * (len(SOLVERS) + 3)]
    crossings, planning = [], []
    for key, label, _, _ in levels:
        row = [label] + [cell(stats(k, key, s)) for s in SOLVERS]
        pm, px = plan_time(k, key)
        row.append(f"{pm:.2f} ({px:.2f})" if not math.isnan(pm) else "-")
        planning.append(px)
        bp = best_planner(k, key)
        row.append(f"`{bp}`" if bp else "-")
        d = paired(k, key, "ddpg", bp) if bp else None
        if d and d["n"] >= 2:
            row.append(f"{d['mean']:+.1f} [{d['lo']:+.1f}, {d['hi']:+.1f}] (n = {d['n']})")
            if d["hi"] < 0:
                crossings.append((label, bp, d))
        else:
            row.append("-")
        lines.append("| " + " | ".join(row) + " |")
    lines.append("")
    # Statements from the table.
    worst = {}
    for s in SOLVERS:
        sts = [(stats(k, key, s), label) for key, label, _, _ in levels]
        sts = [(st, lab) for st, lab in sts if st["runs"]]
        if sts:
            st, lab = min(sts, key=lambda x: x[0]["ok"] / x[0]["runs"])
            worst[s] = (st["ok"], st["runs"], lab)
    full = [s for s in SOLVERS if s in worst and worst[s][0] >= 0.96 * worst[s][1]]
    short = [s for s in SOLVERS if s in worst and s not in full]
    text = f"At K = {k}, " + (", ".join(f"`{s}`" for s in full) or "no solver") + \
        " complete at least 24 of 25 at every belief"
    if short:
        text += "; " + ", ".join(f"`{s}` falls to {worst[s][0]}/{worst[s][1]} ({worst[s][2]})"
                                 for s in short)
    statements.append(text + ".")
    t_truth, t_none = stats(k, "truth", "ompl"), stats(k, "map=none", "ompl")
    if t_truth["ok"] and t_none["ok"]:
        statements.append(
            f"Told no map, `ompl` completes {t_none['ok']}/{t_none['runs']} in "
            f"{t_none['mean']:.1f} s, {t_none['mean'] / t_truth['mean']:.2f} x its "
            f"{t_truth['mean']:.1f} s with the true map.")
    best = {label: best_planner(k, key) for key, label, _, _ in levels}
    other = [(label, bp) for label, bp in best.items() if bp and bp != "ompl"]
    if other:
        statements.append(
            f"The best planner at K = {k} is `ompl` at every belief but "
            + ", ".join(f"{lab} (`{bp}`)" for lab, bp in other) + ".")
    if crossings:
        statements.append(
            "The learned row `ddpg` is faster than the best planner, with a paired 95 % interval "
            "below 0, at: " + "; ".join(f"{lab} (against `{bp}`: {d['mean']:+.1f} s "
                                          f"[{d['lo']:+.1f}, {d['hi']:+.1f}], n = {d['n']})"
                                          for lab, bp, d in crossings) + ".")
    else:
        # The closest paired difference among the beliefs where both rows completed at least
        # 20 realizations (a difference over a handful says little).
        diffs = [(paired(k, key, "ddpg", best[label]), label) for key, label, _, _ in levels
                 if best[label]]
        diffs = [(d, lab) for d, lab in diffs if d["n"] >= 20]
        if diffs:
            d, lab = min(diffs, key=lambda x: x[0]["mean"])
            statements.append(
                f"No crossover at K = {k}: at no belief of these ranges is the learned row "
                f"`ddpg` faster than the best planner with a paired 95 % interval below 0; of the "
                f"beliefs where both complete at least 20 realizations it comes closest at {lab} "
                f"({d['mean']:+.1f} s [{d['lo']:+.1f}, {d['hi']:+.1f}] against `{best[lab]}`, "
                f"n = {d['n']}).")
    px = [p for p in planning if not math.isnan(p)]
    if px:
        statements.append(f"`ompl` plans and replans in at most {max(px):.2f} s per realization at "
                          f"K = {k} under every belief.")

    # The figure: mean time and success against each error axis, one line per solver.
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex="col")
    for col, axis in enumerate(("map", "gt")):
        lv = [x for x in levels if x[2] == axis or x[0] == "truth"]
        xs = list(range(len(lv))) if axis == "map" else [x[3] for x in lv]
        for s in SOLVERS:
            st = [stats(k, key, s) for key, _, _, _ in lv]
            if not any(x["runs"] for x in st):
                continue
            m = [x["mean"] for x in st]
            err = [[x["mean"] - x["lo"] if x["ok"] > 1 else 0 for x in st],
                   [x["hi"] - x["mean"] if x["ok"] > 1 else 0 for x in st]]
            axes[0][col].errorbar(xs, m, yerr=err, marker="o", capsize=3, label=s)
            axes[1][col].plot(xs, [x["ok"] / x["runs"] if x["runs"] else math.nan for x in st],
                              marker="o", label=s)
        axes[0][col].set_ylabel("mean mission time (s), 95 % CI")
        axes[1][col].set_ylabel("success rate")
        axes[1][col].set_ylim(-0.02, 1.05)
        if axis == "map":
            axes[1][col].set_xticks(xs)
            axes[1][col].set_xticklabels(["truth", "drop 0.1", "drop 0.25", "drop 0.5", "no map"][:len(xs)])
            axes[0][col].set_title(f"map errors, K = {k}")
        else:
            axes[1][col].set_xticks(xs)
            axes[1][col].set_xlabel("GT position error sigma per axis (m)")
            axes[0][col].set_title(f"GT position errors, K = {k}")
        for a in (axes[0][col], axes[1][col]):
            a.grid(alpha=0.3)
    axes[0][0].legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    stem = "fig_belief" if k == (25 if 25 in ks else ks[0]) else f"fig_belief_K{k}"
    fig.savefig(os.path.join(out, f"{stem}.png"), dpi=90)
    plt.close(fig)
    lines += [f"![mission time and success against each error, K = {k}]({stem}.png)", ""]

lines += ["## What the tables say", ""] + [f"- {s}" for s in statements] + [""]
with open(os.path.join(out, "README.md"), "w") as f:
    f.write("\n".join(lines))
