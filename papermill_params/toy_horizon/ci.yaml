# Exercises every code path of the notebook in well under 2 minutes on 2 cores.
# Its numbers mean nothing and are never committed.
preset: ci
horizons: [8, 16]
n_step: 4
width: 32
depth: 2
batch_size: 64
steps: 400
eval_interval: 100
seeds: 2
ablation_horizons: [16]
ablation_widths: [48]
ablation_lrs: [1.0e-4]
ablation_taus: [0.001]
dataset_horizons: [16]
env_horizon: 64
