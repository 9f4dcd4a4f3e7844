# The notebook's defaults: real, small results committed under results/toy_horizon/cpu/.
# Chosen from the calibration in results/benchmarks/toy_calibration.md (benchmarks/calibrate_toy.py):
# [64] * 3 and batch 128 keep a group's fused loop cheap enough for 150K steps; 5 horizons span
# 16x (20 .. 320, all > n); the ablations sit at H = 320, where 1-step DQN's success is neither 0
# nor 1. 4 seeds a point (the paper's count), the fewest with which a reading can claim a
# difference or a trend (hr.stats.MIN_SEEDS; with three every reading said "cannot tell").
# 12 training groups of 150K steps, two at a time: 20m12s on 2 idle cores with three seeds
# (measured at e1142e8).
# The paper's lr (3e-4), cosine-annealed to 1% of it over the first 80% of the steps and held there
# (lr_schedule: cosine-hold): with a constant lr the TD loss never levels off on this budget (no
# noise floor with deterministic targets; calibration tags A-D), annealed both learners' TD losses
# settle (|change| < 20% over the last fifth, calibration tags F-G), so the study compares fitted
# learners, as the paper's claim needs. The `paper` preset keeps the paper's constant lr.
preset: cpu
