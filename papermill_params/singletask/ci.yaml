# Exercises every code path of the notebook (every figure and table) in a few minutes on 2
# cores: the six methods of table singletask on one tiny reward-based task (puzzle-3x3
# single-task 1 on play shards of 2 short episodes), 100 steps. Its numbers mean nothing and
# are never committed.
preset: ci
tasks: [puzzle-3x3-singletask-task1]
methods: [iql]                # every variant names its own methods
sizes: [1]
seeds: 1
steps: 100
eval_interval: 25
early_step: 100
eval_episodes: 1
last_k: 3
eval_max_steps: 10
batch_size: 16
hidden: [16, 16]
train_overrides: {}
episodes_per_shard: 2
episode_length: 101
workers: 2
threads_per_run: 1
generate_workers: 1
eval_workers: 1
runs_archive: null  # ci runs are never kept
