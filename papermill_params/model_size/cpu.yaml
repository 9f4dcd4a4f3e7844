# The notebook's defaults: real, small results committed under results/model_size/cpu/.
# puzzle-3x3 at 1M transitions (10 shards of 100 play episodes of 1001 rows) with exactly the
# data, batch (256), steps (20K), evaluation (every 5K, 1 episode per goal) and seed settings
# of papermill_params/data_scaling/cpu.yaml, so "MLP [128]x3" (SAC+BC's default here), n-SAC+BC
# and SHARSA are the very runs of data_scaling at 10 shards, shared through the run cache.
# The ladder, SAC+BC, one seed (seed 0; the shared runs have two), parameters with the target
# critic, as the notebook counts them: MLPs [128]x3 (0.2M), [256]x3 (0.8M), [128]x6 (0.4M);
# ResMLPs [128]x3 (0.55M) and [256]x3 (2.1M); the Transformer (T_r, T_l, T_k, T_n, T_m) =
# (256, 8, 32, 2, 64) (0.18M), the paper's 3M one scaled down. 5 new runs.
# Cost: XLA's count of one update at batch 256 is 0.35 GFLOP ([128]x3), 1.2 ([256]x3), 0.6
# ([128]x6), 0.9 (ResMLP [128]x3), 3.5 (ResMLP [256]x3), 1.4 (the Transformer): the 5 new
# runs are ~150 TFLOP of training, ~55 core-minutes at the ~45 GFLOP/s one core reaches here,
# plus ~2 min of evaluation each: ~35-45 min of wall time on the 2 free cores. Left out of this
# preset for time (each is one core for ~35 min per seed): MLP [512]x3 (4.6 GFLOP a step),
# MLP [256]x6 (2.9) and the scaled-down 41M Transformer (512, 8, 64, 2, 128) (4.9); add them
# as variants (or run `--preset paper` on a GPU) for the wider range.
# The run cache lets it be spread over sessions (`python -m hr.workbook model_size` resumes).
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
  MLP [128]x3: {methods: [sacbc], agent: {network: mlp, actor_hidden: [128, 128, 128], value_hidden: [128, 128, 128]}}
  MLP [256]x3: {methods: [sacbc], agent: {network: mlp, actor_hidden: [256, 256, 256], value_hidden: [256, 256, 256]}}
  MLP [128]x6: {methods: [sacbc], agent: {network: mlp, actor_hidden: [128, 128, 128, 128, 128, 128], value_hidden: [128, 128, 128, 128, 128, 128]}}
  ResMLP [128]x3: {methods: [sacbc], agent: {network: resmlp, actor_hidden: [128, 128, 128], value_hidden: [128, 128, 128]}}
  ResMLP [256]x3: {methods: [sacbc], agent: {network: resmlp, actor_hidden: [256, 256, 256], value_hidden: [256, 256, 256]}}
  Transformer (256, 8, 32, 2, 64): {methods: [sacbc], agent: {network: transformer, transformer_dims: [256, 8, 32, 2, 64]}}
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
