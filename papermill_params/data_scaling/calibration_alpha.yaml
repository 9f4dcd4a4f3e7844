# Calibration of data_scaling's cpu study (issue #32, step 4): n-step SAC+BC's alpha (the BC
# coefficient: larger is closer to the data's actions) on puzzle-3x3, where this repository
# inherits the paper's puzzle-4x5 value 0.1 (table policy_hyp; the paper tuned no puzzle-3x3).
# The committed 30K-step runs read 0.0% at both sizes with it. Seed 0, one shard of 100 play
# episodes (0.1M, data seed 0: the calibration's shard), [256]x4 at batch 64, 120K steps,
# evaluations every 20K from 20K (75 episodes each): the budget and setting of step 1
# (results/benchmarks/data_scaling_budget.md). A half-decade grid around the paper's value,
# the upper side first (0.1 read 0% in the committed runs; 0.3 is the paper's SAC+BC value on
# puzzle):
#
#   nice -n 15 python -m hr.sweep --notebook data_scaling --preset calibration_alpha [--max-runs N]
preset: calibration_alpha
tasks: [puzzle-3x3]
methods: [nsacbc]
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
  "alpha 3": {agent: {alpha: 3.0}}
episodes_per_shard: 100
episode_length: 1001
data_seed: 0
backend: local
workers: 1
threads_per_run: 1
generate_workers: 1
eval_workers: 1
