#!/usr/bin/python3
"""One self-contained HTML page from a `tdctm compare` folder, readable offline.

  scripts/report.py DIR [--out FILE] [--max-realizations N]

The page holds the summary table (every scenario and solver: successes, mean mission time with
its 95 % interval, what decided, whether the city map was read), the mean mission time against
K (or against the scenario), and for each scenario the trajectories of every solver in 3D over
the city's buildings: rotatable and zoomable, one legend entry (a toggle) per solver and
realization, the first realization shown. plotly.js is embedded (Debian's python3-plotly), so
the file needs no network. Default FILE: DIR/report.html.

It reads what `tdctm compare` writes: summary.csv, runs.csv, meta.json and, for the 3D views,
trajectories/ (absent with --no-trajectories) with each scenario's city beside its paths
(trajectories/LABEL.city.json).
"""
import argparse
import csv
import html
import json
import math
import os
import sys

# The solvers' colours: plotly's default qualitative sequence, one per solver in the
# summary's order (the same solver has the same colour in every figure of the page).
PALETTE = ["#636efa", "#ef553b", "#00cc96", "#ab63fa", "#ffa15a", "#19d3f3", "#ff6692",
           "#b6e880", "#ff97ff", "#fecb52"]


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def fnum(s):
    try:
        return float(s)
    except (TypeError, ValueError):
        return math.nan


def safe_name(s):
    """The file-name form of a label, as the harness writes it (outputs.cpp safe_name)."""
    return "".join(c if c.isalnum() or c in "-_.+" else "_" for c in s)


def fmt(x, digits=1):
    return "" if math.isnan(x) else f"{x:.{digits}f}"


def summary_table(summary, runs):
    """The summary as an HTML table, one row per scenario and solver."""
    first_error = {}
    for r in runs:
        if r["status"] != "ok" and r.get("error"):
            first_error.setdefault((r["scenario"], r["solver"]), r["error"])
    head = ["scenario", "solver", "successes", "mission time (s), mean [95 % CI]", "median (s)",
            "energy (kJ)", "prepare (s)", "what decided", "reads the city map"]
    out = ["<table id='summary'><thead><tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in head) +
           "</tr></thead><tbody>"]
    for r in summary:
        mean, lo, hi = (fnum(r[k]) for k in ("mission_time_mean_s", "mission_time_ci_lo_s",
                                             "mission_time_ci_hi_s"))
        time = "" if math.isnan(mean) else f"{mean:.1f} [{fmt(lo)}, {fmt(hi)}]"
        ok = f"{r['successes']}/{r['runs']}"
        err = first_error.get((r["scenario"], r["solver"]))
        if err:
            ok += f" <span class='why' title='{html.escape(err, quote=True)}'>(first failure: " \
                  f"{html.escape(err[:80])})</span>"
        cells = [html.escape(r["scenario"]), f"<code>{html.escape(r['solver'])}</code>", ok, time,
                 fmt(fnum(r["mission_time_median_s"])), fmt(fnum(r.get("energy_mean_j")) / 1000),
                 fmt(fnum(r["prepare_s"]), 2), html.escape(r.get("decided_by", "")),
                 "yes" if r.get("uses_city_map") == "1" else "no"]
        out.append("<tr>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
    out.append("</tbody></table>")
    return "\n".join(out)


def mission_time_figure(go, summary, solvers, colour):
    """Mean mission time with its 95 % interval against K, or against the scenario when the
    scenarios are not a K sweep (then categorical, which also reads at a single K)."""
    scen = list(dict.fromkeys(r["scenario"] for r in summary))
    ks = [s[2:] for s in scen if s.startswith("K=") and "," not in s]
    by_k = len(ks) == len(scen) and len(scen) > 1
    one = len(scen) == 1  # then the solvers side by side, each in its own slot
    fig = go.Figure()
    for so in solvers:
        rows = [r for r in summary if r["solver"] == so and not math.isnan(fnum(r["mission_time_mean_s"]))]
        if not rows:
            continue
        x = [so if one else int(r["K"]) if by_k else r["scenario"] for r in rows]
        y = [fnum(r["mission_time_mean_s"]) for r in rows]
        up = [max(0.0, fnum(r["mission_time_ci_hi_s"]) - v) if not math.isnan(fnum(r["mission_time_ci_hi_s"])) else 0
              for r, v in zip(rows, y)]
        dn = [max(0.0, v - fnum(r["mission_time_ci_lo_s"])) if not math.isnan(fnum(r["mission_time_ci_lo_s"])) else 0
              for r, v in zip(rows, y)]
        fig.add_trace(go.Scatter(x=x, y=y, mode="lines+markers" if by_k else "markers", name=so,
                                 marker=dict(color=colour[so], size=9),
                                 error_y=dict(type="data", array=up, arrayminus=dn, visible=True)))
    if summary and "lower_bound_mean_s" in summary[0]:
        seen = {}
        for r in summary:
            seen.setdefault(r["scenario"], fnum(r["lower_bound_mean_s"]))
        xs = [int(s[2:]) if by_k else s for s in scen]
        ys = [seen[s] for s in scen]
        if one:
            xs, ys = solvers, ys * len(solvers)
        if not all(math.isnan(v) for v in ys):
            fig.add_trace(go.Scatter(x=xs, y=ys, mode="lines+markers" if by_k or one else "markers",
                                     name="lower bound (no policy is faster)",
                                     line=dict(color="black", dash="dash", width=1 if one else 2),
                                     marker=dict(color="black", symbol="line-ew-open", size=14)))
    fig.update_layout(title="Mean mission time over the successful runs (95 % CI)" + (f", {scen[0]}" if one else ""),
                      xaxis_title="number of GTs K" if by_k else "solver" if one else "scenario",
                      yaxis_title="mission time (s)", height=480, template="plotly_white",
                      legend=dict(orientation="h", yanchor="top", y=-0.18))
    if not by_k:
        fig.update_xaxes(type="category")
    return fig


def buildings_mesh(go, buildings):
    """Every building as a box in one mesh (its roof and four walls; the floor is hidden)."""
    xs, ys, zs, i, j, k, inten = [], [], [], [], [], [], []
    # Triangles of a box with corners 0-3 on the ground and 4-7 on the roof, counter-clockwise.
    faces = [(4, 5, 6), (4, 6, 7),  # roof
             (0, 1, 5), (0, 5, 4), (1, 2, 6), (1, 6, 5), (2, 3, 7), (2, 7, 6), (3, 0, 4), (3, 4, 7)]
    for x0, y0, x1, y1, h in buildings:
        base = len(xs)
        for z in (0.0, h):
            for (x, y) in ((x0, y0), (x1, y0), (x1, y1), (x0, y1)):
                xs.append(round(x, 1))
                ys.append(round(y, 1))
                zs.append(round(z, 1))
                inten.append(h)
        for a, b, c in faces:
            i.append(base + a)
            j.append(base + b)
            k.append(base + c)
    return go.Mesh3d(x=xs, y=ys, z=zs, i=i, j=j, k=k, intensity=inten, colorscale="Greys",
                     cmin=0, cmax=max([b[4] for b in buildings] + [1.0]) * 1.6, showscale=False,
                     opacity=0.55, flatshading=True, name="buildings", showlegend=True,
                     hoverinfo="skip")


def trajectory_figure(go, d, label, solvers, colour, max_realizations):
    """The city and every solver's flights of one scenario in 3D, or None (with the reason)."""
    tdir = os.path.join(d, "trajectories")
    city_path = os.path.join(tdir, safe_name(label) + ".city.json")
    if not os.path.exists(city_path):
        return None, f"no {os.path.relpath(city_path, d)} (run compare without --no-trajectories)"
    city = json.load(open(city_path))
    fig = go.Figure()
    fig.add_trace(buildings_mesh(go, city["buildings"]))
    gts = city["gts"]
    fig.add_trace(go.Scatter3d(x=[g[0] for g in gts], y=[g[1] for g in gts], z=[1.0] * len(gts),
                               mode="markers", name=f"GTs ({len(gts)})",
                               marker=dict(symbol="diamond", size=6, color="crimson",
                                           line=dict(color="black", width=1)),
                               text=[f"GT {n}" for n in range(len(gts))], hoverinfo="text"))
    zmax = max([b[4] for b in city["buildings"]] + [1.0])
    for so in solvers:
        f = os.path.join(tdir, f"{safe_name(label)}__{safe_name(so)}.csv")
        if not os.path.exists(f):
            continue
        by_real = {}
        for r in read_csv(f):
            by_real.setdefault(int(r["realization"]), []).append(r)
        for n, real in enumerate(sorted(by_real)[:max_realizations]):
            pts = by_real[real]
            zmax = max(zmax, max(fnum(p["z"]) for p in pts))
            done = pts[-1]["served"] == str(len(gts))
            fig.add_trace(go.Scatter3d(
                x=[round(fnum(p["x"]), 1) for p in pts], y=[round(fnum(p["y"]), 1) for p in pts],
                z=[round(fnum(p["z"]), 1) for p in pts], mode="lines",
                line=dict(color=colour[so], width=4), legendgroup=so,
                legendgrouptitle_text=so if n == 0 else None,
                name=f"realization {real} ({fnum(pts[-1]['time_s']):.0f} s"
                     f"{'' if done else ', not all served'})",
                visible=True if n == 0 else "legendonly",
                text=[f"{so}<br>t = {fnum(p['time_s']):.1f} s, served {p['served']}" for p in pts],
                hoverinfo="text"))
    area = city["area_m"]
    fig.update_layout(
        title=f"Trajectories, {label} (click a legend entry to show or hide a flight)",
        height=760, template="plotly_white", margin=dict(l=0, r=0, t=50, b=0),
        legend=dict(groupclick="toggleitem", itemsizing="constant"),
        scene=dict(xaxis=dict(title="x (m)", range=[0, area]), yaxis=dict(title="y (m)", range=[0, area]),
                   zaxis=dict(title="z (m)", range=[0, zmax * 1.05]), aspectmode="manual",
                   aspectratio=dict(x=1, y=1, z=max(0.15, min(1.0, zmax * 1.05 / area * 2)))))
    return fig, ""


def build(d, out, max_realizations):
    try:
        import plotly
        import plotly.graph_objects as go
        import plotly.io as pio
        import plotly.offline
    except ImportError:
        raise SystemExit("report.py: error: needs plotly (Debian: apt-get install python3-plotly; "
                         "scripts/setup-deps installs it) for the interpreter " + sys.executable)
    meta = json.load(open(os.path.join(d, "meta.json")))
    summary = read_csv(os.path.join(d, "summary.csv"))
    runs = read_csv(os.path.join(d, "runs.csv"))
    solvers = list(dict.fromkeys(r["solver"] for r in summary))
    colour = {so: PALETTE[n % len(PALETTE)] for n, so in enumerate(solvers)}
    scen = list(dict.fromkeys(r["scenario"] for r in summary))

    def div(fig):
        return pio.to_html(fig, include_plotlyjs=False, full_html=False,
                           config={"displaylogo": False, "responsive": True})

    parts = [f"<h2>Summary</h2>\n{summary_table(summary, runs)}",
             f"<h2>Mission time</h2>\n{div(mission_time_figure(go, summary, solvers, colour))}",
             "<h2>Trajectories in 3D</h2>"]
    for label in scen:
        fig, why = trajectory_figure(go, d, label, solvers, colour, max_realizations)
        parts.append(div(fig) if fig else f"<p class='note'>{html.escape(label)}: no 3D view: {html.escape(why)}</p>")
    hashes = ", ".join(f"{s.get('label', '')} {s.get('scenario_hash', '')}" for s in meta.get("scenarios", []))
    page = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>tdctm compare: {html.escape(os.path.basename(os.path.abspath(d)))}</title>
<style>
body {{ font-family: sans-serif; margin: 1.5em; color: #222; }}
table {{ border-collapse: collapse; font-size: 0.85em; }}
th, td {{ border: 1px solid #ccc; padding: 0.25em 0.5em; text-align: left; vertical-align: top; }}
th {{ background: #f3f3f3; }}
.why, .note, .prov {{ color: #666; font-size: 0.9em; }}
code {{ font-size: 0.95em; }}
</style>
<script type="text/javascript">{plotly.offline.get_plotlyjs()}</script>
</head><body>
<h1>tdctm compare</h1>
<p class="prov"><code>{html.escape(meta.get("command", ""))}</code><br>
tdctm {html.escape(str(meta.get("tdctm_version", "?")))}, commit {html.escape(str(meta.get("git_commit", "?")))};
scenarios: {html.escape(hashes)}; {html.escape(str(meta.get("realizations", "?")))} realizations each;
plotly {html.escape(plotly.__version__)}.</p>
{chr(10).join(parts)}
</body></html>
"""
    tmp = out + ".tmp"
    with open(tmp, "w") as f:
        f.write(page)
    os.replace(tmp, out)  # whole or not at all
    print(f"wrote {out}")


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("dir")
    p.add_argument("--out", help="the HTML file (default DIR/report.html)")
    p.add_argument("--max-realizations", type=int, default=1000,
                   help="realizations per solver in each 3D view (default: every one)")
    a = p.parse_args()
    if a.max_realizations < 1:
        print(f"report.py: error: --max-realizations = {a.max_realizations}: must be >= 1", file=sys.stderr)
        return 2
    try:
        build(a.dir, a.out or os.path.join(a.dir, "report.html"), a.max_realizations)
    except FileNotFoundError as e:
        print(f"report.py: error: {e.filename}: no such file (is this a tdctm compare folder?)", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
