# The paper's SHARSA ablations (appendix "Ablation studies of SHARSA", figure sharsa_abl;
# docs/tasks.md): the four tasks at their largest 1B datasets, 4 seeds, the paper's
# networks, batch, steps (5M) and evaluation; per-task settings (discount, n, Q aggregation,
# actor goals, shard replace interval) from hr.agents.agent_config / task_settings. The
# default variant is data_scaling's paper SHARSA run at 1B (shared). A Ray cluster job, one
# GPU per run: 6 settings x 4 tasks x 4 seeds = 96 runs, 16 of them data_scaling's.
#   python -m hr.workbook sharsa_ablations ray_address=auto --preset paper
# humanoidmaze-giant's 1B is 250 shards of 1000 episodes of 4001 rows (OGBench's files, in
# data_folders: its data needs a learned expert).
preset: paper
tasks: [cube-octuple, puzzle-4x5, puzzle-4x6, humanoidmaze-giant]
methods: [sharsa]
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
  SARSA: {methods: [sharsa]}
  IQL κ=0.7: {methods: [sharsa], agent: {value_learning: iql, value_expectile: 0.7}}
  IQL κ=0.9: {methods: [sharsa], agent: {value_learning: iql, value_expectile: 0.9}}
  rejection sampling: {methods: [sharsa]}
  DDPG+BC (Gaussian): {methods: [sharsa], agent: {high_extraction: ddpgbc}}
  FQL (flow): {methods: [sharsa], agent: {high_extraction: fql}}
  BCE: {methods: [sharsa]}
  regression: {methods: [sharsa], agent: {value_loss: squared}}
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
