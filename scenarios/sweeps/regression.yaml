# The regression suite as one sweep: every scenario of scenarios/checks/ at seeds 1..3 in one
# shard each, exactly as its ctest entry runs it (`ugvreg run --runs 3`); the baselines in
# scenarios/baselines/ are made from it by scripts/sweep-refresh-baselines.sh (docs/SWEEPS.md).
format: ugvreg-sweep-1
name: regression
scenarios: [../default.yaml, ../winter.yaml, ../paper-site.yaml, ../moved-vehicles.yaml, ../new-obstacles.yaml,
            ../heavy-drift.yaml, ../dropout.yaml, ../second-site.yaml, ../kidnap.yaml, ../slam-reset.yaml, ../blackout.yaml,
            ../campus.yaml]
seeds: 3
