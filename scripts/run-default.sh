#!/usr/bin/env bash
# The main job on the bundled default scenario: simulate it, train the segmenters on other
# generated sites, run RANGE, RANGE-FULL, RANGE-SEMANTIC and RANGE-SEMANTIC-FULL over 5 seeds,
# write metrics.json and an HTML report. Usage: bash scripts/run-default.sh [out-dir]
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out/default}
export MESA_SHADER_CACHE_DISABLE=true
build/tools/ugvreg run --scenario scenarios/default.yaml --runs 5 --out "$out"
