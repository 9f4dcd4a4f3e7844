# The notebook's defaults: real, small results committed under results/flat_ablations/cpu/.
# puzzle-3x3 at 1M transitions (10 shards of 100 play episodes of 1001 rows) with exactly the
# data, network ([128]x3), batch (256), steps (20K), evaluation (every 5K, 1 episode per goal)
# and seed settings of papermill_params/data_scaling/cpu.yaml, so "SAC+BC (default)", n-SAC+BC
# and SHARSA are the very runs of data_scaling at 10 shards, shared through the run cache.
# The ablations (appendix C, rows 3-9 of figure flat_abl), each changing one setting of SAC+BC:
# FQL (flow policy, alpha 3), 10 critics, weight decay 0.01 (AdamW), lr 1e-4 (from 3e-4),
# tau 0.001 (from 0.005), batch 1024 (4x), 5x longer training (100K steps, evaluated every 20K
# to keep the evaluation cost of the default runs). One seed (seed 0; the shared runs have two):
# 7 new runs.
# Cost: XLA's count of one update (batch 256 unless named) is 0.35 GFLOP for SAC+BC [128]x3,
# 0.44 FQL, 1.4 with 10 critics or batch 1024, so the 7 new runs are ~120 TFLOP of training
# (~45 core-minutes at the ~45 GFLOP/s one core reaches here) plus ~2 min of evaluation each:
# ~30-40 min of wall time on the 2 free cores. Two seeds would double that, which did not fit
# the session that ran the four ablation notebooks (`seeds=2` on the command line adds them).
preset: cpu
tasks: [puzzle-3x3]
methods: [sacbc]
easy_tasks: []
sizes: [10]
seeds: 1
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
