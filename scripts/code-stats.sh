#!/usr/bin/env bash
# The house's numbers (docs/ARCHITECTURE.md): the largest source files and the longest functions of
# the C++ sources git tracks, for a before/after comparison of a refactoring.
#   scripts/code-stats.sh [N]      (N rows of each list, default 10; needs universal-ctags)
set -euo pipefail
cd "$(dirname "$0")/.."
n=${1:-10}
files=$(git ls-files 'common/*.hpp' 'sim/*.cpp' 'sim/*.hpp' 'localizer/*.cpp' 'localizer/*.hpp' 'tools/*.cpp' 'tools/*.hpp')
echo "# largest library and tool sources (lines)"
# shellcheck disable=SC2086
wc -l $files | grep -v ' total$' | sort -rn | head -n "$n"
echo "# files over 500 lines: $(wc -l $files | grep -v ' total$' | awk '$1 > 500' | wc -l) of $(echo "$files" | wc -w)"
echo "# longest functions (lines, file:line name)"
# shellcheck disable=SC2086
ctags --c++-kinds=f --fields=+ne --output-format=u-ctags -o - $files 2>/dev/null |
  awk -F'\t' '{ line = 0; end = 0
                for (i = 4; i <= NF; ++i) { if ($i ~ /^line:/) line = substr($i, 6); if ($i ~ /^end:/) end = substr($i, 5) }
                if (end > 0) print end - line + 1, $2 ":" line, $1 }' |
  sort -rn | head -n "$n"
