# Exercises every code path of the notebook (every figure and table) in a few minutes on 2
# cores: the tiny data and training settings of data_scaling's ci preset, SAC+BC against
# every ablation at toy sizes, and n-step SAC+BC as the horizon-reduction reference. Its
# numbers mean nothing and are never committed.
preset: ci
tasks: [puzzle-3x3]
methods: [sacbc]
easy_tasks: []
sizes: [1]
seeds: 1
steps: 200
eval_interval: 50
early_step: 50
eval_episodes: 1
last_k: 3
eval_max_steps: 20
batch_size: 32
hidden: [32, 32]
train_overrides: {}
variants:
  SAC+BC (default): {methods: [sacbc]}
  FQL: {methods: [fql], agent: {flow_steps: 2}}
  10 critics: {methods: [sacbc], agent: {num_qs: 10}}
  weight decay 0.01: {methods: [sacbc], agent: {weight_decay: 0.01}}
  lr 1e-4: {methods: [sacbc], agent: {lr: 0.0001}}
  tau 0.001: {methods: [sacbc], agent: {tau: 0.001}}
  batch 128: {methods: [sacbc], train: {batch_size: 128}}
  5x steps (1K): {methods: [sacbc], train: {steps: 1000, eval_interval: 250, save_interval: 250}}
  n-SAC+BC: {methods: [nsacbc]}
episodes_per_shard: 2
episode_length: 101
workers: 2
threads_per_run: 1
generate_workers: 1
eval_workers: 1
runs_archive: null  # ci runs are never kept
