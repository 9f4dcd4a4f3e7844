# The notebook's defaults: real, small results committed under results/model_size/cpu/.
# puzzle-3x3 at 0.1M transitions (1 shard of 100 play episodes of 1001 rows) with exactly the
# data, batch (256), steps (30K), evaluation (10K, 20K, 30K; 15 episodes per goal) settings of
# papermill_params/data_scaling/cpu.yaml, so "MLP [256]x4" (SAC+BC's default network there),
# n-SAC+BC and SHARSA are the very runs of data_scaling at 1 shard, shared through the run
# cache and the archive: those three variants take all 3 of data_scaling's seeds (`seeds: 3`),
# so one run set gives one number in every notebook; the other networks have 2 seeds.
# The ladder, SAC+BC, 2 seeds: MLPs [128]x4, [256]x4 (the default), [512]x4 (the widest) and
# [256]x8 (twice as deep); ResMLPs [128]x2, [256]x2 and [256]x4 ([W]xD: D residual blocks of two
# dense layers; three rungs, as the MLPs: width then depth); the Transformer
# (T_r, T_l, T_k, T_n, T_m) = (256, 8, 32, 2, 64), the paper's 3M one scaled down.
# 7 new settings, 14 new runs.
# Cost, measured (results/benchmarks/study_costs.md: each rung's fused step timed against
# [256]x4 in one process, anchored to [256]x4's 29.9 steps/s in the archived runs): training
# [128]x4 ~6 min, [512]x4 ~55, [256]x8 ~34, ResMLP [256]x2 ~21, ResMLP [256]x4 ~40, the
# Transformer ~39 (2.3x [256]x4), plus ~4.5 min of evaluation a run: ~7.4 core-hours for the
# first 12 new runs; ResMLP [128]x2 was added after that record (about the width and depth of
# [128]x4; measured: 10.5 min a run as run, two at a time, evaluation included). As run, two at a
# time, evaluation included: ResMLP [256]x4 43 min, MLP [512]x4 52 min a run; the 14 new runs
# ~7.1 core-hours in all (the runs' done.json wall times). Spread
# it over sessions (`python -m hr.sweep --notebook model_size --max-runs N`; finished runs are
# archived in results/runs/).
preset: cpu
methods: [sacbc]
sizes: [1]
seeds: 2
variants:
  MLP [128]x4: {methods: [sacbc], agent: {network: mlp, actor_hidden: [128, 128, 128, 128], value_hidden: [128, 128, 128, 128]}}
  MLP [256]x4: {methods: [sacbc], agent: {network: mlp, actor_hidden: [256, 256, 256, 256], value_hidden: [256, 256, 256, 256]}, seeds: 3}
  MLP [512]x4: {methods: [sacbc], agent: {network: mlp, actor_hidden: [512, 512, 512, 512], value_hidden: [512, 512, 512, 512]}}
  MLP [256]x8: {methods: [sacbc], agent: {network: mlp, actor_hidden: [256, 256, 256, 256, 256, 256, 256, 256], value_hidden: [256, 256, 256, 256, 256, 256, 256, 256]}}
  ResMLP [128]x2: {methods: [sacbc], agent: {network: resmlp, actor_hidden: [128, 128], value_hidden: [128, 128]}}
  ResMLP [256]x2: {methods: [sacbc], agent: {network: resmlp, actor_hidden: [256, 256], value_hidden: [256, 256]}}
  ResMLP [256]x4: {methods: [sacbc], agent: {network: resmlp, actor_hidden: [256, 256, 256, 256], value_hidden: [256, 256, 256, 256]}}
  Transformer (256, 8, 32, 2, 64): {methods: [sacbc], agent: {network: transformer, transformer_dims: [256, 8, 32, 2, 64]}}
  n-SAC+BC: {methods: [nsacbc], seeds: 3}
  SHARSA: {methods: [sharsa], seeds: 3}
