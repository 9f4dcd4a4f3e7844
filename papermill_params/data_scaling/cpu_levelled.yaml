# The calibrated data-scaling study (issue #32), replacing the `cpu` preset once its runs have
# finished: each setting below is decided by a calibration recorded in results/benchmarks/
# (data_scaling_*.md, seed 0; one seed chooses settings and claims nothing).
# - Tasks: puzzle-3x3, the longer-horizon task (puzzle-4x4 reads near 0 for 125K steps even at 1M,
#   data_scaling_long_task.md), and cube-single, the easier one for figure flat_easy
#   (data_scaling_easy_task.md: SAC+BC at 1M levels off inside 240K).
# - Sizes: 3, 10, 30 and 100 shards of 10 play episodes of 1001 rows (0.03M to 1M transitions,
#   33x, data seed 0; a size is the first shards of the larger ones).
# - Budget: 240K steps of batch 64 with [256]x4 networks (data_scaling_budget.md: at 240K SHARSA
#   and SAC+BC meet the levelling criterion at 0.1M and 1M; 120K left SHARSA at 1M climbing).
# - Evaluations (15 episodes per goal, 75 an evaluation) only where something reads them: 48K
#   (a fifth of training, the paper's 1M of 5M: table results_1) and every 20K from 120K to 240K,
#   so that the levelling check has the middle third's 120K and 140K and five rounds in the last
#   third (160K-240K); a run's point is the mean of its last three (200K, 220K, 240K).
# - 4 seeds a point (the paper's count), so that a difference can be claimed (Welch's t, 5%).
# - Levelling check by extension (extension_steps 320K; data_scaling_extension.md): a run whose
#   curve does not meet the levelling criterion at 240K, while its checkpoint is kept, is trained
#   on to 320K (hr.sweep.extend; `python -m hr.sweep ... steps=320000 extension_steps=null
#   --extend-kept`, the same filters: only the runs whose 240K checkpoint this machine has) and
#   the table `levelling` judges it by hr.stats.extension_check (its mean of the last three at
#   240K against that at 320K); its point stays the 240K run's. An extension costs a third of a
#   run: the first five (SAC+BC at 0.3M) took 1.6 core-hours together, not in the cost below.
# Methods join as their settings are calibrated (their run ids do not change the others'): SHARSA
# (nothing of it is tuned per task); n-SAC+BC with alpha 1 (data_scaling_alpha.md: the best of
# 0.1, 0.3, 1, 3 on 0.1M, mean of the last three 9.8% against 4.9% or less); SAC+BC on puzzle-3x3
# with the inherited alpha 0.3 (data_scaling_sacbc_alpha.md: 14.7% against 9.3% at 1 and 4.0% at
# 0.1); SAC+BC on cube-single (the flat_easy contrast) with alpha 3 (data_scaling_easy_alpha.md:
# at 1M the best of 0.3, 1, 3, 10: mean of the last three 93.8% against 85.3% at 1, 54.2% at 0.3
# and 39.6% at 10). Flow BC is left out for cost.
# Cost, projected by `python -m hr.sweep --preset cpu_levelled --estimate` from the archived
# runs' rates (mostly two at a time on the 2 cores, some beside CI or a third run, which raises
# the projection; each run from step 0), with 43 of the 64 runs finished: SHARSA's 8 left ~12.9
# core-hours, n-SAC+BC's 5 ~5.4, SAC+BC's on puzzle-3x3 (4) ~4.8 and on cube-single (4)
# ~3.8: 27.0 core-hours left, about 14 hours of two runs at a time. With the 66.2 core-hours
# the 43 finished runs took (their wall times, every session; some were held back behind test
# suites; not counting 2.5 of two runs trained on data an AVX-512 machine generated differently,
# results/benchmarks/generation_cpu.md, not archived) the study comes to ~93 core-hours, about
# 2.3x the ~40 the issue allows.
# Dataset generation is not in these: puzzle-3x3's shards 10-29 (220K transitions) took 468 s on
# one worker (471 transitions/s), so a 100-shard dataset is about 40 min of one core; make them
# ahead of the 1M runs, shard by shard (an interrupted call resumes), with
#   nice -n 15 python -m hr.sweep --notebook data_scaling --preset cpu_levelled --datasets "sizes=[100]"
# Spread over sessions (a run is ~40-85 min on one core; a run stopped midway resumes only on the
# same machine, so start only the runs projected to finish in the hours left, --within):
#
#   pip install -e . -c constraints.txt   # one MuJoCo (and JAX) for every run of the study
#   nice -n 15 python -m hr.sweep --notebook data_scaling --preset cpu_levelled --within 2.5
#   ... --within 2.5 "methods=[nsacbc]" "easy_tasks=[]" "task_agent_overrides={}"  # one method's puzzle-3x3 runs
#   ... --within 2.5 "tasks=[cube-single]" "methods=[sacbc]" "easy_tasks=[]"      # the cube-single runs
#   python -m hr.sweep --notebook data_scaling --preset cpu_levelled --status
preset: cpu_levelled
tasks: [puzzle-3x3]
methods: [sharsa, nsacbc, sacbc]
agent_overrides: {nsacbc: {alpha: 1.0}}
easy_tasks: [cube-single]
easy_methods: [sacbc]
task_agent_overrides: {cube-single: {sacbc: {alpha: 3.0}}}
sizes: [3, 10, 30, 100]
seeds: 4
steps: 240000
eval_interval: 20000
early_step: 48000
eval_episodes: 15
last_k: 3
extension_steps: 320000
batch_size: 64
hidden: [256, 256, 256, 256]
train_overrides: {eval_from: 120000, eval_at: [48000], save_interval: 10000}
episodes_per_shard: 10
episode_length: 1001
data_seed: 0
backend: local
workers: 2
threads_per_run: 1
generate_workers: 2
eval_workers: 1
