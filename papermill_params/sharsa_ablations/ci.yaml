# Exercises every code path of the notebook (every figure and table) in a few minutes on 2
# cores: the tiny data and training settings of data_scaling's ci preset, SHARSA and each of
# its ablations (6 distinct runs: the default is named three times). Its numbers mean nothing
# and are never committed.
preset: ci
tasks: [puzzle-3x3]
methods: [sharsa]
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
  SARSA: {methods: [sharsa]}
  IQL κ=0.7: {methods: [sharsa], agent: {value_learning: iql, value_expectile: 0.7}}
  IQL κ=0.9: {methods: [sharsa], agent: {value_learning: iql, value_expectile: 0.9}}
  rejection sampling: {methods: [sharsa]}
  DDPG+BC (Gaussian): {methods: [sharsa], agent: {high_extraction: ddpgbc}}
  FQL (flow): {methods: [sharsa], agent: {high_extraction: fql}}
  BCE: {methods: [sharsa]}
  regression: {methods: [sharsa], agent: {value_loss: squared}}
episodes_per_shard: 2
episode_length: 101
workers: 2
threads_per_run: 1
generate_workers: 1
eval_workers: 1
runs_archive: null  # ci runs are never kept
