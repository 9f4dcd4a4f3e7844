# Calibration of data_scaling's cpu study (issue #32, step 3, the easier task, continued): the
# budget doubled. SAC+BC on cube-single was not levelled at 120K steps at either size (preset
# `calibration_easy`: at 1M still climbing, 80.0% at 120K; at 0.03M spread beyond the binomial
# error; results/benchmarks/data_scaling_easy_task.md), so this preset trains the same two runs
# (SAC+BC alpha 1, 100 and 3 shards of 10 play episodes, seed 0, [256]x4 at batch 64,
# evaluations every 20K from 20K with 15 episodes per goal) to 240K steps, puzzle-3x3's budget
# (results/benchmarks/data_scaling_budget.md): its last third is 160K-240K, five rounds. Each run
# extends the finished 120K run of the same settings from that run's final checkpoint where that
# checkpoint is still in cache/runs (hr.sweep: steps 1-120K are the same, bit for bit), else
# trains from step 0.
#
#   nice -n 15 python -m hr.sweep --notebook data_scaling --preset calibration_easy_budget [--max-runs N]
preset: calibration_easy_budget
tasks: [cube-single]
methods: [sacbc]
easy_tasks: []
sizes: [100, 3]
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
  "[256]x4 batch 64, 240K": {}
episodes_per_shard: 10
episode_length: 1001
data_seed: 0
backend: local
workers: 1
threads_per_run: 1
generate_workers: 1
eval_workers: 1
