#!/usr/bin/python3
"""Writes OUT/README.md for a scripts/reproduce output folder: what was run, the paper's
claims beside ours, every solver's numbers, the figures, and statements derived from the data
(never typed by hand, so that regenerating the folder regenerates them).

usage: results_readme.py OUT
"""
import csv
import json
import math
import os
import sys


def num(s):
    try:
        return float(s)
    except (TypeError, ValueError):
        return math.nan


def main():
    out = sys.argv[1]
    meta = json.load(open(os.path.join(out, "meta.json")))
    rows = list(csv.DictReader(open(os.path.join(out, "compare", "summary.csv"))))
    base = lambda r: r["solver"].split(":")[0]
    ks = sorted({int(r["K"]) for r in rows})
    full = [10, 15, 20, 25, 30, 35, 40]
    L = []
    L.append("# Reproduction of DRL-TDCTM: results\n")
    L.append("Written by `scripts/reproduce` (through `scripts/results_readme.py`); do not edit by "
             "hand: run the command below again.\n")
    L.append("## What was run\n")
    L.append(f"- Command: `{meta['command']}`")
    L.append(f"- Commit: `{meta['commit']}`" + (" (with uncommitted changes)" if meta.get("dirty") else ""))
    L.append(f"- Machine: {meta['machine']['cpu']}, {meta['machine']['cores']} cores; finished "
             f"{meta['finished_utc']}")
    L.append(f"- K: {', '.join(map(str, ks))}" +
             ("" if ks == full else f" (a partial run: the paper's Fig. 3(a) has K = {', '.join(map(str, full))})"))
    ep = meta["ddpg_episodes_per_K"]
    L.append(f"- DDPG (`ddpg`, the default profile `tdctm`; its options beyond the paper are listed by "
             f"`tdctm solvers` and in docs/ddpg.md): {ep} training episodes per K" +
             (" (the paper's 8000)" if ep == 8000 else " (**fewer than the paper's 8000**)") +
             (f"; more options: `{meta['ddpg_options_beyond_paper']}`"
              if meta["ddpg_options_beyond_paper"] else ""))
    if meta.get("paper_profile_K"):
        L.append(f"- The paper's Algorithm 1 exactly (`ddpg:profile=paper`): trained "
                 f"{meta.get('paper_profile_episodes')} episodes at K = "
                 f"{', '.join(map(str, meta['paper_profile_K']))}, compared in `compare-paper/`")
    L.append(f"- Realizations per K: {meta['realizations']} (start position and fading seed), the same "
             "for every solver\n")
    L.append("## The paper's claims and ours\n")
    L.append(open(os.path.join(out, "paper_vs_ours.md")).read().strip() + "\n")
    # Fig. 3(a) as a table: one row per K, one column per solver.
    runs = list(csv.DictReader(open(os.path.join(out, "compare", "runs.csv"))))
    # Columns by full solver spec (two option sets of one solver are two columns), labelled by
    # the bare name where it is unique.
    solvers = list(dict.fromkeys(r["solver"] for r in rows))
    label = lambda so: so.split(":")[0] if sum(o.split(":")[0] == so.split(":")[0] for o in solvers) == 1 else so
    L.append("## Mission time against K (Fig. 3(a) as a table)\n")
    L.append("Mean mission time in s over successful runs [95 % CI]; where a solver completed no "
             "mission, the mean number of GTs it served instead.\n")
    L.append("| K | " + " | ".join(label(so) for so in solvers) + " |")
    L.append("| --- |" + " --- |" * len(solvers))
    for k in ks:
        cells = []
        for so in solvers:
            r = next((r for r in rows if int(r["K"]) == k and r["solver"] == so), None)
            if r is None:
                cells.append("")
                continue
            m = num(r["mission_time_mean_s"])
            if not math.isnan(m):
                c = f"{m:.1f} [{num(r['mission_time_ci_lo_s']):.1f}, {num(r['mission_time_ci_hi_s']):.1f}]"
                if num(r["success_rate"]) < 1:
                    c += f" ({r['successes']}/{r['runs']} succeeded)"
            else:
                served = [num(x["served"]) for x in runs if int(x["K"]) == k and x["solver"] == so]
                c = (f"0/{r['runs']} succeeded; served {sum(served) / len(served):.1f} of {k}"
                     if served else f"0/{r['runs']} succeeded")
            cells.append(c)
        L.append(f"| {k} | " + " | ".join(cells) + " |")
    L.append("")
    L.append("## What the data say\n")
    for k in ks:
        at = {base(r): r for r in rows if int(r["K"]) == k}
        ok = {s: r for s, r in at.items() if num(r["success_rate"]) == 1.0}
        if ok:
            best = min(ok, key=lambda s: num(ok[s]["mission_time_mean_s"]))
            L.append(f"- K = {k}: the fastest solver that completed every mission is **{best}** "
                     f"({num(ok[best]['mission_time_mean_s']):.1f} s mean).")
        d = at.get("ddpg")
        if d and "aco" in at and "greedy" in at and num(d["success_rate"]) > 0:
            dt, at_, gt = (num(x["mission_time_mean_s"]) for x in (d, at["aco"], at["greedy"]))
            L.append(f"- K = {k}: DDPG completed {d['successes']}/{d['runs']} missions, {dt:.1f} s mean "
                     f"over them; {'below' if dt < at_ else 'above'} ACO ({at_:.1f} s) and "
                     f"{'below' if dt < gt else 'above'} greedy ({gt:.1f} s).")
        elif d:
            sr = num(d["success_rate"])
            if sr == 0:
                L.append(f"- K = {k}: DDPG completed no mission in {d['runs']} realizations "
                         f"(Wilson 95 % CI of the success rate [{num(d['success_ci_lo']):.2f}, "
                         f"{num(d['success_ci_hi']):.2f}]), where the paper reports all GTs served; "
                         "see the training curve (fig_training) and docs/ddpg.md.")
            else:
                L.append(f"- K = {k}: DDPG success rate {sr:.2f}, mean mission time "
                         f"{num(d['mission_time_mean_s']):.1f} s over its successful runs.")
        if "scan" in at and "aco" in at:
            L.append(f"- K = {k}: Scan minus ACO is {num(at['scan']['mission_time_mean_s']) - num(at['aco']['mission_time_mean_s']):.1f} s"
                     + (" (the paper implies 211.2 s at K = 25: 291.5 - 80.3)." if k == 25 else "."))
    L.append("")
    if os.path.exists(os.path.join(out, "compare-paper", "summary.md")):
        L.append("## The paper's Algorithm 1 (`ddpg:profile=paper`) beside the default profile\n")
        L.append("The same realizations; `compare-paper/` holds its runs and trajectories.\n")
        L.append(open(os.path.join(out, "compare-paper", "summary.md")).read().strip() + "\n")
    if os.path.exists(os.path.join(out, "ablation", "README.md")):
        L.append("## Ablation and seeds (`scripts/ablation`)\n")
        txt = open(os.path.join(out, "ablation", "README.md")).read().strip().split("\n", 1)[1]
        L.append(txt.replace("](", "](ablation/") + "\n")
    L.append("## Every solver\n")
    L.append(open(os.path.join(out, "compare", "summary.md")).read().strip() + "\n")
    L.append("## Figures\n")
    for f, what in [("fig_trajectories_2d", "Fig. 2: trajectories from above (GTs coloured by when they were served)"),
                    ("fig_trajectories_3d", "Fig. 2: trajectories in 3D"),
                    ("fig_mission_time", "Fig. 3(a): mean mission time against K, 95 % confidence bars"),
                    ("fig_training", "Fig. 3(b), as curves a reader can judge: share of training episodes completed and of GTs served against episodes and wall time, and the noise-free evaluation on fixed held-out starts, per K (and the paper profile)"),
                    ("fig_served", "share of GTs served against K, every run (failed missions too)"),
                    ("fig_success", "success rates, Wilson 95 % intervals"),
                    ("fig_energy", "mission energy against K, successful runs")]:
        if os.path.exists(os.path.join(out, "compare", f + ".png")):
            svg = os.path.exists(os.path.join(out, "compare", f + ".svg"))
            L.append(f"- {what}: [PNG](compare/{f}.png)" + (f", [SVG](compare/{f}.svg)" if svg else ""))
    L.append("\nTables: `compare/summary.csv` and `compare/runs.csv` (one row per solver and "
             "realization); training logs: `train/K*/train.csv.gz` (one row per episode), "
             "`train/K*/eval.csv`; `compare/results.sqlite` and `compare/trajectories/` are written "
             "by `scripts/reproduce` but not kept in git (the figures are made from them); actors: `models/` (used by `tdctm compare --solvers ddpg` when "
             "the scenario's world hash matches).")
    open(os.path.join(out, "README.md"), "w").write("\n".join(L) + "\n")
    print(f"wrote {os.path.join(out, 'README.md')}")


if __name__ == "__main__":
    main()
