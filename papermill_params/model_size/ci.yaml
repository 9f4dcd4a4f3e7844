# Exercises every code path of the notebook (every figure and table) in a few minutes on 2
# cores: the tiny data and training settings of data_scaling's ci preset, SAC+BC with two MLP
# widths, a ResMLP and a Transformer, and n-step SAC+BC as the horizon-reduction reference.
# Its numbers mean nothing and are never committed.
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
  MLP [32]x2: {methods: [sacbc], agent: {network: mlp, actor_hidden: [32, 32], value_hidden: [32, 32]}}
  MLP [64]x2: {methods: [sacbc], agent: {network: mlp, actor_hidden: [64, 64], value_hidden: [64, 64], lr: 0.0001}}
  ResMLP [32]x2: {methods: [sacbc], agent: {network: resmlp, actor_hidden: [32, 32], value_hidden: [32, 32]}}
  Transformer (64, 4, 16, 1, 32): {methods: [sacbc], agent: {network: transformer, transformer_dims: [64, 4, 16, 1, 32]}, train: {batch_size: 16}}
  n-SAC+BC: {methods: [nsacbc]}
episodes_per_shard: 2
episode_length: 101
workers: 2
threads_per_run: 1
generate_workers: 1
eval_workers: 1
runs_archive: null  # ci runs are never kept
