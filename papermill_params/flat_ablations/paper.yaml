# The paper's flat ablations (appendix C, rows 3-9 of figure flat_abl): SAC+BC on the four
# tasks' largest 1B datasets with the paper's settings ([1024]x4, batch 1024, 5M steps,
# evaluations every 250K with 15 episodes per goal, 4 seeds) against FQL, 10 critics (2 by
# default), weight decay 0.01 (selected from {1e-4, 1e-3, 1e-2, 1e-1}), a smaller lr, a smaller
# tau, a larger batch and 5x longer training (25M steps), with horizon reduction (n-SAC+BC,
# SHARSA) as the reference. The paper names no values for the smaller lr and tau and the larger
# batch: 1e-4 (the lr it gives its largest model), 0.001 and 4096 are ours.
# A Ray cluster job, one GPU per run:
#   python -m hr.workbook flat_ablations ray_address=auto --preset paper
preset: paper
tasks: [cube-octuple, puzzle-4x5, puzzle-4x6, humanoidmaze-giant]
methods: [sacbc]
easy_tasks: []
sizes: [1000]
task_sizes: {humanoidmaze-giant: [250]}
seeds: 4
steps: null
eval_interval: 250000
early_step: 1000000
eval_episodes: 15
last_k: 3
eval_max_steps: null
batch_size: null                # the trainer's default, the paper's 1024
hidden: null
train_overrides: {}
variants:
  SAC+BC (default): {methods: [sacbc]}
  FQL: {methods: [fql]}
  10 critics: {methods: [sacbc], agent: {num_qs: 10}}
  weight decay 0.01: {methods: [sacbc], agent: {weight_decay: 0.01}}
  lr 1e-4: {methods: [sacbc], agent: {lr: 0.0001}}
  tau 0.001: {methods: [sacbc], agent: {tau: 0.001}}
  batch 4096: {methods: [sacbc], train: {batch_size: 4096}}
  25M steps: {methods: [sacbc], train: {steps: 25000000}}
  n-SAC+BC: {methods: [nsacbc]}
  SHARSA: {methods: [sharsa]}
episodes_per_shard: 1000
episode_length: 1001
task_data: {humanoidmaze-giant: {episodes_per_shard: 1000, episode_length: 4001}}
data_folders: {humanoidmaze-giant: cache/datasets/humanoidmaze-giant-navigate-v0}
backend: ray
ray_address: null
ray_resources: {num_cpus: 8, num_gpus: 1}
threads_per_run: null
workers: 1
generate_workers: 1
eval_workers: 4
