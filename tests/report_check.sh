#!/usr/bin/env bash
# ctest Report.OpensInHeadlessChromium: `tdctm compare` writes its figures and report.html by
# itself; the report opens offline in a real browser (headless Chromium, software WebGL) with
# no console message from the page, and its DOM holds the summary table, the mission-time
# figure and a WebGL 3D view with one legend entry per solver and realization. A page with a
# planted console error must fail the same check (so the check can fail).
set -euo pipefail
work="$1"
rm -rf "$work"
mkdir -p "$work"
fail() { echo "Report.OpensInHeadlessChromium: $*" >&2; exit 1; }
command -v chromium >/dev/null || fail "no chromium (scripts/setup-deps installs it)"
"$TDCTM_BIN" compare --solvers greedy,scan --K 6 --realizations 2 --out "$work/cmp" --quiet \
  > /dev/null 2> "$work/compare.err" || { cat "$work/compare.err" >&2; fail "compare failed"; }
grep -q "report.html" "$work/compare.err" || { cat "$work/compare.err" >&2; fail "compare did not say it wrote report.html"; }
for f in report.html fig_mission_time.png fig_trajectories_2d.png fig_trajectories_3d.svg; do
  [ -s "$work/cmp/$f" ] || fail "compare wrote no $f"
done
grep -q "https://cdn" "$work/cmp/report.html" && grep -q '<script src="http' "$work/cmp/report.html" \
  && fail "report.html loads a script from the network"

# Loads a page in headless Chromium: DOM after the scripts ran in DIR/dom.html, the browser's
# log (console messages included) in DIR/log.txt, a screenshot in DIR/shot.png.
browse() {
  local page="$1" dir="$2"
  mkdir -p "$dir"
  local flags=(--headless=new --no-sandbox --disable-gpu --enable-unsafe-swiftshader
               --no-first-run --user-data-dir="$dir/profile" --window-size=1300,1800
               --virtual-time-budget=15000)
  timeout 120 chromium "${flags[@]}" --enable-logging=stderr --v=0 --dump-dom "file://$page" \
    > "$dir/dom.html" 2> "$dir/log.txt" || fail "chromium did not load $page"
  timeout 120 chromium "${flags[@]}" --screenshot="$dir/shot.png" "file://$page" \
    > /dev/null 2>&1 || fail "chromium took no screenshot of $page"
}
# The page's console messages, without the notes software WebGL itself logs about its speed
# (GL driver performance messages, the Canvas2D readback hint): those come from the browser's
# renderer, not from the page.
console_of() {
  grep 'CONSOLE' "$1/log.txt" | grep -v -e 'GL Driver Message' -e 'willReadFrequently' || true
}

browse "$work/cmp/report.html" "$work/browser"
msgs=$(console_of "$work/browser")
[ -z "$msgs" ] || fail "the report logged to the console: $msgs"

/usr/bin/python3 - "$work/browser/dom.html" "$work/browser/shot.png" <<'PY'
import re, sys, zlib, struct
dom = open(sys.argv[1]).read()
def need(cond, what):
    if not cond:
        sys.exit(f"Report.OpensInHeadlessChromium: {what}")
table = re.search(r"<table id=\"summary\">(.*?)</table>", dom, re.S)
need(table, "no summary table in the DOM")
rows = re.findall(r"<tr>(.*?)</tr>", table.group(1), re.S)
need(len(rows) == 3, f"summary table: {len(rows)} rows, want a header and 2 solvers")
need("greedy" in rows[1] and "scan" in rows[2], "summary table: the solvers' rows are missing")
plots = dom.count('class="plotly-graph-div')
need(plots == 2, f"{plots} plotly figures rendered, want 2 (mission time, 3D view)")
scene = re.search(r'<div id="scene"[^>]*>(.{0,4000})', dom, re.S)
need(scene and "<canvas" in scene.group(1), "the 3D view (plotly's scene) holds no WebGL canvas")
legend = re.findall(r'class="legendtext"[^>]*>([^<]*)<', dom)
for want in ("buildings", "GTs (6)", "realization 0", "realization 1"):
    need(any(want in t for t in legend), f"legend has no entry '{want}': {legend}")
need(sum(t.startswith("realization") for t in legend) == 4,
     f"want one legend entry per solver and realization (2 x 2): {legend}")
groups = re.findall(r'class="legendtext"[^>]*>(greedy|scan)<', dom)
# Each solver twice: in the mission-time legend and as its group's title in the 3D view.
need(sorted(groups) == ["greedy", "greedy", "scan", "scan"], f"legend entries of the solvers: {groups}")
# The screenshot is a real picture (many colours), not a blank page.
png = open(sys.argv[2], "rb").read()
need(png[:8] == b"\x89PNG\r\n\x1a\n", "the screenshot is no PNG")
w, h = struct.unpack(">II", png[16:24])
idat = b"".join(png[i + 8:i + 8 + struct.unpack(">I", png[i:i + 4])[0]]
                for i in [m.start() - 4 for m in re.finditer(b"IDAT", png)])
raw = zlib.decompress(idat)
need(len(set(raw[::97])) > 40, "the screenshot is nearly uniform")
print(f"Report: DOM ok ({len(legend)} legend entries), screenshot {w} x {h}")
PY

# The console check catches a page's error: the same report with one planted.
sed 's|<body>|<body><script>console.error("planted error")</script>|' "$work/cmp/report.html" \
  > "$work/planted.html"
browse "$work/planted.html" "$work/planted"
console_of "$work/planted" | grep -q "planted error" || fail "the console check missed a planted error"
echo "Report.OpensInHeadlessChromium: ok"
