#!/bin/sh
# ctest entry mcap:independent-reader (docs/INTEROP.md, "Verified against"): Foxglove's MCAP and
# ROS 2 libraries (tests/mcap_check/check_mcap.cjs) check the bags ugvreg export-mcap writes (zstd,
# lz4, uncompressed; with estimates), and write a bag that ugvreg import-mcap must read exactly.
# Usage: run.sh UGVREG_EXE SOURCE_DIR MODULES_DIR WORK_DIR. Exit 77 (ctest: skipped) only where
# node is missing; node without the modules is a failure (scripts/setup.sh installs them).
set -eu
ugvreg=$1 src=$2 modules=$3 work=$4
if ! command -v node >/dev/null 2>&1; then
  echo "SKIPPED: node is not installed, so the independent MCAP reader (@mcap/core) cannot run; scripts/setup.sh installs nodejs and npm"
  exit 77
fi
for p in @mcap/core @mcap/nodejs @mcap/support @foxglove/rosmsg @foxglove/rosmsg2-serialization; do
  if [ ! -f "$modules/node_modules/$p/package.json" ]; then
    echo "FAIL: $modules/node_modules/$p is missing: run scripts/setup.sh (it runs npm ci there from tests/mcap_check/package.json)"
    exit 1
  fi
done
check="node $src/tests/mcap_check/check_mcap.cjs $modules"
rm -rf "$work" && mkdir -p "$work"
trap 'rm -rf "$work"' EXIT
cat > "$work/tiny.yaml" <<'YAML'
format: ugvreg-scenario-1
name: tiny
seed: 1
scene:
  generate: {seed: 7, size_m: 60, num_vehicles: 4, num_containers: 1}
route:
  waypoints_m: [[14, 30], [30, 30], [30, 42]]
  speed_mps: 2.0
frames: {period_s: 1.0}
camera: {width_px: 160, height_px: 120, hfov_deg: 90}
localizer: {num_particles: 200}
YAML
printf '%s\n' "index,t_s,status,x_m,y_m,yaw_rad,cov_xx_m2,cov_xy_m2,cov_yy_m2,yaw_sigma_rad" \
  "0,0.0,localizing,,,,,,," "1,1.0,tracking,15.5,30.2,0.1,0.25,0.01,0.3,0.05" "2,2.0,lost,16.5,30.1,0.12,4.0,0.0,4.0,0.5" > "$work/estimates.csv"
"$ugvreg" simulate --scenario "$work/tiny.yaml" --out "$work/ds" > /dev/null 2>&1
frames=$(($(wc -l < "$work/ds/sensor/frames.csv") - 1))
for c in zstd lz4 none; do
  "$ugvreg" export-mcap --dataset "$work/ds" --out "$work/ds_$c.mcap" --compression $c --estimates "$work/estimates.csv"
  $check check "$work/ds_$c.mcap" /velodyne_points=$frames /camera/image_raw/compressed=$frames /odom=$frames \
    /tf=$((2 * frames)) /gps/fix=$frames /tf_static=1 /ugvreg/estimate=2 /ugvreg/estimate/status=3
done
$check write "$work/driver.mcap" "$work/driver.json"
"$ugvreg" import-mcap --mcap "$work/driver.mcap" --out "$work/driver_ds" --every 10
$check check-import "$work/driver_ds" "$work/driver.json"
echo "mcap:independent-reader: all checks passed"
