#!/usr/bin/python3
"""Writes DIR/README.md from DIR/log.csv (scripts/ablation): what each change of the default
DDPG profile does, when it alone is taken back, and the spread of the full profile over seeds.
Derived from the data, never typed by hand.

usage: ablation_table.py DIR
"""
import csv
import json
import math
import os
import statistics as st
import sys


def full_from_results(k):
    """The full profile's seed-1 run at K: the training and comparison of results/."""
    summ, runs = "results/compare/summary.csv", "results/compare/runs.csv"
    tr = f"results/train/K{k}/train.csv"
    if not (os.path.exists(summ) and os.path.exists(tr)):
        return None
    r = next((x for x in csv.DictReader(open(summ)) if x["K"] == k and x["solver"].split(":")[0] == "ddpg"
              and "profile=paper" not in x["solver"]), None)
    if r is None:
        return None
    sv = [int(x["served"]) for x in csv.DictReader(open(runs)) if x["K"] == k and x["solver"] == r["solver"]]
    t = list(csv.DictReader(open(tr)))
    mt = r["mission_time_mean_s"]
    return dict(name="seed", K=k, episodes=str(len(t)), seed="1", options="",
                train_min=f"{float(t[-1]['wall_s']) / 60:.2f}", success=f"{r['successes']}/{r['runs']}",
                mission_time_s=f"{float(mt):.1f}" if mt else "nan", served=f"{st.mean(sv):.2f}" if sv else "")


def main():
    d = sys.argv[1]
    rows = list(csv.DictReader(open(os.path.join(d, "log.csv"))))
    L = ["# DDPG ablation\n",
         "Written by `scripts/ablation` (through `scripts/ablation_table.py`); do not edit by hand.\n",
         "Each row trains the default profile (`ddpg`, options in `tdctm solvers`), or the same "
         "with one of its changes beyond the paper taken back to the paper's value (`state=paper` "
         "also drops the stall feature, which that state does not have), for the same "
         "number of episodes (fewer than the profile's own, to fit the machine; the paper profile's "
         "row is its own training of results/, with its episode count), seed 1, then evaluates the noise-free actor on the 25 realizations of "
         "`tdctm compare` (the starts and fading every solver meets). Mission time is the mean "
         "over the successful runs; GTs served is the mean over all 25. Training minutes are "
         "wall time on this 2-core machine with two or three runs side by side (one core each at "
         "best), so compare them only roughly.\n"]
    paper_row = None
    pc = "results/compare-paper/summary.csv"
    if os.path.exists(pc):
        for r in csv.DictReader(open(pc)):
            if "profile=paper" in r["solver"]:
                paper_row = r
    kb = [r for r in rows if r["name"] == "keep_best_true"]
    rows = [r for r in rows if r["name"] not in ("keep_best_true", "keep_best_false")]
    ks = list(dict.fromkeys(r["K"] for r in rows if r["name"] != "seed"))
    L.append("| taken back | K | episodes | missions completed | GTs served | mission time (s) | training (min) |")
    L.append("| --- | --- | --- | --- | --- | --- | --- |")
    for k in ks:
        if paper_row and paper_row["K"] == k:
            tr = f"results/train/K{k}-paper/train.csv"
            mins, peps = "", "?"
            if os.path.exists(tr):
                t = list(csv.DictReader(open(tr)))
                if t:
                    mins = f"{float(t[-1]['wall_s']) / 60:.1f}"
                    peps = str(len(t))
            served = ""
            runs = "results/compare-paper/runs.csv"
            if os.path.exists(runs):
                sv = [int(x["served"]) for x in csv.DictReader(open(runs)) if x["solver"] == paper_row["solver"]]
                served = f"{st.mean(sv):.1f}" if sv else ""
            mt = paper_row["mission_time_mean_s"]
            L.append(f"| everything (profile=paper, Algorithm 1; its wall time includes time it was paused) | {k} | {peps} | "
                     f"{paper_row['successes']}/{paper_row['runs']} | {served} | "
                     f"{float(mt):.1f} | {mins} |" if mt else
                     f"| everything (profile=paper, Algorithm 1; its wall time includes time it was paused) | {k} | {peps} | "
                     f"{paper_row['successes']}/{paper_row['runs']} | {served} | - | {mins} |")
        for r in rows:
            if r["K"] != k or r["seed"] != "1" or r["name"] == "seed":
                continue
            label = "nothing (the full default profile)" if r["name"] == "full" else f"`{r['options']}`"
            mt = r["mission_time_s"]
            L.append(f"| {label} | {k} | {r['episodes']} | {r['success']} | {r['served']} | "
                     f"{mt if mt != 'nan' else '-'} | {r['train_min']} |")
    L.append("")
    if kb:
        L.append("## keep_best: the kept actor against the last one of the same training\n")
        L.append("The training is the same either way (evaluations touch no random stream); "
                 "`keep_best` only chooses which actor ships. The kept actor comes from the "
                 "training's checkpoint, the last one is the actor of `results/`. Both on the 25 "
                 "realizations of `compare`.\n")
        L.append("| K | last actor (the default, results/): completed, mission time (s) | kept actor (keep_best): completed, mission time (s) |")
        L.append("| --- | --- | --- |")
        for r in sorted(kb, key=lambda r: int(r["K"])):
            f = full_from_results(r["K"])
            kept = f"{f['success']}, {f['mission_time_s']}" if f else "-"
            L.append(f"| {r['K']} | {kept} | {r['success']}, {r['mission_time_s']} |")
        L.append("")
    full = [r for r in rows if r["name"] == "seed" and r["K"] == ks[0]]
    first = full_from_results(ks[0])
    if full and first:
        full.insert(0, first)
        seeds_note = ("Seed 1 is the training of `results/` (its row in `results/compare/`); the "
                      "others differ only in the training seed (initialisation, noise, starts).\n")
    else:
        # No full-length seeds: the spread of the ablation's own full-profile runs.
        full = [r for r in rows if r["name"] == "full" and r["K"] == ks[0]]
        seeds_note = ("At the ablation's episode count, not the profile's 8000 (time did not allow "
                      "three full-length trainings); the runs differ only in the training seed "
                      "(initialisation, noise, training starts).\n")
    if len(full) > 1:
        L.append(f"## The full profile over seeds, K = {ks[0]}, {full[0]['episodes']} episodes\n")
        L.append(seeds_note)
        L.append("| seed | missions completed | GTs served | mission time (s) | training (min) |")
        L.append("| --- | --- | --- | --- | --- |")
        for r in sorted(full, key=lambda r: int(r["seed"])):
            L.append(f"| {r['seed']} | {r['success']} | {r['served']} | {r['mission_time_s']} | {r['train_min']} |")
        succ = [int(r["success"].split("/")[0]) for r in full]
        times = [float(r["mission_time_s"]) for r in full if r["mission_time_s"] != "nan"]
        L.append("")
        L.append(f"Over {len(full)} seeds: missions completed {min(succ)} to {max(succ)} of 25 "
                 f"(mean {st.mean(succ):.1f}); mean mission time "
                 + (f"{min(times):.1f} to {max(times):.1f} s (mean {st.mean(times):.1f}, "
                    f"standard deviation {st.stdev(times):.1f})." if len(times) > 1 else "n/a."))
        L.append("")
    L.append("Every run's folder (`NAME/K*-s*/`) holds its train.csv, eval.csv, meta.json (the exact "
             "command) and the compare tables; `log.csv` has one line per run.")
    open(os.path.join(d, "README.md"), "w").write("\n".join(L) + "\n")
    print(f"wrote {os.path.join(d, 'README.md')}")


if __name__ == "__main__":
    main()
