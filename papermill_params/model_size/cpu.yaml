# The notebook's defaults: real, small results committed under results/model_size/cpu/.
# puzzle-3x3 at 1M transitions (10 shards of 100 play episodes of 1001 rows) with exactly the
# data, batch (256), steps (20K), evaluation (every 5K, 1 episode per goal) and seed settings
# of papermill_params/data_scaling/cpu.yaml, so "MLP [128]x3" (SAC+BC's default here), n-SAC+BC
# and SHARSA are the very runs of data_scaling at 10 shards, shared through the run cache.
# The ladder, SAC+BC at 2 seeds each (parameters with the target critic, as the notebook
# counts them): MLPs [128]x3 (0.2M), [256]x3 (0.8M), [512]x3 (2.8M), [256]x6 (1.8M); ResMLPs
# [128]x3 (0.55M) and [256]x3 (2.1M); Transformers with (T_r, T_l, T_k, T_n, T_m) of
# (256, 8, 32, 2, 64) (0.18M) and (512, 8, 64, 2, 128) (0.5M), the paper's two scaled down.
# 14 new runs.
# Expected cost on the 2 cores (one thread per run, two runs at a time), estimated from
# data_scaling's measured runs: an evaluation ~20 s (5 per run), training 20K steps ~1-2 min
# ([128]x3, a few ms a step) to ~10-12 min ([512]x3, [256]x6, the Transformers: ~20-30 ms a
# step at batch 256): ~1.5 h of run time, ~45-60 min of wall time on free cores, 3-4x that
# under load, plus the shared runs if data_scaling has not finished them. The run cache lets
# it be spread over sessions (`python -m hr.workbook model_size` resumes).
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
  MLP [128]x3: {methods: [sacbc], agent: {network: mlp, actor_hidden: [128, 128, 128], value_hidden: [128, 128, 128]}}
  MLP [256]x3: {methods: [sacbc], agent: {network: mlp, actor_hidden: [256, 256, 256], value_hidden: [256, 256, 256]}}
  MLP [512]x3: {methods: [sacbc], agent: {network: mlp, actor_hidden: [512, 512, 512], value_hidden: [512, 512, 512]}}
  MLP [256]x6: {methods: [sacbc], agent: {network: mlp, actor_hidden: [256, 256, 256, 256, 256, 256], value_hidden: [256, 256, 256, 256, 256, 256]}}
  ResMLP [128]x3: {methods: [sacbc], agent: {network: resmlp, actor_hidden: [128, 128, 128], value_hidden: [128, 128, 128]}}
  ResMLP [256]x3: {methods: [sacbc], agent: {network: resmlp, actor_hidden: [256, 256, 256], value_hidden: [256, 256, 256]}}
  Transformer (256, 8, 32, 2, 64): {methods: [sacbc], agent: {network: transformer, transformer_dims: [256, 8, 32, 2, 64]}}
  Transformer (512, 8, 64, 2, 128): {methods: [sacbc], agent: {network: transformer, transformer_dims: [512, 8, 64, 2, 128]}}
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
