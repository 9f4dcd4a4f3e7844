# The notebook's defaults: real, small results committed under results/data_scaling/cpu/.
# puzzle-3x3 at 0.1M and 1M transitions (1 and 10 shards of 100 play episodes of 1001 rows),
# flow BC and SAC+BC (standard) vs n-step SAC+BC and SHARSA (horizon reduction), [256] * 4
# networks, batch 256, 30K steps, 3 seeds, evaluations at 10K, 20K and 30K steps (no step-1
# evaluation: `eval_from`) with 15 episodes per goal (75 episodes): table results_1 reads the
# 10K evaluation, results_2 and the scaling figures the last one (last_k 1). 24 runs, two at a
# time. Settings from the calibration in results/benchmarks/data_scaling_calibration.md (the
# seed-0 runs at 0.1M are those runs: same settings, same run ids).
# Cost, as run (the runs' wall times, every session of a resumed one, two at a time on the 2
# cores; `python -m hr.costs`):
# ~9.8 core-hours for the 24 runs, 7-66 min a run (some beside other jobs); an evaluation of 75
# episodes ~2-3 min (MuJoCo-bound); generating the 1M transitions ~16 min on 2 cores. Spread the
# runs over sessions with `python -m hr.sweep --preset cpu --max-runs N`
# (finished runs are archived in results/runs/ and reused on any machine; an interrupted run
# resumes from its last checkpoint on the same machine); `python -m hr.workbook data_scaling`
# then draws from the finished runs.
preset: cpu
