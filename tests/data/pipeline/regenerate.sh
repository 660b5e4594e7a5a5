#!/bin/sh
# Regenerates the committed localizer fixture (README.md) from scenario.yaml with the simulator:
#   sh tests/data/pipeline/regenerate.sh build/tools/ugvreg
# It keeps only what tests/test_pipeline.cpp reads: sensor/ without lidar.pcap and the
# rasters' world files, and truth/poses.txt.
set -eu
ugvreg=$1
here=$(cd "$(dirname "$0")" && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$ugvreg" --threads 1 simulate --scenario "$here/scenario.yaml" --out "$work/ds" >/dev/null
rm -rf "$here/dataset"
mkdir -p "$here/dataset/sensor/aerial" "$here/dataset/truth"
cp "$work/ds/sensor/calibration.yaml" "$work/ds/sensor/frames.csv" "$work/ds/sensor/slam.txt" \
  "$here/dataset/sensor/"
cp -r "$work/ds/sensor/scans" "$here/dataset/sensor/"
cp "$work/ds/sensor/aerial/map.yaml" "$work/ds/sensor/aerial/orthophoto.png" \
  "$work/ds/sensor/aerial/dem.tiff" "$here/dataset/sensor/aerial/"
cp "$work/ds/truth/poses.txt" "$here/dataset/truth/"
