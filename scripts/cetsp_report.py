#!/usr/bin/env python3
"""The table of scripts/cetsp: each instance's tour (WORK/<instance>.json, `tdctm cetsp
--json`) against its best-known length (BEST, best_known.csv), into OUT/results.csv,
OUT/README.md and OUT/meta.json. Each tour's length and coverage are recomputed from its
printed points and the instance file (in INSTANCES).

    scripts/cetsp_report.py WORK INSTANCES BEST OUT
"""
import csv
import json
import math
import os
import statistics
import sys


def read_disks(path):
    """The targets (x, y, r) of an instance file, read again here: the check below does not
    trust the solver's own reading."""
    disks = []
    for line in open(path):
        line = line.strip()
        if not line or line.startswith("//"):
            continue
        x, y, _z, r, _demand = (float(v) for v in line.split())
        disks.append((x, y, r))
    return disks


def check(points, disks):
    """The closed tour's length, and its worst miss of a disk as a share of the radius (<= 0:
    every disk touched), recomputed from the printed points."""
    length = sum(math.dist(points[i], points[i + 1]) for i in range(len(points) - 1))
    worst = -math.inf
    for (cx, cy, r) in disks:
        best = math.inf
        for i in range(len(points) - 1):
            (ax, ay), (bx, by) = points[i], points[i + 1]
            dx, dy = bx - ax, by - ay
            l2 = dx * dx + dy * dy
            s = 0.0 if l2 == 0 else max(0.0, min(1.0, ((cx - ax) * dx + (cy - ay) * dy) / l2))
            best = min(best, math.hypot(ax + s * dx - cx, ay + s * dy - cy))
            if best <= r:
                break
        worst = max(worst, (best - r) / max(r, 1.0))
    return length, worst


def main():
    work, instances, best_path, out = sys.argv[1:5]
    best = {r["instance"]: r for r in csv.DictReader(open(best_path))}
    rows = []
    commit_of = {}
    for name in sorted(best):
        path = os.path.join(work, name + ".json")
        if not os.path.exists(path):
            continue
        j = json.load(open(path))
        commit_of[name] = j.get("commit", "unknown")
        bk = float(best[name]["best_known_length"])
        length, miss = check(j["points"], read_disks(os.path.join(instances, name + ".txt")))
        if abs(length - j["length"]) > 1e-6 * length or miss > 1e-6:
            sys.exit(f"cetsp_report: {name}: the printed tour has length {length} (the tool says "
                     f"{j['length']}) and misses a disk by {miss} of its radius")
        rows.append({
            "instance": name,
            "targets": j["targets"],
            "best_known": bk,
            "length": round(j["length"], 4),
            "gap_pct": round(100 * (j["length"] - bk) / bk, 3),
            "visits": len(j["visits"]),
            "seconds": round(j["seconds"], 2),
            "rounds": j["rounds"],
            "timed_out": j["timed_out"],
            "worst_miss": miss,
        })
    if not rows:
        sys.exit("cetsp_report: no instance solved in " + work)
    rows.sort(key=lambda r: (r["instance"].rstrip("0123456789"), r["targets"]))
    with open(os.path.join(out, "results.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    gaps = [r["gap_pct"] for r in rows]
    worst = max(rows, key=lambda r: r["gap_pct"])
    slowest = max(rows, key=lambda r: r["seconds"])
    # The commit of the binary that made the tours (each JSON's own), "-dirty" when it was
    # built from uncommitted changes.
    commits = sorted({c for c in commit_of.values()})
    commit = commits[0] if len(commits) == 1 else "several: " + ", ".join(commits)
    dirty = any(c.endswith("-dirty") for c in commits)
    cmd = os.environ.get("CMDLINE", "scripts/cetsp")
    within = sum(1 for g in gaps if g <= 0.1)
    below = [r for r in rows if r["gap_pct"] < -0.005]
    bullets = [
        f"- Over the {len(rows)} instances ({min(r['targets'] for r in rows)} to "
        f"{max(r['targets'] for r in rows)} targets) the "
        f"mean gap of `tdctm cetsp` to the best-known tour length is "
        f"{statistics.mean(gaps):.2f} % (median {statistics.median(gaps):.2f} %); the worst is "
        f"{worst['gap_pct']:.2f} % ({worst['instance']}, {worst['targets']} targets).",
        f"- {within} of {len(rows)} tours are within 0.1 % of the best known"
        + (", and " + ", ".join(f"{r['instance']} is {-r['gap_pct']:.2f} % shorter"
                                for r in below) if below else "") + ".",
        f"- The longest search took {slowest['seconds']:.1f} s ({slowest['instance']}, "
        f"{slowest['targets']} targets), on one core"
        + (f"; {sum(r['timed_out'] for r in rows)} stopped at the time limit"
           if any(r["timed_out"] for r in rows) else "") + ".",
    ]
    lines = [
        "# The tour planner on the close-enough TSP benchmark",
        "",
        f"`tdctm cetsp` on Mennell's planar instances, against the best-known tour lengths "
        f"(Lei and Hao 2024). Made by `{cmd}` with the tdctm of commit {commit}; time limit "
        f"{os.environ.get('TIME_LIMIT', '60')} s, seed {os.environ.get('SEED', '1')}, one core.",
        "Every tour was checked by the tool, and again by this report from the printed points",
        "and the instance file, to touch every disk (to 1e-6 of its radius); `worst_miss` in",
        "results.csv is that check's largest (distance to the tour - radius) / radius.",
        "",
        "## What the tables say",
        "",
    ] + bullets + [
        "",
        "## Every instance",
        "",
        "| instance | targets | best known | ours | gap % | visits | seconds |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for r in rows:
        lines.append(f"| {r['instance']} | {r['targets']} | {r['best_known']:g} | "
                     f"{r['length']:.3f} | {r['gap_pct']:+.2f} | {r['visits']} | "
                     f"{r['seconds']:.1f}{' (limit)' if r['timed_out'] else ''} |")
    open(os.path.join(out, "README.md"), "w").write("\n".join(lines) + "\n")
    json.dump({"command": cmd, "commit": commit, "dirty": dirty,
               "time_limit_s": float(os.environ.get("TIME_LIMIT", "60")),
               "seed": int(os.environ.get("SEED", "1")),
               "best_known": os.path.relpath(best_path),
               "mean_gap_pct": statistics.mean(gaps), "worst_gap_pct": worst["gap_pct"]},
              open(os.path.join(out, "meta.json"), "w"), indent=1)
    print("\n".join(bullets))


if __name__ == "__main__":
    main()
