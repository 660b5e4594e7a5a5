#!/usr/bin/env bash
# The sha256 of everything a run writes, less what legitimately changes from run to run, so that
# two runs (two commits, two machines, two thread counts) can be compared byte for byte.
#
#   scripts/output-digests.sh [--per-file] DIR...
#
# DIR is a scenario's output folder (`ugvreg run --out DIR`, or build/scenario/<name> after the
# suite). Without --per-file one line per dataset and per results folder is printed (the sha256 of
# its sorted per-file list); with it, one line per file. Two runs that print the same lines wrote
# the same bytes, with these exceptions, each of which is a clock or a path, never a result:
#   - timing.json and the top-level ugvreg-output.json summaries: timings and absolute paths only;
#   - in other JSON and YAML files, the lines of keys that hold wall-clock times, the git commit
#     or the scenario's path (git_commit, git_modified, scenario, scenario_file, *_s, *_s_*, *seconds*, *_ms*),
#     and whether the map descriptors came from the cache (descriptors_from_cache);
#   - in per-frame CSVs, the columns whose header starts with ms_ (per-frame compute times).
# docs/RESULTS.md ("Byte for byte") lists what a commit printed.
set -euo pipefail

per_file=0
if [[ "${1:-}" == "--per-file" ]]; then
  per_file=1
  shift
fi
if [[ $# -eq 0 ]]; then
  echo "usage: scripts/output-digests.sh [--per-file] DIR..." >&2
  exit 2
fi

volatile_key='"?(git_commit|git_modified|descriptors_from_cache|scenario|scenario_file|[a-z_]*_s(_[a-z_]*)?|[a-z_]*seconds[a-z_]*|[a-z_]*_ms[a-z_]*)"?[[:space:]]*:'

digest_file() {  # the sha256 of a file's comparable content
  local f="$1"
  case "$f" in
    *.json | *.yaml | *.yml) grep -Ev "^[[:space:]]*${volatile_key}" "$f" | sha256sum ;;
    *.csv)
      awk -F, 'NR == 1 { for (i = 1; i <= NF; ++i) keep[i] = ($i !~ /^ms_/) }
               { out = ""; sep = ""
                 for (i = 1; i <= NF; ++i) if (keep[i]) { out = out sep $i; sep = "," }
                 print out }' "$f" | sha256sum ;;
    *) sha256sum < "$f" ;;
  esac | cut -d' ' -f1
}

list_folder() {  # "<digest>  <path relative to the folder>" for every comparable file, sorted
  local root="$1"
  (cd "$root" && find . -type f ! -name timing.json ! -path './ugvreg-output.json' -print | LC_ALL=C sort) |
    while IFS= read -r rel; do
      printf '%s  %s\n' "$(digest_file "$root/$rel")" "${rel#./}"
    done
}

for dir in "$@"; do
  if [[ ! -d "$dir" ]]; then
    echo "output-digests: $dir: not a folder" >&2
    exit 1
  fi
  name=$(basename "$(cd "$dir" && pwd)")
  for part in dataset results; do
    [[ -d "$dir/$part" ]] || continue
    if ((per_file)); then
      list_folder "$dir/$part" | sed "s|  |  $name/$part/|"
    else
      printf '%s  %s/%s\n' "$(list_folder "$dir/$part" | sha256sum | cut -d' ' -f1)" "$name" "$part"
    fi
  done
done
