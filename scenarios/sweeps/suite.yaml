# The regression suite's scenarios at the paper's 20 runs (docs/SWEEPS.md): one shard per
# scenario and ten seeds.
format: ugvreg-sweep-1
name: suite
scenarios: [../default.yaml, ../winter.yaml, ../paper-site.yaml, ../moved-vehicles.yaml, ../new-obstacles.yaml,
            ../heavy-drift.yaml, ../dropout.yaml, ../second-site.yaml, ../kidnap.yaml, ../slam-reset.yaml, ../blackout.yaml]
seeds: 20
seeds_per_shard: 10
