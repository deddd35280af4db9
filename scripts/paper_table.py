#!/usr/bin/python3
"""The paper's numbers beside ours, from a reproduce output folder (Markdown on stdout).

usage: paper_table.py OUT EPISODES [DDPG_OPTIONS [PAPER_PROFILE_EPISODES]]
"""
import csv
import math
import os
import sys


def read(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def num(s):
    return float(s) if s not in ("", None) else math.nan


def settle_episode(train_csv, window=200, frac=0.95):
    """First episode where the moving average of the reward reaches frac of its final value
    (measured from the first window's average)."""
    r = [num(x["reward"]) for x in read(train_csv)]
    if len(r) < 2 * window:
        return None
    ma = [sum(r[i - window:i]) / window for i in range(window, len(r) + 1)]
    lo, hi = ma[0], ma[-1]
    if hi <= lo:
        return None
    for i, v in enumerate(ma):
        if v >= lo + frac * (hi - lo):
            return i + window
    return None


def main():
    out, episodes = sys.argv[1], int(sys.argv[2])
    opts = sys.argv[3] if len(sys.argv) > 3 else ""
    paper_episodes = sys.argv[4] if len(sys.argv) > 4 else "8000"
    rows = read(os.path.join(out, "compare", "summary.csv"))
    by = {(r["K"], r["solver"].split(":")[0]): r for r in rows}
    t = lambda k, s: num(by[(k, s)]["mission_time_mean_s"]) if (k, s) in by else math.nan
    k = "25"
    d_aco = t(k, "aco") - t(k, "ddpg")
    d_scan = t(k, "scan") - t(k, "ddpg")
    f = lambda v: "n/a (no successful run)" if math.isnan(v) else f"{v:.1f}"
    # The paper's own Algorithm 1 (profile=paper), where it was trained: compare-paper/.
    pp = os.path.join(out, "compare-paper", "summary.csv")
    paper = next((r for r in read(pp) if r["K"] == k and "profile=paper" in r["solver"]), None) \
        if os.path.exists(pp) else None
    pt = num(paper["mission_time_mean_s"]) if paper else math.nan
    print(f"DDPG (the default profile) trained {episodes} episodes per K (the paper: 8000)"
          + (f", with options: {opts}" if opts else "")
          + "; `ddpg:profile=paper` is the paper's Algorithm 1 exactly"
          + (f", trained {paper_episodes} episodes at K = {paper['K']}" if paper else "") + ".\n")
    print("| claim (K = 25 unless stated) | paper | ours: ddpg (default profile) | ours: ddpg:profile=paper |")
    print("| --- | --- | --- | --- |")
    pa = f(t(k, "aco") - pt) if paper else "not run"
    ps = f(t(k, "scan") - pt) if paper else "not run"
    print(f"| DRL-TDCTM saves against ACO (s) | 80.3 | {f(d_aco)} | {pa} |")
    print(f"| DRL-TDCTM saves against Scan (s) | 291.5 | {f(d_scan)} | {ps} |")
    print(f"| mean mission time, DDPG / ACO / Scan (s) | not given | {f(t(k, 'ddpg'))} / {f(t(k, 'aco'))} / {f(t(k, 'scan'))} | "
          + (f"{f(pt)} / - / -" if paper else "not run") + " |")
    if paper:
        print(f"| missions completed of {paper['runs']} | all (Fig. 2) | "
              f"{by[(k, 'ddpg')]['successes'] if (k, 'ddpg') in by else '-'} | {paper['successes']} |")
    for extra in ("greedy", "ompl", "ompl+ipopt"):
        if (k, extra) in by:
            print(f"| mean mission time, {extra} (s) | (not in the paper) | {f(t(k, extra))} | |")
    tr = os.path.join(out, "train", "K25", "train.csv")
    s = settle_episode(tr) if os.path.exists(tr) else None
    trp = os.path.join(out, "train", "K25-paper", "train.csv")
    sp = settle_episode(trp) if os.path.exists(trp) else None
    print(f"| training settles after (episodes; accumulated paper reward) | about 6000 | "
          f"{s if s is not None else 'n/a'} | {sp if sp is not None else 'n/a'} |")
    runs_csv = os.path.join(out, "compare", "runs.csv")
    if os.path.exists(runs_csv):
        served = [num(r["served"]) for r in read(runs_csv)
                  if r["K"] == k and r["solver"].split(":")[0] == "ddpg"]
        if served:
            print(f"| GTs served by DDPG, mean over {len(served)} realizations | {k} (all) | "
                  f"{sum(served) / len(served):.1f} | |")
    sr = by.get((k, "ddpg"))
    if sr:
        print(f"| DDPG success rate over {sr['runs']} realizations | all GTs served (Fig. 2) | "
              f"{num(sr['success_rate']):.2f} [{num(sr['success_ci_lo']):.2f}, {num(sr['success_ci_hi']):.2f}] | "
              + (f"{num(paper['success_rate']):.2f} [{num(paper['success_ci_lo']):.2f}, {num(paper['success_ci_hi']):.2f}]"
                 if paper else "") + " |")
    # Fig. 3(b) per K: where the training curve settles, and how much it serves by then.
    ks = sorted({int(r["K"]) for r in rows})
    trained = [kk for kk in ks if os.path.exists(os.path.join(out, "train", f"K{kk}", "train.csv"))]
    if trained:
        print("\nDDPG training per K (Fig. 3(b); the paper: settles after about 6000 episodes and then "
              "serves every GT):\n")
        print("| K | settles after (episodes) | GTs served per training episode, mean of 100: "
              "episodes 1-100 / 2901-3000 / 5901-6000 / last 100 (\"-\" where the run is shorter) | "
              "evaluation: GTs served (mean), success |")
        print("| --- | --- | --- | --- |")
        runs = read(runs_csv) if os.path.exists(runs_csv) else []
        for kk in trained:
            tr = read(os.path.join(out, "train", f"K{kk}", "train.csv"))
            def served_at(end):
                # The 100 episodes ending at `end`; "-" when the run is shorter than that.
                if end > len(tr):
                    return "-"
                w = tr[max(0, end - 100):end]
                return f"{sum(num(x['served']) for x in w) / len(w):.1f}" if w else "-"
            s = settle_episode(os.path.join(out, "train", f"K{kk}", "train.csv"))
            ev = [num(r["served"]) for r in runs if r["K"] == str(kk) and r["solver"].split(":")[0] == "ddpg"]
            sr = by.get((str(kk), "ddpg"))
            evs = (f"{sum(ev) / len(ev):.1f} of {kk}, {sr['successes']}/{sr['runs']}" if ev and sr else "-")
            print(f"| {kk} | {s if s is not None else 'n/a'} | {served_at(100)} / {served_at(3000)} / "
                  f"{served_at(6000)} / {served_at(len(tr))} | {evs} |")


if __name__ == "__main__":
    main()
