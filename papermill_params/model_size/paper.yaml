# The paper's model-size ablation (section 4 "Have you tried further increasing the model
# size?", appendix C "Larger networks" and "Transformers"; figures sacbc_size, flat_abl rows
# 1-2): SAC+BC on the four tasks' largest 1B datasets with the paper's settings (batch 1024,
# 5M steps, evaluations every 250K with 15 episodes per goal, 4 seeds), the ladder of
# hr.studies.model_size.paper_ladder() (MLPs up to [4096]x8 = 591M parameters with the target critic,
# lr 1e-4 for the largest; ResMLPs of the same widths; the two Transformers, 3M and 41M, the
# larger at batch 256) and horizon reduction (n-SAC+BC, SHARSA at [1024]x4) as the reference:
# the same runs as data_scaling's paper grid at 1B. A Ray cluster job, one GPU per run:
#   python -m hr.workbook model_size ray_address=auto --preset paper
preset: paper
tasks: [cube-octuple, puzzle-4x5, puzzle-4x6, humanoidmaze-giant]
methods: [sacbc]
easy_tasks: []
sizes: [1000]
task_sizes: {humanoidmaze-giant: [250]}
seeds: 4
steps: null
eval_interval: 250000
early_step: 1000000
eval_episodes: 15
last_k: 3
eval_max_steps: null
batch_size: null                # the trainer's default, the paper's 1024
hidden: null
train_overrides: {}
variants:
  MLP [1024]x4: {methods: [sacbc], agent: {network: mlp, actor_hidden: [1024, 1024, 1024, 1024], value_hidden: [1024, 1024, 1024, 1024]}}
  MLP [2048]x4: {methods: [sacbc], agent: {network: mlp, actor_hidden: [2048, 2048, 2048, 2048], value_hidden: [2048, 2048, 2048, 2048]}}
  MLP [4096]x4: {methods: [sacbc], agent: {network: mlp, actor_hidden: [4096, 4096, 4096, 4096], value_hidden: [4096, 4096, 4096, 4096]}}
  MLP [4096]x8: {methods: [sacbc], agent: {network: mlp, actor_hidden: [4096, 4096, 4096, 4096, 4096, 4096, 4096, 4096], value_hidden: [4096, 4096, 4096, 4096, 4096, 4096, 4096, 4096], lr: 0.0001}}
  ResMLP [1024]x4: {methods: [sacbc], agent: {network: resmlp, actor_hidden: [1024, 1024, 1024, 1024], value_hidden: [1024, 1024, 1024, 1024]}}
  ResMLP [2048]x4: {methods: [sacbc], agent: {network: resmlp, actor_hidden: [2048, 2048, 2048, 2048], value_hidden: [2048, 2048, 2048, 2048]}}
  ResMLP [4096]x3: {methods: [sacbc], agent: {network: resmlp, actor_hidden: [4096, 4096, 4096], value_hidden: [4096, 4096, 4096], lr: 0.0001}}
  Transformer 3M: {methods: [sacbc], agent: {network: transformer, transformer_dims: [2048, 16, 128, 4, 128]}}
  Transformer 41M: {methods: [sacbc], agent: {network: transformer, transformer_dims: [2048, 8, 256, 10, 1024]}, train: {batch_size: 256}}
  n-SAC+BC: {methods: [nsacbc]}
  SHARSA: {methods: [sharsa]}
episodes_per_shard: 1000
episode_length: 1001
task_data: {humanoidmaze-giant: {episodes_per_shard: 1000, episode_length: 4001}}
data_folders: {humanoidmaze-giant: cache/datasets/humanoidmaze-giant-navigate-v0}
backend: ray
ray_address: null
ray_resources: {num_cpus: 8, num_gpus: 1}
threads_per_run: null
workers: 1
generate_workers: 1
eval_workers: 4
