# The paper's settings (appendix E.1, table hyp_didactic): a GPU job.
# Ablation values (larger widths, smaller lr and tau) are not given in the paper; these are
# our choice of "larger / smaller" around the defaults.
preset: paper
horizons: [256, 512, 1024, 2048, 4096]
n_step: 64
width: 512
depth: 3
batch_size: 512
lr: 3.0e-4
lr_schedule: constant
tau: 0.005
steps: 5000000
eval_interval: 100000
seeds: 4
lock_seed: 0
ablation_horizons: [1024, 4096]
ablation_widths: [1024, 2048]
ablation_lrs: [1.0e-4, 3.0e-5]
ablation_taus: [0.001, 0.0005]
dataset_horizons: [256, 1024, 4096]
env_horizon: 512
