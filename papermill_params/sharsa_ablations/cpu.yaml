# The notebook's defaults: real, small results committed under results/sharsa_ablations/cpu/.
# puzzle-3x3 at 0.1M transitions (1 shard of 100 play episodes of 1001 rows), with exactly the
# data, network, batch, step and evaluation settings of data_scaling's cpu preset ([256] * 4,
# batch 256, 30K steps, evaluations at 10K / 20K / 30K with 15 episodes per goal), so the
# default SHARSA variant (SARSA, rejection sampling, BCE) *is* data_scaling's SHARSA run at 1
# shard (same run ids, shared through cache/runs and results/runs) and is trained once; it takes
# all 3 of data_scaling's seeds (`seeds: 3`), so one run set gives one number in every notebook.
# 6 distinct settings x 2 seeds = 12 runs, 2 of them data_scaling's, two at a time.
# Cost, as run (the runs' done.json wall times, two at a time on the 2 cores; `python -m hr.costs`):
# the 10 new runs took ~6.5 core-hours, 14-66 min a run (some beside other jobs). Spread it over
# sessions with `python -m hr.sweep --notebook sharsa_ablations --max-runs N`; finished runs
# are archived and an interrupted run resumes from its last checkpoint.
preset: cpu
tasks: [puzzle-3x3]
methods: [sharsa]
easy_tasks: []
sizes: [1]
seeds: 2
steps: 30000
eval_interval: 10000
early_step: 10000
eval_episodes: 15
last_k: 1
batch_size: 256
hidden: [256, 256, 256, 256]
train_overrides: {eval_from: 10000}
variants:
  SARSA: {methods: [sharsa], seeds: 3}
  IQL κ=0.7: {methods: [sharsa], agent: {value_learning: iql, value_expectile: 0.7}}
  IQL κ=0.9: {methods: [sharsa], agent: {value_learning: iql, value_expectile: 0.9}}
  rejection sampling: {methods: [sharsa], seeds: 3}
  DDPG+BC (Gaussian): {methods: [sharsa], agent: {high_extraction: ddpgbc}}
  FQL (flow): {methods: [sharsa], agent: {high_extraction: fql}}
  BCE: {methods: [sharsa], seeds: 3}
  regression: {methods: [sharsa], agent: {value_loss: squared}}
episodes_per_shard: 100
episode_length: 1001
data_seed: 0
backend: local
workers: 2
threads_per_run: 1
generate_workers: 2
eval_workers: 1
