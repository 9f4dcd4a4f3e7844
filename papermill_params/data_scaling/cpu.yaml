# The notebook's defaults: real, small results committed under results/data_scaling/cpu/.
# puzzle-3x3 at 0.1M, 0.3M and 1M transitions (shards of 100 play episodes of 1001 rows),
# flow BC and SAC+BC (standard) vs n-step SAC+BC and SHARSA (horizon reduction), [128] * 3
# networks, batch 256, 30K steps, 3 episodes per evaluation goal, 2 seeds: 24 runs.
# Expected cost on 2 otherwise idle cores: ~20 min to generate the 1.1M transitions, then
# ~4-7 min per run with two runs at a time, about 2-3 hours in all. The run cache lets it be
# spread over sessions: `python -m hr.sweep --preset cpu --max-runs 6` advances it, and the
# notebook run at the end reuses every finished run.
preset: cpu
tasks: [puzzle-3x3]
methods: [fbc, sacbc, nsacbc, sharsa]
easy_tasks: []
sizes: [1, 3, 10]
seeds: 2
steps: 30000
eval_interval: 6000
early_step: 6000
eval_episodes: 3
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
