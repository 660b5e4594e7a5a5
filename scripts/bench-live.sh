#!/usr/bin/env bash
# The live mode's latency (docs/BENCHMARKS.md, "The whole frame"): replays DATASET into a new
# folder at RATE times its frames' real times while `localize --follow` (pinned to CPU 0)
# localizes it as it grows, then prints the follower's frame, skip and latency figures from its
# summary.json. The descriptor cache is warmed first by a batch run, as a robot would have it.
# Usage: scripts/bench-live.sh DATASET MODELS RATE OUT   (OUT must not exist)
set -euo pipefail
if [ $# -ne 4 ]; then
  echo "usage: scripts/bench-live.sh DATASET MODELS RATE OUT" >&2
  exit 2
fi
dataset=$1 models=$2 rate=$3 out=$4
ugvreg=${UGVREG:-$(dirname "$0")/../build/tools/ugvreg}
if [ -e "$out" ]; then
  echo "bench-live: $out exists; give a new folder" >&2
  exit 2
fi
mkdir -p "$out"
lscpu | grep 'Model name' | tee "$out/machine.txt"
"$ugvreg" localize --dataset "$dataset" --method range-semantic --models "$models" --out "$out/warm" > "$out/warm.log" 2>&1
"$ugvreg" replay --dataset "$dataset" --out "$out/live" --rate "$rate" > "$out/replay.log" 2>&1 &
replay=$!
until [ -d "$out/live" ]; do sleep 0.05; done
taskset -c 0 "$ugvreg" localize --follow --dataset "$out/live" --method range-semantic --models "$models" \
  --out "$out/follow" --idle-timeout 5 > "$out/follow.log" 2>&1
wait "$replay"
python3 - "$out/follow/summary.json" <<'EOF'
import json, sys
s = json.load(open(sys.argv[1]))
print("frames processed %d, skipped %d %s" % (s["frames"], s["frames_skipped"], s["skipped"]))
print("latency ms: median %.1f, p95 %.1f, max %.1f" % (s["latency_ms_median"], s["latency_ms_p95"], s["latency_ms_max"]))
EOF
