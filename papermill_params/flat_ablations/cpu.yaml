# The notebook's defaults: real, small results committed under results/flat_ablations/cpu/.
# puzzle-3x3 at 1M transitions (10 shards of 100 play episodes of 1001 rows) with exactly the
# data, network ([128]x3), batch (256), steps (20K), evaluation (every 5K, 1 episode per goal)
# and seed settings of papermill_params/data_scaling/cpu.yaml, so "SAC+BC (default)", n-SAC+BC
# and SHARSA are the very runs of data_scaling at 10 shards, shared through the run cache.
# The ablations (appendix C, rows 3-9 of figure flat_abl), each changing one setting of SAC+BC:
# FQL (flow policy, alpha 3), 10 critics, weight decay 0.01 (AdamW), lr 1e-4 (from 3e-4),
# tau 0.001 (from 0.005), batch 1024 (4x), 5x longer training (100K steps, evaluated every 20K
# to keep the evaluation cost of the default runs). 14 new runs.
# Expected cost on the 2 cores (one thread per run, two at a time), estimated from
# data_scaling's measured runs: an evaluation ~20 s (5 per run), a [128]x3 SAC+BC step at batch
# 256 a few ms (20K steps ~1-2 min; FQL and 10 critics ~2-3x that; batch 1024 ~4x; 100K steps
# ~6-8 min): ~1-1.5 h of run time, ~30-45 min of wall time on free cores, 3-4x that under
# load, plus the shared runs if data_scaling has not finished them.
preset: cpu
tasks: [puzzle-3x3]
methods: [sacbc]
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
  SAC+BC (default): {methods: [sacbc]}
  FQL: {methods: [fql]}
  10 critics: {methods: [sacbc], agent: {num_qs: 10}}
  weight decay 0.01: {methods: [sacbc], agent: {weight_decay: 0.01}}
  lr 1e-4: {methods: [sacbc], agent: {lr: 0.0001}}
  tau 0.001: {methods: [sacbc], agent: {tau: 0.001}}
  batch 1024: {methods: [sacbc], train: {batch_size: 1024}}
  5x steps (100K): {methods: [sacbc], train: {steps: 100000, eval_interval: 20000, save_interval: 20000}}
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
