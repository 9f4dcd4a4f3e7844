# Calibration of data_scaling's cpu study (issue #32, step 4, the easier task): SAC+BC's alpha (the
# BC coefficient: larger is closer to the data's actions) on cube-single, where this repository
# inherits cube-double's value 1 (table policy_hyp; the paper tuned no cube-single). Seed 0 at the
# largest size, 100 shards of 10 play episodes (1M, data seed 0: calibration_easy's data),
# [256]x4 at batch 64, 240K steps, evaluations every 20K from 20K (75 episodes each): the budget
# and setting of calibration_easy_budget (data_scaling_easy_task.md: 120K left the 1M run still
# climbing, 240K levels it at 1M and at 0.03M), whose 1M run is this grid's alpha 1 (the same
# settings, the same run, already archived, MuJoCo 4.2.0 like the study). A half-decade grid
# around the inherited value, the upper side first (~1 h a run on one core, after ~30-45 min
# generating the 1M); alpha 10 (the paper's cube-octuple value) added when alpha 3 read best, at
# the grid's edge (data_scaling_easy_alpha.md):
#
#   nice -n 15 python -m hr.sweep --notebook data_scaling --preset calibration_easy_alpha [--max-runs N]
preset: calibration_easy_alpha
tasks: [cube-single]
methods: [sacbc]
easy_tasks: []
sizes: [100]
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
  "alpha 1": {agent: {alpha: 1.0}}
  "alpha 3": {agent: {alpha: 3.0}}
  "alpha 0.3": {agent: {alpha: 0.3}}
  "alpha 10": {agent: {alpha: 10.0}}
episodes_per_shard: 10
episode_length: 1001
data_seed: 0
backend: local
workers: 1
threads_per_run: 1
generate_workers: 1
eval_workers: 1
