# The notebook's defaults: real, small results committed under results/toy_horizon/cpu/.
# About 20 minutes on 2 CPU cores. See the notebook's last section for what it can show.
preset: cpu
horizons: [64, 256, 1024]
n_step: 16
width: 128
depth: 3
batch_size: 256
lr: 3.0e-4
tau: 0.005
steps: 20000
eval_interval: 1000
seeds: 2
lock_seed: 0
ablation_horizons: [256]
ablation_widths: [256]
ablation_lrs: [1.0e-4]
ablation_taus: [0.001]
dataset_horizons: [256]
env_horizon: 512
