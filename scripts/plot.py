#!/usr/bin/python3
"""Figures from the files `tdctm compare` and `tdctm train` write (PNG and SVG).

  scripts/plot.py compare DIR [--city CITY.json] [--scenario LABEL] [--realization N] [--png-only]
      DIR/fig_trajectories_2d.{png,svg}: the city from above (buildings shaded by height),
          GTs, and each solver's path coloured by time
      DIR/fig_trajectories_3d.{png,svg}: the same in 3D
      DIR/fig_mission_time.{png,svg}: mean mission time against K with 95 % confidence bars
      DIR/fig_success.{png,svg}: success rate with its Wilson 95 % interval
      DIR/fig_served.{png,svg}: share of GTs served against K (every run, failed ones too)
  scripts/plot.py train DIR [DIR ...] [--labels a,b] [--out PREFIX]
      share of training episodes completed and of GTs served against episodes and wall time,
      and the noise-free evaluation (success, GTs served) on the fixed held-out starts
  scripts/plot.py curves ALGO=DIR[,DIR...] [ALGO=DIR,...] --out PREFIX [--title T]
      sample efficiency: the noise-free actor's success rate and mean mission time on the
      trainer's own held-out starts (eval.csv) against environment steps (summed from
      train.csv), per algorithm the median over its training folders (seeds) and their range

The trajectory figures draw the city of the scenario plotted: the one `tdctm compare` writes
beside the paths (DIR/trajectories/LABEL.city.json), or CITY.json (`tdctm city --json` of the same
scenario). With a single scenario the figures against K show the solvers side by side.
`tdctm compare` runs this (and scripts/report.py) itself unless given --no-figures.
"""
import argparse
import csv
import textwrap
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib import cm, colors  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def fnum(s):
    return float(s) if s not in ("", None) else math.nan


def short(so, solvers):
    """A legend label: the solver's name without its options when no other plotted solver has
    that name (options are in summary.csv and in the caption's command)."""
    base = so.split(":")[0]
    same = sum(1 for o in solvers if o.split(":")[0] == base)
    return base if same == 1 else (so if len(so) <= 40 else so[:37] + "...")


def caption_text(fig, text):
    """A grey caption line (up to four) at the foot of the figure; returns the height it takes
    as a fraction of the figure, for tight_layout's rect."""
    # About 0.62 em per character: wrap to the figure's width so that no line is cut off.
    width = max(40, int(fig.get_figwidth() * 72 / (5.5 * 0.62)) - 4)
    lines = textwrap.wrap(text, width)[:4]
    fig.text(0.01, 0.005, "\n".join(lines), fontsize=5.5, color="0.4", ha="left", va="bottom")
    return 0.01 + len(lines) * 7.0 / (fig.get_figheight() * 72)


def caption(fig, meta):
    cmd = meta.get("command", "")
    commit = meta.get("git_commit", "?")
    hashes = ", ".join(s.get("scenario_hash", "") for s in meta.get("scenarios", []))
    return caption_text(fig, f"tdctm {meta.get('tdctm_version', '?')} commit {commit}; scenario {hashes}; {cmd}")


PNG_ONLY = False  # compare --png-only: no SVG copies (the committed results/ ship PNG only)


def save(fig, path_noext, svg=True, dpi=150):
    exts = ("png", "svg") if svg and not PNG_ONLY else ("png",)
    for ext in exts:
        fig.savefig(f"{path_noext}.{ext}", dpi=dpi)
    plt.close(fig)
    print(f"wrote {path_noext}." + "/.".join(exts))


def draw_city(ax, city):
    hmax = max([b[4] for b in city["buildings"]] + [1.0])
    norm = colors.Normalize(0, hmax)
    for x0, y0, x1, y1, h in city["buildings"]:
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, color=cm.Greys(0.25 + 0.6 * norm(h)), lw=0))
    D = city["area_m"]
    ax.set_xlim(0, D)
    ax.set_ylim(0, D)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    sm = cm.ScalarMappable(norm=norm, cmap=cm.Greys)
    return sm


def finish_against_k(fig, ax, xs_are_k, scen, ylabel, title, meta, path_noext):
    """Axes labels, grid, legend, title and caption of a figure against K (or the scenario
    label), then saves it."""
    ax.set_xlabel("number of GTs K" if xs_are_k else "scenario")
    if not xs_are_k:
        ax.set_xticks(range(len(scen)))
        ax.set_xticklabels(scen, rotation=30 if len(scen) > 1 else 0, fontsize=7)
    if len(scen) == 1:
        # One scenario: the solvers' points are spread about it (see x_of); a margin so the
        # axis reads as a category, not as a K range of a few tenths.
        ax.set_xlim(-0.6, 0.6)
        ax.set_xticks([0])
        ax.set_xticklabels(scen, fontsize=8)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(title)
    fig.tight_layout(rect=(0, caption(fig, meta), 1, 1))
    save(fig, path_noext)


def plot_compare(args):
    d = args.dir
    meta = json.load(open(os.path.join(d, "meta.json")))
    summary = read_csv(os.path.join(d, "summary.csv"))
    runs = read_csv(os.path.join(d, "runs.csv"))
    solvers = list(dict.fromkeys(r["solver"] for r in summary))
    scen = list(dict.fromkeys(r["scenario"] for r in summary))

    # Mission time against K (or against the scenario label). With a single scenario every
    # solver gets its own slot about it, so that the points and their intervals do not overlap.
    xs_are_k = len(scen) > 1 and all(s.startswith("K=") and "," not in s for s in scen)

    def x_of(r, so=None):
        if len(scen) == 1:
            i = solvers.index(so) if so in solvers else 0
            return (i - (len(solvers) - 1) / 2) * (0.8 / max(1, len(solvers)))
        return int(r["K"]) if xs_are_k else scen.index(r["scenario"])

    fig, ax = plt.subplots(figsize=(6, 4))
    for so in solvers:
        rows = [r for r in summary if r["solver"] == so]
        rows = [r for r in rows if not math.isnan(fnum(r["mission_time_mean_s"]))]
        if not rows:
            continue
        x = [x_of(r, so) for r in rows]
        y = [fnum(r["mission_time_mean_s"]) for r in rows]
        lo = [fnum(r["mission_time_ci_lo_s"]) for r in rows]
        hi = [fnum(r["mission_time_ci_hi_s"]) for r in rows]
        err = [[max(0, a - b) if not math.isnan(b) else 0 for a, b in zip(y, lo)],
               [max(0, b - a) if not math.isnan(b) else 0 for a, b in zip(y, hi)]]
        ax.errorbar(x, y, yerr=err, marker="o", capsize=3, label=short(so, solvers))
    # The harness's lower bound (mean over the realizations; the same for every solver).
    if "lower_bound_mean_s" in summary[0]:
        seen = {}
        for r in summary:
            seen.setdefault(r["scenario"], fnum(r["lower_bound_mean_s"]))
        bx = [x_of(r) for r in summary if r["solver"] == solvers[0]]
        by = [seen[r["scenario"]] for r in summary if r["solver"] == solvers[0]]
        if len(scen) == 1 and not math.isnan(by[0]):
            ax.axhline(by[0], color="k", ls="--", lw=1, label="lower bound (no policy is faster)")
        elif not all(math.isnan(v) for v in by):
            ax.plot(bx, by, "k--", lw=1, label="lower bound (no policy is faster)")
    # A solver without a single successful run has no point here: say so on the figure.
    never = [short(so, solvers) for so in solvers
             if all(math.isnan(fnum(r["mission_time_mean_s"])) for r in summary if r["solver"] == so)]
    if never:
        ax.text(0.99, 0.02, f"no successful run: {', '.join(never)} (see fig_served)",
                transform=ax.transAxes, ha="right", va="bottom", fontsize=7, color="0.3")
    finish_against_k(fig, ax, xs_are_k, scen, "mean mission time (s), 95 % CI",
                     "Mission completion time (successful runs)", meta, os.path.join(d, "fig_mission_time"))

    # Propulsion energy against K (successful runs; scenario [energy], Zeng et al. 2019).
    if "energy_mean_j" in summary[0]:
        fig, ax = plt.subplots(figsize=(6, 4))
        for so in solvers:
            rows = [r for r in summary if r["solver"] == so and not math.isnan(fnum(r["energy_mean_j"]))]
            if not rows:
                continue
            x = [x_of(r, so) for r in rows]
            ax.plot(x, [fnum(r["energy_mean_j"]) / 1000 for r in rows], marker="o", label=short(so, solvers))
        finish_against_k(fig, ax, xs_are_k, scen, "mean propulsion energy (kJ)",
                         "Mission energy (successful runs)", meta, os.path.join(d, "fig_energy"))

    # Success rates.
    fig, ax = plt.subplots(figsize=(6, 4))
    width = 0.8 / max(1, len(solvers))
    for i, so in enumerate(solvers):
        rows = [r for r in summary if r["solver"] == so]
        y = [fnum(r["success_rate"]) for r in rows]
        lo = [fnum(r["success_ci_lo"]) for r in rows]
        hi = [fnum(r["success_ci_hi"]) for r in rows]
        xs = [j + i * width for j in range(len(rows))]
        ax.bar(xs, y, width, yerr=[[max(0, a - b) for a, b in zip(y, lo)], [max(0, b - a) for a, b in zip(y, hi)]],
               capsize=2, label=short(so, solvers))
    ax.set_xticks([j + 0.4 - width / 2 for j in range(len(scen))])
    ax.set_xticklabels(scen, fontsize=7)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("success rate (Wilson 95 % CI)")
    ax.set_xlabel("scenario")
    # Above the axes: the bars reach 1 in every group, so no corner inside is free.
    ax.legend(fontsize=7, ncol=4, loc="lower center", bbox_to_anchor=(0.5, 1.0), frameon=False)
    fig.tight_layout(rect=(0, caption(fig, meta), 1, 1))
    save(fig, os.path.join(d, "fig_success"))

    # Share of GTs served, every run (a failed mission still serves some): mean and 95 % CI.
    fig, ax = plt.subplots(figsize=(6, 4))
    for so in solvers:
        pts = []
        for sc in scen:
            # Every run, errors included (a run that threw keeps what it served until then),
            # as in results_readme.py and paper_table.py.
            f = [fnum(r["served"]) / fnum(r["gts"]) for r in runs
                 if r["solver"] == so and r["scenario"] == sc]
            if not f:
                continue
            m = sum(f) / len(f)
            sd = math.sqrt(sum((v - m) ** 2 for v in f) / (len(f) - 1)) if len(f) > 1 else 0.0
            row = next(r for r in summary if r["scenario"] == sc)
            pts.append((x_of(row, so), m, 1.96 * sd / math.sqrt(len(f))))
        if pts:
            ax.errorbar([p[0] for p in pts], [p[1] for p in pts], yerr=[p[2] for p in pts],
                        marker="o", capsize=3, label=short(so, solvers))
    ax.set_ylim(0, 1.05)
    finish_against_k(fig, ax, xs_are_k, scen, "share of GTs served, mean (95 % CI)",
                     "GTs served within N_max steps (every run)", meta, os.path.join(d, "fig_served"))

    label = args.scenario or scen[-1]
    if label not in scen:
        raise SystemExit(f"plot.py: error: --scenario {label}: not in {d}/summary.csv (its scenarios: {', '.join(scen)})")
    tdir = os.path.join(d, "trajectories")
    safe = lambda s: "".join(c if c.isalnum() or c in "-_.+" else "_" for c in s)
    city_path = args.city or os.path.join(tdir, safe(label) + ".city.json")
    if not os.path.exists(city_path):
        print(f"plot.py: no trajectory figures: no {city_path} (compare writes it with the "
              "trajectories; give --city CITY.json from `tdctm city --json` for an older folder)")
        return
    city = json.load(open(city_path))
    fig, ax = plt.subplots(figsize=(7, 6.5))
    sm = draw_city(ax, city)
    fig.colorbar(sm, ax=ax, fraction=0.04, pad=0.14, label="building height (m)")
    gts = city["gts"]
    styles = ["-", "--", "-.", ":"]
    fig3 = plt.figure(figsize=(7, 6))
    ax3 = fig3.add_subplot(projection="3d")
    tmax = 1.0
    paths = {}
    for so in solvers:
        f = os.path.join(tdir, f"{safe(label)}__{safe(so)}.csv")
        if not os.path.exists(f):
            continue
        pts = [r for r in read_csv(f) if int(r["realization"]) == args.realization]
        if pts:
            paths[so] = pts
            tmax = max(tmax, fnum(pts[-1]["time_s"]))
    norm = colors.Normalize(0, tmax)
    # GT markers: coloured by when one solver (--served-by, else the first plotted) served them,
    # on the paths' time scale; hollow red when it never served them.
    by = args.served_by if args.served_by in paths else next(iter(paths), None)
    served_at = {}
    if by is not None:
        for p in paths[by]:
            for g in (p.get("woken") or "").split():
                served_at.setdefault(int(g), fnum(p["time_s"]))
    if served_at:
        idx = [k for k in range(len(gts)) if k in served_at]
        ax.scatter([gts[k][0] for k in idx], [gts[k][1] for k in idx], marker="^", s=36, zorder=5,
                   c=[served_at[k] for k in idx], cmap=cm.viridis, norm=norm, edgecolors="k",
                   linewidths=0.6, label=f"GT (colour: when {short(by, solvers)} served it)")
        miss = [k for k in range(len(gts)) if k not in served_at]
        if miss:
            ax.scatter([gts[k][0] for k in miss], [gts[k][1] for k in miss], marker="^", s=36,
                       zorder=5, facecolors="none", edgecolors="tab:red",
                       label=f"GT not served by {short(by, solvers)}")
    else:
        ax.scatter([g[0] for g in gts], [g[1] for g in gts], marker="^", c="tab:red", s=25,
                   zorder=5, label="GT")
    for i, (so, pts) in enumerate(paths.items()):
        x = [fnum(p["x"]) for p in pts]
        y = [fnum(p["y"]) for p in pts]
        z = [fnum(p["z"]) for p in pts]
        t = [fnum(p["time_s"]) for p in pts]
        for j in range(len(x) - 1):
            ax.plot(x[j:j + 2], y[j:j + 2], styles[i % 4], color=cm.viridis(norm(t[j])), lw=1.6)
        lab = f"{short(so, solvers)} ({t[-1]:.0f} s{'' if pts[-1].get('served') == str(len(gts)) else ', not all served'})"
        ax.plot([], [], styles[i % 4], color="k", label=lab)
        ax3.plot(x, y, z, styles[i % 4], label=lab)
        ax.plot(x[0], y[0], "ko", ms=5)
    ax3.scatter([g[0] for g in gts], [g[1] for g in gts], [0] * len(gts), marker="^", c="tab:red")
    fig.colorbar(cm.ScalarMappable(norm=norm, cmap=cm.viridis), ax=ax, fraction=0.04, label="mission time (s)")
    # Below the axes: inside, any corner may hold a GT or a path.
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=2, frameon=False)
    ax.set_title(f"Trajectories, {label}, realization {args.realization} (start: black dot)")
    fig.tight_layout(rect=(0, caption(fig, meta), 1, 1))
    save(fig, os.path.join(d, "fig_trajectories_2d"))
    ax3.set_xlabel("x (m)")
    ax3.set_ylabel("y (m)")
    ax3.set_zlabel("z (m)")
    ax3.legend(fontsize=7, loc="upper left", bbox_to_anchor=(0.0, 1.0))
    caption(fig3, meta)
    save(fig3, os.path.join(d, "fig_trajectories_3d"))


def moving(xs, w):
    out, acc = [], 0.0
    for i, x in enumerate(xs):
        acc += x
        if i >= w:
            acc -= xs[i - w]
        out.append(acc / min(i + 1, w))
    return out


def plot_train(args):
    """Learning curves a reader can judge: success and GTs served per training episode (with
    exploration noise) against episodes and against wall time, and the noise-free evaluation
    on the fixed held-out starts (eval.csv)."""
    labels = args.labels.split(",") if args.labels else [os.path.basename(os.path.normpath(x)) for x in args.dirs]
    fig, axs = plt.subplots(2, 2, figsize=(9.5, 6.5))
    (a_succ, a_served), (a_wall, a_eval) = axs
    metas = []
    for d, lab in zip(args.dirs, labels):
        rows = read_csv(os.path.join(d, "train.csv"))
        if os.path.exists(os.path.join(d, "meta.json")):
            metas.append(json.load(open(os.path.join(d, "meta.json"))))
        if not rows:
            continue
        k = None
        if metas and "params" in metas[-1]:
            k = metas[-1]["params"].get("gts", {}).get("count")
        ep = [int(r["episode"]) for r in rows]
        succ = [1.0 if r["success"] == "1" else 0.0 for r in rows]
        served = [int(r["served"]) / k if k else int(r["served"]) for r in rows]
        wall = [fnum(r["wall_s"]) / 60 for r in rows]
        w = max(1, min(100, len(rows) // 10))
        line, = a_succ.plot(ep, moving(succ, w), lw=1.4, label=lab)
        col = line.get_color()
        a_served.plot(ep, moving(served, w), lw=1.4, color=col, label=lab)
        a_wall.plot(wall, moving(succ, w), lw=1.4, color=col, label=lab)
        ev_path = os.path.join(d, "eval.csv")
        if os.path.exists(ev_path):
            ev = read_csv(ev_path)
            if ev:
                e_ep = [int(r["episode"]) for r in ev]
                a_eval.plot(e_ep, [fnum(r["success_rate"]) for r in ev], lw=1.4, marker="o", ms=2, color=col, label=f"{lab}: success")
                if "served_mean" in ev[0] and k:
                    a_eval.plot(e_ep, [fnum(r["served_mean"]) / k for r in ev], lw=1.0, ls="--", color=col,
                                label=f"{lab}: GTs served")
        a_succ.set_title(f"training episodes completed (moving mean of {w})", fontsize=9)
    a_succ.set_xlabel("episode")
    a_succ.set_ylabel("share of episodes completed")
    a_served.set_xlabel("episode")
    a_served.set_ylabel("share of GTs served per episode")
    a_served.set_title("GTs served per training episode", fontsize=9)
    a_wall.set_xlabel("training wall time (min)")
    a_wall.set_ylabel("share of episodes completed")
    a_wall.set_title("completed against wall time", fontsize=9)
    a_eval.set_xlabel("episode")
    a_eval.set_ylabel("share (noise-free actor)")
    a_eval.set_title("evaluation on fixed held-out starts", fontsize=9)
    for ax in axs.flat:
        ax.grid(alpha=0.3)
        ax.set_ylim(-0.03, 1.03)
    handles, labs = a_succ.get_legend_handles_labels()
    if len(handles) > 1:
        a_succ.legend(fontsize=6)
    a_eval.legend(fontsize=6)
    fig.suptitle("DDPG training", fontsize=11)
    bottom = 0.03
    if len(metas) == 1:
        m = metas[0]
        bottom = caption_text(fig, f"tdctm commit {m.get('git_commit', '?')}; world {m.get('world_hash', '?')}; "
                                   f"{m.get('command', '')}")
    elif metas:
        commits = ", ".join(dict.fromkeys(m.get("git_commit", "?") for m in metas))
        bottom = caption_text(fig, f"tdctm commit {commits}; {', '.join(labels)}; "
                                   "each run's command and world are in its meta.json")
    fig.tight_layout(rect=(0, bottom, 1, 0.97))
    # PNG only: the SVG would hold every episode's point of every training (0.6 MB at 7 K).
    save(fig, args.out or os.path.join(args.dirs[0], "fig_training"), svg=False)


def eval_against_steps(d):
    """(environment steps, success rate, mean mission time) at each evaluation of a training:
    eval.csv's env_steps, or (older files) the steps summed from train.csv."""
    ev = read_csv(os.path.join(d, "eval.csv"))
    if ev and "env_steps" in ev[0]:
        return [(int(r["env_steps"]), fnum(r["success_rate"]), fnum(r["mission_time_mean_s"])) for r in ev]
    p = os.path.join(d, "train.csv")
    if not os.path.exists(p) and os.path.exists(p + ".gz"):
        import gzip
        with gzip.open(p + ".gz", "rt", newline="") as f:
            rows = list(csv.DictReader(f))
    else:
        rows = read_csv(p)
    cum, total = {}, 0
    for r in rows:
        total += int(r["steps"])
        cum[int(r["episode"])] = total
    out = []
    for r in read_csv(os.path.join(d, "eval.csv")):
        e = int(r["episode"])  # evaluated after `e` episodes: episodes 0 .. e-1 were trained
        if e - 1 in cum:
            out.append((cum[e - 1], fnum(r["success_rate"]), fnum(r["mission_time_mean_s"])))
    return out


def plot_curves(args):
    """Per algorithm, the median and the range over its seeds of the noise-free evaluation,
    against the environment steps trained (each seed's evaluations at its own steps, read at
    common points by holding the last evaluation)."""
    fig, (a_s, a_t) = plt.subplots(1, 2, figsize=(9.5, 3.8))
    metas = []
    for item in args.runs:
        algo, dirs = item.split("=", 1)
        curves = [eval_against_steps(d) for d in dirs.split(",")]
        for d in dirs.split(","):
            if os.path.exists(os.path.join(d, "meta.json")):
                metas.append(json.load(open(os.path.join(d, "meta.json"))))
        curves = [c for c in curves if c]
        if not curves:
            continue
        end = min(c[-1][0] for c in curves)
        xs = [end * (i + 1) / 60 for i in range(60)]

        def at(c, x, j):
            v = math.nan
            for st, *vals in c:
                if st > x:
                    break
                v = vals[j]
            return v
        for ax, j in ((a_s, 0), (a_t, 1)):
            med, lo, hi = [], [], []
            for x in xs:
                vs = sorted(v for v in (at(c, x, j) for c in curves) if not math.isnan(v))
                med.append(vs[len(vs) // 2] if len(vs) % 2 else (0.5 * (vs[len(vs) // 2 - 1] + vs[len(vs) // 2]) if vs else math.nan))
                lo.append(vs[0] if vs else math.nan)
                hi.append(vs[-1] if vs else math.nan)
            line, = ax.plot(xs, med, lw=1.5, label=f"{algo} ({len(curves)} seed{'s' if len(curves) > 1 else ''})")
            if len(curves) > 1:
                ax.fill_between(xs, lo, hi, color=line.get_color(), alpha=0.2, lw=0)
    a_s.set_ylabel("success rate (noise-free actor)")
    a_s.set_ylim(-0.03, 1.03)
    a_t.set_ylabel("mean mission time of its successes (s)")
    for ax in (a_s, a_t):
        ax.set_xlabel("environment steps trained")
        ax.ticklabel_format(axis="x", style="sci", scilimits=(0, 0))
        ax.grid(alpha=0.3)
    a_s.legend(fontsize=7)
    fig.suptitle(args.title or "sample efficiency on the trainer's held-out starts (median, range over seeds)", fontsize=10)
    commits = ", ".join(dict.fromkeys(m.get("git_commit", "?") for m in metas))
    bottom = caption_text(fig, f"tdctm commit {commits}; evaluation every 100 episodes on the trainer's "
                               "own 25 starts; each run's command and world are in its meta.json")
    fig.tight_layout(rect=(0, bottom, 1, 0.95))
    save(fig, args.out, svg=False, dpi=80)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("compare")
    c.add_argument("dir")
    c.add_argument("--city")
    c.add_argument("--scenario")
    c.add_argument("--realization", type=int, default=0)
    c.add_argument("--served-by", help="solver whose service times colour the GT markers (default: the first plotted)")
    c.add_argument("--png-only", action="store_true", help="write PNG only, no SVG copies")
    t = sub.add_parser("train")
    t.add_argument("dirs", nargs="+")
    t.add_argument("--labels")
    t.add_argument("--out")
    u = sub.add_parser("curves")
    u.add_argument("runs", nargs="+", help="ALGO=DIR[,DIR...]: one algorithm's training folders (seeds)")
    u.add_argument("--out", required=True)
    u.add_argument("--title")
    a = p.parse_args()
    global PNG_ONLY
    PNG_ONLY = getattr(a, "png_only", False)
    try:
        {"compare": plot_compare, "train": plot_train, "curves": plot_curves}[a.cmd](a)
    except FileNotFoundError as e:
        print(f"plot.py: error: {e.filename}: no such file (is this a tdctm output folder?)", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
