# Calibration of data_scaling's cpu study (issue #32, step 1): seed-0 learning curves of SHARSA
# and SAC+BC long enough to see where success levels off, for cheaper settings against the
# committed [256]x4 / batch 256. Not a notebook preset for drawing: its runs are read by
# benchmarks/record_runs.py into results/benchmarks/data_scaling_budget.{md,json},
# which states the levelling criterion and says, per run, whether it levelled off.
#
#   nice -n 15 python -m hr.sweep --notebook data_scaling --preset calibration [--max-runs N]
#   python -m hr.sweep --notebook data_scaling --preset calibration --status
#
# runs the variants below in order (each variant: SHARSA then SAC+BC, at each size), one at a
# time (workers 1), archiving each finished run in results/runs/; a run stopped midway resumes
# from its last checkpoint (every 10K steps) on the same machine.
# Settings: puzzle-3x3, 1 and 10 shards of 100 play episodes (0.1M and 1M transitions, data
# seed 0: the cpu preset's), seed 0, the paper's puzzle settings per method, 120K steps,
# evaluations every 20K steps from 20K (6 rounds of 15 episodes per goal, 75 episodes), so the
# last third (80K, 100K, 120K) is three rounds. The budget of the committed preset, 30K steps,
# left every method mid-climb.
# What was tried, in order (results/benchmarks/data_scaling_budget.md): at 0.1M, [256]x4 at
# batch 64 (a quarter of a batch-256 step), then [256]x2 at batch 64 (the cheapest). [256]x2
# read below [256]x4 at every evaluation from 40K on (SHARSA 8.0% against 46.7% at 120K, seed
# 0), so [256]x4 batch 64 goes on to 1M (the first runs of sizes: [10], ~70 core-minutes to
# generate); [256]x2 at 1M is not run:
#   nice -n 15 python -m hr.sweep --notebook data_scaling --preset calibration --max-runs 2
# [256]x2 and [256]x4 at batch 256 over 120K steps (0.73x and 1.73x the cost of a SAC+BC
# batch-256 step, against 0.25x) were dropped from the queue: a batch-64 step already reads at
# least as high per sampled transition as the committed batch-256 runs (SHARSA 46.7% after 120K
# x 64 against 33.3% after 30K x 256).
preset: calibration
tasks: [puzzle-3x3]
methods: [sharsa, sacbc]
easy_tasks: []
sizes: [1, 10]
seeds: 1
steps: 120000
eval_interval: 20000
early_step: 20000
eval_episodes: 15
last_k: 3
batch_size: 256
hidden: [256, 256, 256, 256]
train_overrides: {eval_from: 20000, save_interval: 10000}
variants:
  "[256]x4 batch 64": {train: {batch_size: 64}}
  "[256]x2 batch 64": {train: {batch_size: 64}, agent: {actor_hidden: [256, 256], value_hidden: [256, 256]}}
episodes_per_shard: 100
episode_length: 1001
data_seed: 0
backend: local
workers: 1
threads_per_run: 1
generate_workers: 1
eval_workers: 1
