#!/usr/bin/env python3
"""Writes the headline table of README.md from results/compare/summary.csv, the summaries of
results/general/README.md, results/belief/README.md and results/cetsp/README.md into
README.md, and the results block
of docs/general.md from results/general/README.md.

  python3 scripts/readme_tables.py            rewrite the block in README.md
  python3 scripts/readme_tables.py --check    exit 1 if README.md's block is not up to date
  python3 scripts/readme_tables.py --print    print the block, change nothing

The block sits between the lines `<!-- headline:begin -->` and `<!-- headline:end -->`.
It has one row per K and one column per solver of SOLVERS: the mean mission time over the
successful runs with its 95 % confidence interval and, when fewer than every run succeeded,
the successes; then the mean of the harness's per-realization lower bound. Under the table
come a few sentences whose every figure is read from the table itself, so the text stays true
when the results change. Python's standard library only.
"""
import argparse
import csv
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SUMMARY = os.path.join("results", "compare", "summary.csv")
README = "README.md"
BEGIN, END = "<!-- headline:begin -->", "<!-- headline:end -->"
# The columns of the headline, by solver name (the part of a solver label before its first
# ':'); results/README.md has every solver.
SOLVERS = ["ddpg", "ompl", "aco", "greedy", "scan"]


def num(text):
    """A float, or None for an empty cell (statistics of an empty set are written empty)."""
    return float(text) if text not in ("", None) else None


def read_summary(path):
    """{K: {solver name: row}} and {K: mean lower bound}; the first row of a name wins."""
    cells, bound = {}, {}
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            k = int(row["K"])
            name = row["solver"].split(":", 1)[0]
            cells.setdefault(k, {}).setdefault(name, row)
            if num(row.get("lower_bound_mean_s")) is not None:
                bound.setdefault(k, num(row["lower_bound_mean_s"]))
    return cells, bound


def rounded(x):
    return None if x is None else round(x, 1)


def cell_text(row):
    if row is None:
        return "not run"
    runs, ok = int(row["runs"]), int(row["successes"])
    mean = num(row["mission_time_mean_s"])
    if ok == 0 or mean is None:
        return f"- (0/{runs})"
    text = f"{mean:.1f}"
    lo, hi = num(row["mission_time_ci_lo_s"]), num(row["mission_time_ci_hi_s"])
    if lo is not None and hi is not None:
        text += f" [{lo:.1f}, {hi:.1f}]"
    if ok < runs:
        text += f" ({ok}/{runs})"
    return text


def k_list(ks):
    ks = list(ks)
    if len(ks) == 1:
        return f"K = {ks[0]}"
    return "K = " + ", ".join(str(k) for k in ks[:-1]) + f" and {ks[-1]}"


def sentences(ks, cells, bound):
    """What the table shows, each figure as the table prints it."""
    def mean(k, s):
        row = cells[k].get(s)
        if row is None or int(row["successes"]) == 0:
            return None
        return rounded(num(row["mission_time_mean_s"]))

    def ok(k, s):
        row = cells[k].get(s)
        return (int(row["successes"]), int(row["runs"])) if row else (0, 0)

    out = []
    # 1. The fastest column per K.
    fastest = {}
    for k in ks:
        m = {s: mean(k, s) for s in SOLVERS if mean(k, s) is not None}
        if m:
            fastest[k] = min(m, key=lambda s: (m[s], SOLVERS.index(s)))
    names = set(fastest.values())
    if len(names) == 1 and len(fastest) == len(ks):
        s = names.pop()
        out.append(f"`{s}` has the lowest mean at every K, from {mean(ks[0], s):.1f} s "
                   f"(K = {ks[0]}) to {mean(ks[-1], s):.1f} s (K = {ks[-1]}).")
    elif fastest:
        parts = ", ".join(f"`{fastest[k]}` at K = {k}" for k in ks if k in fastest)
        out.append(f"The lowest mean is {parts}.")
    # 2. ddpg's completions and its margin over aco.
    if all(k in cells and "ddpg" in cells[k] for k in ks):
        least = min(ok(k, "ddpg")[0] for k in ks)
        runs = ok(ks[0], "ddpg")[1]
        full = [k for k in ks if ok(k, "ddpg")[0] == ok(k, "ddpg")[1]]
        if least == runs:
            text = f"`ddpg` completes all {runs} missions at every K"
        else:
            text = f"`ddpg` completes at least {least} of {runs} missions at every K"
            if full:
                text += f" (all {runs} at {k_list(full)})"
        gaps = {k: round(mean(k, "aco") - mean(k, "ddpg"), 1) for k in ks
                if mean(k, "aco") is not None and mean(k, "ddpg") is not None}
        faster = [k for k in gaps if gaps[k] > 0]
        if gaps and len(faster) == len(ks):
            lo = min(gaps, key=gaps.get)
            hi = max(gaps, key=gaps.get)
            text += (f" and is faster than `aco` at every K, by {gaps[lo]:.1f} s (K = {lo}) to "
                     f"{gaps[hi]:.1f} s (K = {hi})")
        elif gaps:
            text += f"; it is faster than `aco` at {len(faster)} of {len(ks)} K"
        out.append(text + ".")
        # 3. ddpg against ompl, in per cent.
        rel = {k: mean(k, "ddpg") / mean(k, "ompl") - 1 for k in ks
               if mean(k, "ompl") is not None and mean(k, "ddpg") is not None}
        if rel and all(v > 0 for v in rel.values()):
            lo = min(rel, key=rel.get)
            hi = max(rel, key=rel.get)
            out.append(f"It is slower than `ompl` at every K, by {100 * rel[lo]:.0f} % "
                       f"(K = {lo}) to {100 * rel[hi]:.0f} % (K = {hi}).")
        elif rel:
            slower = sum(1 for v in rel.values() if v > 0)
            out.append(f"It is slower than `ompl` at {slower} of {len(rel)} K.")
    # 4. The yardsticks.
    spans = []
    for s, what in (("greedy", "nearest unserved GT first"), ("scan", "the paper's strip track")):
        ms = [mean(k, s) for k in ks if mean(k, s) is not None]
        if ms:
            spans.append(f"`{s}` ({what}) takes {min(ms):.1f} to {max(ms):.1f} s")
    if spans:
        out.append("Of the yardsticks, " + " and ".join(spans) + ".")
    # 5. Distance to the lower bound.
    ratios = {k: mean(k, fastest[k]) / round(bound[k], 1) for k in ks
              if k in fastest and k in bound and bound[k] > 0}
    if ratios:
        lo, hi = min(ratios.values()), max(ratios.values())
        who = ", ".join(sorted({f"`{fastest[k]}`" for k in ratios}))
        out.append(f"The fastest mean ({who}) is {lo:.2f} to {hi:.2f} times the lower bound, "
                   "which no run can beat and which is loose ([docs/bound.md](docs/bound.md)).")
    return out


def block(summary_path):
    cells, bound = read_summary(summary_path)
    ks = sorted(cells)
    runs = max(int(r["runs"]) for k in ks for r in cells[k].values())
    lines = [BEGIN,
             "<!-- written by `python3 scripts/readme_tables.py` from "
             "results/compare/summary.csv; do not edit by hand -->",
             "",
             f"Mean mission time in s [95 % CI] over the successful runs of {runs} realizations "
             f"per K; successes are shown where fewer than {runs} of {runs} "
             "(from `results/compare/summary.csv`, written by `scripts/reproduce`).",
             "",
             "| K | " + " | ".join(SOLVERS) + " | lower bound |",
             "| --- |" + " --- |" * (len(SOLVERS) + 1)]
    for k in ks:
        row = [str(k)] + [cell_text(cells[k].get(s)) for s in SOLVERS]
        row.append(f"{bound[k]:.1f}" if k in bound else "-")
        lines.append("| " + " | ".join(row) + " |")
    lines.append("")
    lines.append(" ".join(sentences(ks, cells, bound)))
    lines.append(END)
    return "\n".join(lines)


GENERAL = os.path.join("results", "general", "README.md")
GENERAL_DOC = os.path.join("docs", "general.md")
G_BEGIN, G_END = "<!-- general:begin -->", "<!-- general:end -->"


def general_block(path):
    """The paper's worlds table and the derived statements of results/general/README.md (which
    scripts/general writes), with its headings one level down and its links made relative to
    docs/."""
    with open(path) as f:
        text = f.read().split("\n")
    keep, on = [], False
    for line in text:
        if line.startswith("## "):
            on = line.startswith("## The paper's worlds") or line.startswith("## What the tables say")
            if on:
                keep.append("#" + line)
            continue
        if on:
            keep.append(line.replace("](fig_general.png)", "](../results/general/fig_general.png)"))
    return "\n".join([G_BEGIN,
                      "<!-- copied by `python3 scripts/readme_tables.py` from "
                      "results/general/README.md (written by scripts/general); do not edit by hand -->",
                      ""] + keep + [G_END])


S_BEGIN, S_END = "<!-- general-summary:begin -->", "<!-- general-summary:end -->"


def summary_bullets(path, begin, end):
    """The bullets of the "What the tables say" section of a results README, between begin and
    end."""
    with open(path) as f:
        text = f.read().split("\n")
    out, on = [], False
    for line in text:
        if line.startswith("## "):
            on = line.startswith("## What the tables say")
            continue
        if on and line.startswith("- "):
            out.append(line)
    return "\n".join([begin] + out + [end])


BELIEF = os.path.join("results", "belief", "README.md")
B_BEGIN, B_END = "<!-- belief-summary:begin -->", "<!-- belief-summary:end -->"


LEARNERS = os.path.join("results", "learners", "README.md")
L_BEGIN, L_END = "<!-- learners-summary:begin -->", "<!-- learners-summary:end -->"


CETSP = os.path.join("results", "cetsp", "README.md")
C_BEGIN, C_END = "<!-- cetsp-summary:begin -->", "<!-- cetsp-summary:end -->"


def replace_block(path, begin, end, new_block, check):
    with open(path) as f:
        text = f.read()
    i, j = text.find(begin), text.find(end)
    if i < 0 or j < i:
        print(f"readme_tables: {path} has no {begin} ... {end} block", file=sys.stderr)
        return 2
    updated = text[:i] + new_block + text[j + len(end):]
    if check:
        if updated != text:
            print(f"readme_tables: {path} is not up to date (run python3 scripts/readme_tables.py)",
                  file=sys.stderr)
            return 1
        return 0
    if updated != text:
        with open(path, "w") as f:
            f.write(updated)
    return 0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="exit 1 if README.md is not up to date")
    ap.add_argument("--print", action="store_true", help="print the block only")
    ap.add_argument("--summary", default=os.path.join(ROOT, SUMMARY))
    ap.add_argument("--readme", default=os.path.join(ROOT, README))
    a = ap.parse_args()
    new_block = block(a.summary)
    if a.print:
        print(new_block)
        return 0
    rc = replace_block(a.readme, BEGIN, END, new_block, a.check)
    general = os.path.join(ROOT, GENERAL)
    if rc == 0 and os.path.exists(general):
        rc = replace_block(a.readme, S_BEGIN, S_END, summary_bullets(general, S_BEGIN, S_END), a.check)
    if rc == 0 and os.path.exists(general):
        rc = replace_block(os.path.join(ROOT, GENERAL_DOC), G_BEGIN, G_END, general_block(general),
                           a.check)
    belief = os.path.join(ROOT, BELIEF)
    if rc == 0 and os.path.exists(belief):
        rc = replace_block(a.readme, B_BEGIN, B_END, summary_bullets(belief, B_BEGIN, B_END), a.check)
    learners = os.path.join(ROOT, LEARNERS)
    if rc == 0 and os.path.exists(learners):
        rc = replace_block(a.readme, L_BEGIN, L_END, summary_bullets(learners, L_BEGIN, L_END), a.check)
    cetsp = os.path.join(ROOT, CETSP)
    if rc == 0 and os.path.exists(cetsp):
        rc = replace_block(a.readme, C_BEGIN, C_END, summary_bullets(cetsp, C_BEGIN, C_END), a.check)
    return rc

if __name__ == "__main__":
    sys.exit(main())
