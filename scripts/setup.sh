#!/usr/bin/env bash
# Installs every Debian 12 package ugvreg needs, then configures and builds it.
# Usage: bash scripts/setup.sh [build-dir]        (as root, or with sudo available)
# Environment: UGVREG_BUILD_TYPE (default Release), UGVREG_CMAKE_ARGS (extra cmake flags).
set -euo pipefail
cd "$(dirname "$0")/.."
build_dir=${1:-build}

packages=(
  g++ cmake ninja-build pkg-config
  clang-format  # the meta:format test (scripts/format.sh)
  libembree-dev libeigen3-dev libopencv-dev libosmesa6-dev libtinyobjloader-dev catch2
  libyaml-cpp-dev libcli11-dev nlohmann-json3-dev libtbb-dev libbenchmark-dev
  liblzf-dev  # PCL's binary_compressed PCDs
  libzstd-dev liblz4-dev  # compressed MCAP chunks (ROS 2 bags)
  tcpdump gdal-bin  # used by the interop tests to check our pcap and GeoTIFF output
  chromium  # headless, by the report test (tests/report_check) that loads run's HTML report
  slurm-wlm munge parallel  # sweep engines (docs/SWEEPS.md); the sweep:engines test starts a one-node Slurm cluster
)
# Node.js and npm run the independent MCAP reader of the interop test (tests/mcap_check); a machine
# that has node and npm already keeps its own.
command -v node >/dev/null 2>&1 && command -v npm >/dev/null 2>&1 || packages+=(nodejs npm)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
if ((${#missing[@]})); then
  sudo=""; [ "$(id -u)" -eq 0 ] || sudo=sudo
  echo "setup: installing ${missing[*]}"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

export MESA_SHADER_CACHE_DISABLE=true
cmake -S . -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE="${UGVREG_BUILD_TYPE:-Release}" ${UGVREG_CMAKE_ARGS:-}
cmake --build "$build_dir" -j"$(nproc)"

# @mcap/core and friends, pinned by tests/mcap_check/package-lock.json, into BUILD/mcap-node.
mkdir -p "$build_dir/mcap-node"
cp tests/mcap_check/package.json tests/mcap_check/package-lock.json "$build_dir/mcap-node/"
(cd "$build_dir/mcap-node" && npm ci --ignore-scripts --no-audit --no-fund --loglevel=error)
