#!/usr/bin/env bash
# A sweep on real engines (docs/SWEEPS.md): tests/data/sweep/tiny.yaml (3 scenarios x 2 grid
# points x 3 seeds, 6 shards) planned and prepared once, then run
#   - sequentially (`ugvreg sweep run --plan P`),
#   - through GNU parallel (scripts/sweep-parallel.sh),
#   - as a Slurm job array on a single-node cluster started here (scripts/slurm/local-cluster.sh,
#     scripts/slurm/submit.sh: prepare job, array with --dependency=afterok, aggregate job),
#   - sequentially with shard 2 killed by SIGKILL mid-run, then resumed;
# and every aggregate/metrics.json must be byte-identical to the sequential one (timings are in
# timing.json). After the kill only shard 2 runs again. Missing slurm or parallel is a failure.
# Usage: test_sweep.sh UGVREG SOURCE_DIR MODELS_DIR SCRATCH_DIR   (as root, like CI)
set -euo pipefail
ugvreg_built=$1 src=$2 models=$3 w=$4
fail() { echo "FAIL: $*" >&2; exit 1; }
for p in parallel sbatch squeue scontrol slurmctld slurmd munged; do
  command -v "$p" >/dev/null || fail "'$p' not found: this test needs GNU parallel, slurm-wlm and munge (bash scripts/setup.sh installs them)"
done
[ "$(id -u)" -eq 0 ] || fail "must run as root (it starts slurmd), as CI does"
rm -rf "$w"
mkdir -p "$w"
# A copy of the program: a relink while the test runs must not change it under the engines.
cp "$ugvreg_built" "$w/ugvreg"
u=$w/ugvreg
export LP_NUM_THREADS=1 MESA_SHADER_CACHE_DISABLE=true

"$u" --version | grep -Eq '^ugvreg [0-9]+\.[0-9]+\.[0-9]+ \(commit ([0-9a-f]{12}|unknown)(, modified)?\)$' || fail "ugvreg --version: $("$u" --version)"
"$u" sweep plan --sweep "$src/tests/data/sweep/tiny.yaml" --out "$w/base" --models "$models" --cache "$w/cache"
[ "$("$u" sweep list --plan "$w/base" | wc -l)" -eq 6 ] || fail "tiny.yaml should expand to 6 shards"
# The plan is deterministic: planning again into another folder gives the same plan.json.
"$u" sweep plan --sweep "$src/tests/data/sweep/tiny.yaml" --out "$w/again" --models "$models" --cache "$w/cache" >/dev/null
cmp <(grep -v git_ "$w/base/plan.json") <(grep -v git_ "$w/again/plan.json") || fail "two plans of one sweep differ"
"$u" sweep prepare --plan "$w/base"
[ "$(ls -d "$w"/base/datasets/*/ | wc -l)" -eq 3 ] || fail "3 scenarios with localizer-only grid points need 3 datasets"
grep -q '^  git_commit: ' "$w"/base/datasets/default-*/dataset.yaml || fail "dataset.yaml does not record the build's commit"
# Four copies of the prepared plan, hard-linked (shards only add files; every file they replace is
# replaced by a rename, never rewritten in place).
for e in seq par slurm kill; do cp -al "$w/base" "$w/$e"; done

echo "== sequential"
"$u" sweep run --plan "$w/seq" | tee "$w/seq.log"
"$u" sweep aggregate --plan "$w/seq" >/dev/null
[ "$(grep -c ': ran in' "$w/seq.log")" -eq 6 ] || fail "the sequential run did not run 6 shards"

echo "== GNU parallel"
UGVREG=$u bash "$src/scripts/sweep-parallel.sh" "$w/par" 2 >/dev/null
cmp "$w/seq/aggregate/metrics.json" "$w/par/aggregate/metrics.json" || fail "GNU parallel's metrics.json differs from the sequential one"

echo "== Slurm job array"
cluster=$w/cluster
trap 'bash "$src/scripts/slurm/local-cluster.sh" stop "$cluster" || true' EXIT
eval "$(bash "$src/scripts/slurm/local-cluster.sh" start "$cluster")"
read -r prepare array aggregate < <(UGVREG=$u bash "$src/scripts/slurm/submit.sh" "$w/slurm")
echo "jobs: prepare $prepare, array $array, aggregate $aggregate"
scontrol show job "$array" | grep -q "Dependency=afterok:$prepare" || fail "the array does not wait for the prepare job"
# Job states, one per job or array task, sorted and unique ("COMPLETED", "PENDING RUNNING", ...).
states() { scontrol -o show job "$1" 2>/dev/null | grep -o 'JobState=[A-Z_]*' | cut -d= -f2 | sort -u | tr '\n' ' '; }
for _ in $(seq 600); do
  [ "$(states "$aggregate")" = "COMPLETED " ] && break
  case "$(states "$prepare")$(states "$array")$(states "$aggregate")" in
    *FAILED*|*CANCELLED*|*TIMEOUT*|*NODE_FAIL*|*OUT_OF_MEMORY*) break ;;
  esac
  sleep 0.5
done
for j in $prepare $array $aggregate; do
  [ "$(states "$j")" = "COMPLETED " ] || { cat "$w"/slurm/slurm-*.out >&2; fail "Slurm job $j: states '$(states "$j")', not all COMPLETED"; }
done
[ "$(ls "$w"/slurm/slurm-shard-"${array}"_*.out | wc -l)" -eq 6 ] || fail "the job array did not run 6 tasks"
[ "$(cat "$w"/slurm/slurm-shard-*.out | grep -c ': ran in')" -eq 6 ] || fail "the array tasks did not run the 6 shards"
cmp "$w/seq/aggregate/metrics.json" "$w/slurm/aggregate/metrics.json" || fail "Slurm's metrics.json differs from the sequential one"

echo "== kill -9 and resume"
"$u" sweep run --plan "$w/kill" --shard 3 --shard 4 --shard 5 --shard 0 --shard 1 >/dev/null
"$u" sweep run --plan "$w/kill" --shard 2 > "$w/kill1.log" 2>&1 &
pid=$!
for _ in $(seq 600); do
  compgen -G "$w/kill/shards/.0002.partial-*" >/dev/null && break
  sleep 0.05
done
compgen -G "$w/kill/shards/.0002.partial-*" >/dev/null || fail "shard 2 never started writing"
kill -9 "$pid"
wait "$pid" 2>/dev/null && fail "shard 2 finished before it was killed"
[ ! -e "$w/kill/shards/0002" ] || fail "a killed shard left shards/0002"
before=$(stat -c '%n %i %Y' "$w"/kill/shards/000[01345]/shard.json)
"$u" sweep run --plan "$w/kill" --threads 1 | tee "$w/kill2.log"  # --threads after the command too
[ "$(grep -c 'done, skipped' "$w/kill2.log")" -eq 5 ] || fail "the resumed sweep did not skip the 5 finished shards"
grep -q '^shard 2 .*: ran in' "$w/kill2.log" || fail "the killed shard 2 was not run again"
[ "$(grep -c ': ran in' "$w/kill2.log")" -eq 1 ] || fail "more than the killed shard ran again"
[ "$before" = "$(stat -c '%n %i %Y' "$w"/kill/shards/000[01345]/shard.json)" ] || fail "finished shards were touched"
! compgen -G "$w/kill/shards/.*partial*" >/dev/null || fail "the killed shard's staging folder is left"
"$u" sweep aggregate --plan "$w/kill" >/dev/null
cmp "$w/seq/aggregate/metrics.json" "$w/kill/aggregate/metrics.json" || fail "the resumed sweep's metrics.json differs"

# The aggregate holds what the issue asks of it: per variant and metric mean, median, p95, max,
# stderr, n, and the per-run values; and the sweep page has one row per scenario x point.
grep -q '"p95_truth_m"' "$w/seq/aggregate/metrics.json" || fail "no p95 in metrics.json"
[ "$(grep -c '<tr><td class="l">' "$w/seq/aggregate/index.html")" -eq 6 ] || fail "the sweep page does not have 6 rows"
for link in $(grep -o 'href="[^"]*"' "$w/seq/aggregate/index.html" | sed 's/^href="//; s/"$//'); do
  [ -f "$w/seq/aggregate/$link" ] || fail "the sweep page links to a missing $link"
done
[ "$(grep -o 'href="reports/' "$w/seq/aggregate/index.html" | wc -l)" -eq 6 ] || fail "the sweep page does not link the 6 reports"
echo "PASS"
