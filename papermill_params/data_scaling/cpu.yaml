# The notebook's defaults: real, small results committed under results/data_scaling/cpu/.
# puzzle-3x3 at 0.1M, 0.3M and 1M transitions (shards of 100 play episodes of 1001 rows),
# flow BC and SAC+BC (standard) vs n-step SAC+BC and SHARSA (horizon reduction), [128] * 3
# networks, batch 256, 20K steps, evaluations at step 1 and every 5K with 1 episode per goal
# (5 goals), 2 seeds: 24 runs, two at a time.
# Cost (measured on the shared 2-core machine): generating the 1.1M transitions is ~75
# core-minutes (~244 transitions per core-second: ~40 min on 2 idle cores); a run is ~2-3
# core-minutes when its core is free (training ~300 steps/s; an evaluation is MuJoCo-bound:
# up to 500 steps of 5 environments, ~20 s) and 3-4x that under load. Evaluations were cut to
# one episode per goal and the runs to 20K steps so that data and runs fit in one ~3 h session.
# The run cache and the archive in results/runs/ let it be spread over sessions:
# `python -m hr.sweep --preset cpu --max-runs 6` advances it (finished runs are kept and
# archived, an interrupted run resumes from its last checkpoint), and the notebook run at the
# end (`python -m hr.workbook data_scaling`) reuses every finished run.
preset: cpu
tasks: [puzzle-3x3]
methods: [fbc, sacbc, nsacbc, sharsa]
easy_tasks: []
sizes: [1, 3, 10]
seeds: 2
steps: 20000
eval_interval: 5000
early_step: 5000
eval_episodes: 1
batch_size: 256
hidden: [128, 128, 128]
episodes_per_shard: 100
episode_length: 1001
data_seed: 0
backend: local
workers: 2
threads_per_run: 1
generate_workers: 2
eval_workers: 1
