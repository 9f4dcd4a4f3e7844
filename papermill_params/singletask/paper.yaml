# The paper's table singletask (appendix "Additional results"): the four reward-based tasks
# cube-quadruple-play-singletask-task1, puzzle-4x5-, puzzle-4x6-play-singletask-task1 and
# humanoidmaze-giant-navigate-singletask-task1, trained on 100M (cube) / 1B (others)
# transitions of play / navigate data with the fixed task's OGBench rewards, measured at 1M
# gradient steps; SARSA and IQL (kappa 0.7) with AWR alpha 10, SAC+BC and n-SAC+BC with BC
# alpha 0.1 (0.01 on humanoidmaze: hr.studies.singletask.SINGLETASK_BC_ALPHA), SHARSA with kappa 0.5 and
# 0.7; [1024] * 4 networks, batch 1024, 15 episodes, 4 seeds. A Ray cluster job, one GPU per run:
#   python -m hr.workbook singletask ray_address=auto --preset paper
# humanoidmaze-giant data needs OGBench's learned expert: put OGBench's files (1000 episodes of
# 4001 rows per shard; 250 shards = 1B) in data_folders' folder.
preset: paper
tasks: [cube-quadruple-singletask-task1, puzzle-4x5-singletask-task1, puzzle-4x6-singletask-task1,
        humanoidmaze-giant-singletask-task1]
methods: [iql]
sizes: [1000]
task_sizes: {cube-quadruple-singletask-task1: [100], humanoidmaze-giant-singletask-task1: [250]}
seeds: 4
steps: 1000000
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
task_data: {humanoidmaze-giant-singletask-task1: {episodes_per_shard: 1000, episode_length: 4001}}
data_folders: {humanoidmaze-giant-singletask-task1: cache/datasets/humanoidmaze-giant-navigate-v0}
backend: ray
ray_address: null
ray_resources: {num_cpus: 8, num_gpus: 1}
threads_per_run: null
workers: 1
generate_workers: 1
eval_workers: 4
