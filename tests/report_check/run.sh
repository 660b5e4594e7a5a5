#!/bin/sh
# ctest entry report:chromium (docs/SCENARIOS.md, "The report"): `ugvreg run` on a tiny scenario
# with a kidnapping, then its report/index.html loaded in headless Chromium (Debian's chromium,
# installed by scripts/setup.sh). Fails on any console message or failed load, on an <img> that
# does not decode (or decodes to another size than the page states), on a link to a missing file.
# Leaves WORK_DIR/report.png, a screenshot of the page, and the report itself in WORK_DIR/out.
# Usage: run.sh UGVREG_EXE WORK_DIR
set -eu
ugvreg=$1 work=$2
if ! command -v chromium >/dev/null 2>&1; then
  echo "FAIL: chromium is not installed: scripts/setup.sh installs it"
  exit 1
fi
rm -rf "$work" && mkdir -p "$work"
cat > "$work/tiny.yaml" <<'YAML'
format: ugvreg-scenario-1
name: tiny-kidnap
seed: 1
scene:
  generate: {seed: 7, size_m: 60, num_vehicles: 4, num_containers: 1}
route:
  waypoints_m: [[14, 30], [30, 30], [30, 42]]
  speed_mps: 1.0
frames: {period_s: 1.0}
camera: {width_px: 160, height_px: 120, hfov_deg: 90}
localizer: {num_particles: 200}
faults:
  - {type: kidnap, t_s: 20, waypoints_m: [[14, 30], [26, 30]]}
YAML
if ! "$ugvreg" run --scenario "$work/tiny.yaml" --runs 2 --semantics oracle --out "$work/out" > "$work/run.log" 2>&1; then
  cat "$work/run.log"
  echo "FAIL: ugvreg run"
  exit 1
fi
report=$work/out/results/report
browse() {  # chromium's headless mode, its own profile, console messages on stderr
  chromium --headless --no-sandbox --disable-gpu --user-data-dir="$work/profile" --enable-logging=stderr --v=0 \
    --window-size=1400,4000 "$@"
}
status=0
browse --screenshot="$work/report.png" "file://$report/index.html" > "$work/screenshot.log" 2>&1 || status=1
# A copy beside the page (same relative paths) with a script that lists, once everything has
# loaded, each image's source and decoded size into the DOM that --dump-dom prints.
{
  sed 's#</body></html>##' "$report/index.html"
  cat <<'HTML'
<script>window.addEventListener("load", () => {
  const p = document.createElement("pre");
  p.id = "image-check";
  p.textContent = [...document.images].map(i => "IMAGE " + i.getAttribute("src") + " " + (i.complete ? i.naturalWidth : 0) + "x" +
    i.naturalHeight + " " + i.getAttribute("width") + "x" + i.getAttribute("height")).join("\n") + "\nLOADED";
  document.body.appendChild(p);
});</script></body></html>
HTML
} > "$report/check.html"
browse --virtual-time-budget=10000 --dump-dom "file://$report/check.html" > "$work/dom.html" 2> "$work/dom.log" || status=1
rm -f "$report/check.html"
if [ $status -ne 0 ]; then
  cat "$work/screenshot.log" "$work/dom.log"
  echo "FAIL: chromium exited with an error"
  exit 1
fi
# Console messages (the page writes none) and failed loads; D-Bus and GPU noise aside.
if grep -E 'CONSOLE|ERR_|Failed to load|Not allowed to load' "$work/screenshot.log" "$work/dom.log"; then
  echo "FAIL: console messages or failed loads above"
  exit 1
fi
# What the script wrote (the <pre> it added), not the script's own text.
sed -n '/<pre id="image-check">/,/<\/pre>/p' "$work/dom.html" | sed 's#.*<pre id="image-check">##; s#</pre>.*##' > "$work/images.txt"
grep -qx LOADED "$work/images.txt" || { echo "FAIL: the page's load event did not come"; exit 1; }
images=$(grep -c '^IMAGE ' "$work/images.txt" || true)
pngs=$(ls "$report" | grep -c '^figure-.*\.png$' || true)
tags=$(grep -o '<img ' "$report/index.html" | wc -l)
if [ "$images" -eq 0 ] || [ "$images" -ne "$pngs" ] || [ "$images" -ne "$tags" ]; then
  echo "FAIL: $tags <img> tags, $images images in the DOM, $pngs figure PNGs"
  exit 1
fi
if grep '^IMAGE ' "$work/images.txt" | awk '{ split($3, d, "x"); if (d[1] <= 0 || $3 != $4) { print; bad = 1 } } END { exit !bad }'; then
  echo "FAIL: the images above did not decode, or not to the size the page states"
  exit 1
fi
for f in $(grep -o 'href="\.\./[^"]*"' "$report/index.html" | sed 's#href="\.\./##; s#"$##'); do
  [ -f "$work/out/results/$f" ] || { echo "FAIL: the page links ../$f, which is missing"; exit 1; }
done
grep -q 'href="../metrics.json"' "$report/index.html" || { echo "FAIL: no link to metrics.json"; exit 1; }
[ -s "$work/report.png" ] || { echo "FAIL: no screenshot"; exit 1; }
rm -rf "$work/profile"  # Chromium's; the screenshot and the report stay
echo "report:chromium: $images images decoded, no console messages; screenshot $work/report.png"
