# The notebook's defaults: real, small results committed under results/flat_ablations/cpu/.
# puzzle-3x3 at 0.1M transitions (1 shard of 100 play episodes of 1001 rows) with exactly the
# data, network ([256]x4), batch (256), steps (30K), evaluation (10K, 20K, 30K; 15 episodes per
# goal) settings of papermill_params/data_scaling/cpu.yaml, so "SAC+BC (default)", n-SAC+BC and
# SHARSA are the very runs of data_scaling at 1 shard, shared through the run cache and the
# archive: those three variants take all 3 of data_scaling's seeds (`seeds: 3`), so one run set
# gives one number in every notebook; the ablations have 2 seeds.
# The ablations (appendix C, rows 3-9 of figure flat_abl), each changing one setting of SAC+BC:
# FQL (flow policy, alpha 3), 10 critics, weight decay 0.01 (AdamW), lr 1e-4 (from 3e-4),
# tau 0.001 (from 0.005), batch 1024 (4x), 3x longer training (90K steps, evaluated at 30K, 60K
# and 90K to keep the evaluation cost of the default runs). 2 seeds: 14 new runs.
# Cost, measured (results/benchmarks/study_costs.md: each setting's fused step timed against
# the default SAC+BC in one process, anchored to its 29.9 steps/s in the archived runs):
# training FQL ~32 min, 10 critics ~81, batch 1024 ~58, 90K steps ~50, weight decay / lr / tau
# ~16-18 each, plus ~4.5 min of evaluation a run: ~10 core-hours for the
# 14 new runs. Spread it over sessions (`python -m hr.sweep --notebook flat_ablations
# --max-runs N`; finished runs are archived in results/runs/).
preset: cpu
methods: [sacbc]
sizes: [1]
seeds: 2
variants:
  SAC+BC (default): {methods: [sacbc], seeds: 3}
  FQL: {methods: [fql]}
  10 critics: {methods: [sacbc], agent: {num_qs: 10}}
  weight decay 0.01: {methods: [sacbc], agent: {weight_decay: 0.01}}
  lr 1e-4: {methods: [sacbc], agent: {lr: 0.0001}}
  tau 0.001: {methods: [sacbc], agent: {tau: 0.001}}
  batch 1024: {methods: [sacbc], train: {batch_size: 1024}}
  3x steps (90K): {methods: [sacbc], train: {steps: 90000, eval_interval: 30000, save_interval: 30000, eval_from: 30000}}
  n-SAC+BC: {methods: [nsacbc], seeds: 3}
  SHARSA: {methods: [sharsa], seeds: 3}
