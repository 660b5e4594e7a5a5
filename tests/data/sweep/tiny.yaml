# The sweep of tests/test_sweep.sh: three scenarios on a short route, two values of the range
# threshold, three seeds; one shard per scenario and grid point (docs/SWEEPS.md).
format: ugvreg-sweep-1
name: tiny
scenarios: [../../../scenarios/default.yaml, ../../../scenarios/second-site.yaml, ../../../scenarios/winter.yaml]
overrides: {route.streets.length_m: 30}
grid:
  localizer.range_threshold_m: [4.0, 4.5]
seeds: 3
