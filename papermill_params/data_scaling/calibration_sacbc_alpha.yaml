# Calibration of data_scaling's cpu study (issue #32, step 4, continued): SAC+BC's alpha (the BC
# coefficient: larger is closer to the data's actions) on puzzle-3x3, where this repository
# inherits the paper's puzzle value 0.3 (table policy_hyp: puzzle-4x4, 4x5 and 4x6; the paper
# tuned no puzzle-3x3). Seed 0, one shard of 100 play episodes (0.1M, data seed 0: the shard of
# step 1 and of n-SAC+BC's grid, preset calibration_alpha), [256]x4 at batch 64, 120K steps,
# evaluations every 20K from 20K (75 episodes each): the budget and setting of step 1. A
# half-decade grid around the inherited value, the upper side first; alpha 0.3 is step 1's
# SAC+BC run at 0.1M (the same settings, the same run, already archived).
#
#   nice -n 15 python -m hr.sweep --notebook data_scaling --preset calibration_sacbc_alpha [--max-runs N]
preset: calibration_sacbc_alpha
tasks: [puzzle-3x3]
methods: [sacbc]
easy_tasks: []
sizes: [1]
seeds: 1
steps: 120000
eval_interval: 20000
early_step: 20000
eval_episodes: 15
last_k: 3
batch_size: 64
hidden: [256, 256, 256, 256]
train_overrides: {eval_from: 20000, save_interval: 10000}
variants:
  "alpha 0.3": {agent: {alpha: 0.3}}
  "alpha 1": {agent: {alpha: 1.0}}
  "alpha 0.1": {agent: {alpha: 0.1}}
episodes_per_shard: 100
episode_length: 1001
data_seed: 0
backend: local
workers: 1
threads_per_run: 1
generate_workers: 1
eval_workers: 1
