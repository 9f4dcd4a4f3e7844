# Exercises every code path of the notebook (every figure and table) in a few minutes on 2
# cores: two methods, one tiny task (puzzle-3x3 shards of 2 short episodes), two tiny sizes,
# 200 steps. Its numbers mean nothing and are never committed.
preset: ci
tasks: [puzzle-3x3]
methods: [fbc, sharsa]
easy_tasks: [puzzle-3x3]     # the same runs, so that figure flat_easy's code runs too
easy_methods: [fbc]
sizes: [1, 2]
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
episodes_per_shard: 2
episode_length: 101
workers: 2
threads_per_run: 1
generate_workers: 1
eval_workers: 1
runs_archive: null  # ci runs are never kept
