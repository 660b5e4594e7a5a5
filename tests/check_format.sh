#!/bin/sh
# meta:format — every C++ file git tracks is as clang-format (the repository's .clang-format,
# Debian 12's clang-format 14) writes it. Fix a failure with scripts/format.sh.
# Usage: check_format.sh SOURCE_DIR
set -eu
cd "$1"
if ! git rev-parse --is-inside-work-tree >/dev/null 2>&1; then
  echo "meta:format: $1 is not a git checkout; nothing to check" >&2
  exit 0
fi
files=$(git ls-files '*.cpp' '*.hpp' '*.h')
bad=$(printf '%s\n' $files | xargs clang-format --dry-run 2>&1 | sed -n 's/^\([^:]*\):[0-9]*:[0-9]*: warning:.*/\1/p' | sort -u)
if [ -n "$bad" ]; then
  echo "meta:format: not as clang-format writes them (run scripts/format.sh):"
  printf '  %s\n' $bad
  exit 1
fi
echo "meta:format: $(printf '%s\n' $files | grep -c .) files as clang-format writes them"
