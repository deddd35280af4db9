#!/usr/bin/env bash
# ctest Reproduce.Quick: runs `scripts/reproduce --quick` into a fresh folder and checks that
# every table, figure and model it promises is there and well formed.
set -euo pipefail
out="$1"
rm -rf "$out"
bash "$(dirname "$0")/../scripts/reproduce" --quick --out "$out"
fail() { echo "Reproduce.Quick: $*" >&2; exit 1; }
for f in compare/runs.csv compare/summary.csv compare/summary.md compare/meta.json \
         compare/results.sqlite paper_vs_ours.md meta.json README.md train/K10/train.csv train/K25/train.csv \
         train/K25-paper/train.csv compare-paper/summary.csv compare-paper/runs.csv \
         compare/fig_mission_time.png compare/fig_success.png compare/fig_served.png \
         compare/fig_trajectories_2d.png compare/fig_trajectories_3d.png compare/fig_training.png; do
  [ -s "$out/$f" ] || fail "missing or empty: $f"
done
ls "$out"/models/*.actor >/dev/null 2>&1 || fail "no actor under models/"
! ls "$out"/compare/*.svg >/dev/null 2>&1 || fail "SVG figures written (the reproduction ships PNG only)"
/usr/bin/python3 - "$out" <<'PY'
import csv, json, sys, os
out = sys.argv[1]
rows = list(csv.DictReader(open(os.path.join(out, "compare", "summary.csv"))))
solvers = {r["solver"].split(":")[0] for r in rows}
for s in ("ddpg", "greedy", "aco", "scan", "ompl"):
    assert s in solvers, f"{s} missing from summary.csv: {sorted(solvers)}"
assert {r["K"] for r in rows} == {"10", "25"}, {r["K"] for r in rows}
runs = list(csv.DictReader(open(os.path.join(out, "compare", "runs.csv"))))
assert len(runs) == 5 * 2 * len(solvers), len(runs)
# The compare used the actors the trainings shipped, not a new training.
meta = json.load(open(os.path.join(out, "compare", "meta.json")))
text = json.dumps(meta)
assert "shipped actor" in text, "compare did not use the shipped actors"
m = json.load(open(os.path.join(out, "meta.json")))
assert m["ddpg_episodes_per_K"] == 100 and m["paper_episodes_per_K"] == 100, m
table = open(os.path.join(out, "paper_vs_ours.md")).read()
assert "DDPG (the default profile) trained 100 episodes per K (the paper: 8000)" in table, table
assert "trained 100 episodes at K = 25" in table, table
assert "| 80.3 |" in table and "| 291.5 |" in table, table
# The paper's Algorithm 1 beside the default profile, on the same realizations.
pp = list(csv.DictReader(open(os.path.join(out, "compare-paper", "summary.csv"))))
assert any("profile=paper" in r["solver"] for r in pp), [r["solver"] for r in pp]
assert {r["K"] for r in pp} == {"25"}, {r["K"] for r in pp}
pmeta = json.dumps(json.load(open(os.path.join(out, "compare-paper", "meta.json"))))
assert "shipped actor" in pmeta, "compare-paper did not use the shipped actors"
assert m["paper_profile_K"] == [25] and m["paper_profile_episodes"] == 100, m
assert "ddpg:profile=paper" in table, table
print("Reproduce.Quick: ok")
PY
