# Calibration of data_scaling's cpu study (issue #32, step 1, continued): the budget doubled.
# SHARSA [256]x4 batch 64 at 1M was not levelled at 120K steps (preset `calibration`: its last
# third spread beyond the binomial error; results/benchmarks/data_scaling_budget.md), so this
# preset trains the same runs (SHARSA and SAC+BC, puzzle-3x3, 0.1M and 1M, seed 0, [256]x4 at
# batch 64, evaluations every 20K from 20K with 15 episodes per goal) to 240K steps: its last
# third is 160K-240K, five rounds. Each run extends the finished 120K run of the same settings
# from that run's final checkpoint (hr.sweep: steps 1-120K are the same, bit for bit), so only
# steps 120K-240K are trained where that checkpoint is still in cache/runs.
#
#   nice -n 15 python -m hr.sweep --notebook data_scaling --preset calibration_budget [--max-runs N]
preset: calibration_budget
tasks: [puzzle-3x3]
methods: [sharsa, sacbc]
easy_tasks: []
sizes: [10, 1]
seeds: 1
steps: 240000
eval_interval: 20000
early_step: 20000
eval_episodes: 15
last_k: 3
batch_size: 64
hidden: [256, 256, 256, 256]
train_overrides: {eval_from: 20000, save_interval: 10000}
variants:
  "[256]x4 batch 64, 240K": {}
episodes_per_shard: 100
episode_length: 1001
data_seed: 0
backend: local
workers: 1
threads_per_run: 1
generate_workers: 1
eval_workers: 1
