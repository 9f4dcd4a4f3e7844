# Calibration of data_scaling's cpu study (issue #32, step 3): is puzzle-4x4 the longer-horizon
# task, the one on which SHARSA is clearly above 0 at the largest size? Seed 0 of SHARSA at the
# largest size first (then SAC+BC), [256]x4 at batch 64 (the setting that step 1 kept on
# puzzle-3x3, results/benchmarks/data_scaling_budget.md), the paper's puzzle-4x4 settings per
# method.
#
#   nice -n 15 python -m hr.sweep --notebook data_scaling --preset calibration_long [--max-runs N]
#
# Data: 100 shards of 10 play episodes of 1001 rows (1M transitions, data seed 0). Shards of 10
# episodes let the study's sizes be 3, 10, 30 and 100 shards (0.03M to 1M, 33x, nested: a size
# is the first shards of the larger ones) with 1M generated per task (~70 core-minutes).
# Budget: 200K steps, longer than puzzle-3x3's 120K (SHARSA at 1M was not levelled there),
# evaluations every 25K from 25K (8 rounds of 15 episodes per goal, 75 episodes), so the last
# third (150K, 175K, 200K) is three rounds.
preset: calibration_long
tasks: [puzzle-4x4]
methods: [sharsa, sacbc]
easy_tasks: []
sizes: [100]
seeds: 1
steps: 200000
eval_interval: 25000
early_step: 25000
eval_episodes: 15
last_k: 3
batch_size: 64
hidden: [256, 256, 256, 256]
train_overrides: {eval_from: 25000, save_interval: 10000}
episodes_per_shard: 10
episode_length: 1001
data_seed: 0
backend: local
workers: 1
threads_per_run: 1
generate_workers: 1
eval_workers: 1
