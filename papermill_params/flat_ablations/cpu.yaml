# The notebook's defaults: real, small results committed under results/flat_ablations/cpu/.
# puzzle-3x3 at 1M transitions (10 shards of 100 play episodes of 1001 rows) with exactly the
# data, network ([128]x3), batch (256), steps (25K), evaluation (every 5K, 2 episodes per goal)
# and seed settings of papermill_params/data_scaling/cpu.yaml, so "SAC+BC (default)", n-SAC+BC
# and SHARSA are the very runs of data_scaling at 10 shards, shared through the run cache.
# The ablations (appendix C, rows 3-9 of figure flat_abl), each changing one setting of SAC+BC:
# FQL (flow policy, alpha 3), 10 critics, weight decay 0.01 (AdamW), lr 1e-4 (from 3e-4),
# tau 0.001 (from 0.005), batch 1024 (4x), 5x longer training (125K steps, evaluated every 25K
# to keep the evaluation cost of the default runs). 14 new runs.
# Expected cost on the shared 2 cores (one thread per run, two at a time): an evaluation ~40 s
# (6 per run), a [128]x3 SAC+BC step at batch 256 a few ms (25K steps ~2-3 min; FQL and 10
# critics ~2-3x that; batch 1024 ~4x; 125K steps ~10-12 min): ~2 h of run time, ~1 h of wall
# time, plus the shared runs if data_scaling has not finished them (~6 runs, ~40 min).
preset: cpu
tasks: [puzzle-3x3]
methods: [sacbc]
easy_tasks: []
sizes: [10]
seeds: 2
steps: 25000
eval_interval: 5000
early_step: 5000
eval_episodes: 2
batch_size: 256
hidden: [128, 128, 128]
variants:
  SAC+BC (default): {methods: [sacbc]}
  FQL: {methods: [fql]}
  10 critics: {methods: [sacbc], agent: {num_qs: 10}}
  weight decay 0.01: {methods: [sacbc], agent: {weight_decay: 0.01}}
  lr 1e-4: {methods: [sacbc], agent: {lr: 0.0001}}
  tau 0.001: {methods: [sacbc], agent: {tau: 0.001}}
  batch 1024: {methods: [sacbc], train: {batch_size: 1024}}
  5x steps (125K): {methods: [sacbc], train: {steps: 125000, eval_interval: 25000, save_interval: 25000}}
  n-SAC+BC: {methods: [nsacbc]}
  SHARSA: {methods: [sharsa]}
episodes_per_shard: 100
episode_length: 1001
data_seed: 0
backend: local
workers: 2
threads_per_run: 1
generate_workers: 2
eval_workers: 1
