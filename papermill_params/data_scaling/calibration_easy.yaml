# Calibration of data_scaling's cpu study (issue #32, step 3, the easier task): is cube-single the
# task on which the flat methods also improve with data (the paper's `flat_easy` contrast, which
# it draws on cube-double and puzzle-4x4: too long for 2 cores at this budget)? A committed
# 30K-step run (results/benchmarks/cpu_runs.md, 0.2M transitions, batch 256) read SAC+BC 75% and
# SHARSA 91%, both still rising. Seed 0 of SAC+BC (the flat method of the teaser) at the study's
# largest and smallest sizes: 100 and 3 shards of 10 play episodes of 1001 rows (1M and 0.03M
# transitions, 33x, data seed 0; a size is the first shards of the larger ones), [256]x4 at
# batch 64 (the setting step 1 kept, results/benchmarks/data_scaling_budget.md), the paper's
# settings per method (cube-single stands in to cube-double's: SAC+BC alpha 1), 120K steps
# (step 1's budget), evaluations every 20K from 20K (15 episodes per goal, 75 episodes), so the
# last third (80K-120K) is three rounds. Largest size first:
#
#   nice -n 15 python -m hr.sweep --notebook data_scaling --preset calibration_easy [--max-runs N]
#
# Generating the 1M transitions is about 40-70 core-minutes (the scripted oracle, ~400
# transitions/s per core); its shards are kept as they finish, so a stopped generation resumes.
preset: calibration_easy
tasks: [cube-single]
methods: [sacbc]
easy_tasks: []
sizes: [100, 3]
seeds: 1
steps: 120000
eval_interval: 20000
early_step: 20000
eval_episodes: 15
last_k: 3
batch_size: 64
hidden: [256, 256, 256, 256]
train_overrides: {eval_from: 20000, save_interval: 10000}
episodes_per_shard: 10
episode_length: 1001
data_seed: 0
backend: local
workers: 1
threads_per_run: 1
generate_workers: 1
eval_workers: 1
