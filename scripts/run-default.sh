#!/usr/bin/env bash
# The main job on the bundled default scenario: simulate it, localize the robot with RANGE and
# with RANGE-SEMANTIC (oracle labels), evaluate both. Usage: bash scripts/run-default.sh [out-dir]
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out/default}
ugvreg=build/tools/ugvreg
export MESA_SHADER_CACHE_DISABLE=true
$ugvreg simulate --scenario scenarios/default.yaml --out "$out/dataset"
$ugvreg localize --dataset "$out/dataset" --method range --out "$out/range" --heatmaps 10,60
$ugvreg evaluate --dataset "$out/dataset" --estimates "$out/range"
$ugvreg localize --dataset "$out/dataset" --method range-semantic --semantics oracle --out "$out/range-semantic-oracle" --heatmaps 10,60
$ugvreg evaluate --dataset "$out/dataset" --estimates "$out/range-semantic-oracle"
echo "done: dataset $out/dataset, estimates and pictures in $out/range and $out/range-semantic-oracle"
