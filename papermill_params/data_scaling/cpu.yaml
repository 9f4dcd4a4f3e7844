# The notebook's defaults: real, small results committed under results/data_scaling/cpu/.
# puzzle-3x3 at 0.1M, 0.3M and 1M transitions (shards of 100 play episodes of 1001 rows),
# flow BC and SAC+BC (standard) vs n-step SAC+BC and SHARSA (horizon reduction), [128] * 3
# networks, batch 256, 25K steps, evaluations every 5K with 2 episodes per goal, 2 seeds:
# 24 runs, two at a time.
# Expected cost on the shared 2-core machine (load ~5, measured with 3K-step runs): ~35 min to
# generate the 1.1M transitions, then ~2.3 h for the runs (training 45-250 steps/s, an
# evaluation ~40 s): about 3 hours; less on idle cores. The run cache lets it be spread over
# sessions: `python -m hr.sweep --preset cpu --max-runs 6` advances it (finished runs are kept,
# an interrupted run resumes from its last checkpoint), and the notebook run at the end
# (`python -m hr.workbook data_scaling`) reuses every finished run.
preset: cpu
tasks: [puzzle-3x3]
methods: [fbc, sacbc, nsacbc, sharsa]
easy_tasks: []
sizes: [1, 3, 10]
seeds: 2
steps: 25000
eval_interval: 5000
early_step: 5000
eval_episodes: 2
batch_size: 256
hidden: [128, 128, 128]
episodes_per_shard: 100
episode_length: 1001
data_seed: 0
backend: local
workers: 2
threads_per_run: 1
generate_workers: 2
eval_workers: 1
