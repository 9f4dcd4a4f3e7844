# The notebook's defaults: real, small results committed under results/singletask/cpu/.
# puzzle-3x3 single-task 1 (OGBench's rewards of its fixed task, no goals) on the 1M-transition
# play data of the data_scaling cpu preset (the same 10 shards of 100 episodes x 1001 rows,
# cache/datasets/puzzle-3x3-play-v0-e100-l1001-s0: nothing new is generated when that sweep
# has run), the six methods of table singletask, [128] * 3 networks, batch 256, 25K steps,
# evaluations every 5K with 5 episodes of the one task, 1 seed: 6 runs, two at a time.
# Expected cost on the 2 cores: ~8 TFLOP of training per run (~3 core-minutes) and six
# evaluations of 5 episodes (~20 s each): ~5 core-minutes a run, ~15-20 min of wall time for
# the 6 runs, plus ~40 min to generate the data if it does not exist yet. (2 seeds and 10
# episodes per evaluation, the earlier setting, did not fit the session that ran the ablation
# notebooks; `seeds=2 eval_episodes=10` on the command line restores them.)
# The run cache lets it be spread over sessions (finished runs are kept, an interrupted run
# resumes from its last checkpoint).
preset: cpu
tasks: [puzzle-3x3-singletask-task1]
methods: [iql]
sizes: [10]
seeds: 1
steps: 25000
eval_interval: 5000
early_step: 25000
eval_episodes: 5
last_k: 3
batch_size: 256
hidden: [128, 128, 128]
train_overrides: {}
episodes_per_shard: 100
episode_length: 1001
data_seed: 0
backend: local
workers: 2
threads_per_run: 1
generate_workers: 2
eval_workers: 1
