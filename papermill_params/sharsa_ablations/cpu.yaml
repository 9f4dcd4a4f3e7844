# The notebook's defaults: real, small results committed under results/sharsa_ablations/cpu/.
# puzzle-3x3 at 1M transitions (10 shards of 100 play episodes of 1001 rows), with exactly the
# data, network, batch, step and evaluation settings of data_scaling's cpu preset, so the
# default SHARSA variant (SARSA, rejection sampling, BCE) *is* data_scaling's SHARSA run at 10
# shards (same run ids, shared through cache/runs and results/runs) and is trained once.
# 6 distinct settings x 2 seeds = 12 runs, 2 of them data_scaling's, two at a time.
# Expected cost on the shared 2-core machine: no data to generate once data_scaling has made
# its 1M transitions (else ~35 min); a SHARSA run of 20K steps with its five evaluations is
# ~5-10 min (the FQL variant ~1.5x: ten Euler steps of the high-level flow per training
# step), so the 10 new runs are about 1-1.5 hours. Spread it over sessions with max_runs=N
# (`python -m hr.workbook sharsa_ablations max_runs=4 require_complete=false`); finished runs
# are kept and an interrupted run resumes from its last checkpoint.
preset: cpu
tasks: [puzzle-3x3]
methods: [sharsa]
easy_tasks: []
sizes: [10]
seeds: 2
steps: 20000
eval_interval: 5000
early_step: 5000
eval_episodes: 1
batch_size: 256
hidden: [128, 128, 128]
variants:
  SARSA: {methods: [sharsa]}
  IQL κ=0.7: {methods: [sharsa], agent: {value_learning: iql, value_expectile: 0.7}}
  IQL κ=0.9: {methods: [sharsa], agent: {value_learning: iql, value_expectile: 0.9}}
  rejection sampling: {methods: [sharsa]}
  DDPG+BC (Gaussian): {methods: [sharsa], agent: {high_extraction: ddpgbc}}
  FQL (flow): {methods: [sharsa], agent: {high_extraction: fql}}
  BCE: {methods: [sharsa]}
  regression: {methods: [sharsa], agent: {value_loss: squared}}
episodes_per_shard: 100
episode_length: 1001
data_seed: 0
backend: local
workers: 2
threads_per_run: 1
generate_workers: 2
eval_workers: 1
