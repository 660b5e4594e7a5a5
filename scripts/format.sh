#!/usr/bin/env bash
# Formats every C++ file git tracks with clang-format and the repository's .clang-format (Google
# style, 100 columns). The meta:format test checks the same in CI.
set -euo pipefail
cd "$(dirname "$0")/.."
git ls-files -z '*.cpp' '*.hpp' '*.h' | xargs -0 clang-format -i
