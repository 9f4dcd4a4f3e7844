# The paper's grid (sections 5-6, appendix A and E; docs/tasks.md): four tasks x nine
# methods x 1M, 10M, 100M, 1B transitions x 4 seeds, plus flat methods on the two easier tasks
# (figure flat_easy). Per-task settings (discount, n, alpha, Q aggregation, actor goals, steps:
# 5M, 2.5M for cube-double and puzzle-4x4, shard replace interval) come from
# hr.agents.agent_config / task_settings. A Ray cluster job: one GPU per run.
#   python -m hr.workbook data_scaling ray_address=auto --preset paper
# Datasets: 1000 shards of 1000 play episodes per task are generated on the cluster
# (about 600-1500 core-hours per task); dataset_root must be on storage every node sees.
# humanoidmaze-giant data needs OGBench's learned expert: put the paper's / OGBench's files in
# data_folders' folder. Its shards hold 1000 episodes of 4001 rows (4M transitions; 250
# shards = 1B), so its sizes are 4M, 12M, 100M and 1B: whole shards cannot make 1M or 10M.
preset: paper
tasks: [cube-octuple, puzzle-4x5, puzzle-4x6, humanoidmaze-giant]
methods: [fbc, iql, crl, sacbc, nsacbc, hfbc, hiql, sharsa, dsharsa]
easy_tasks: [cube-double, puzzle-4x4]
easy_methods: [fbc, iql, crl, sacbc]
sizes: [1, 10, 100, 1000]
task_sizes: {humanoidmaze-giant: [1, 3, 25, 250]}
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
