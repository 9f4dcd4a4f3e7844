# The notebook's defaults: real, small results committed under results/singletask/cpu/.
# On the shared footing of the other cpu presets (papermill_params/data_scaling/cpu.yaml and
# its calibration, results/benchmarks/data_scaling_calibration.md): the same 0.1M transitions
# of puzzle-3x3 play data (1 shard of 100 episodes x 1001 rows, data seed 0: nothing new is
# generated), [256] * 4 networks, batch 256, 30K steps, evaluations at 10K, 20K and 30K
# (`eval_from`: no evaluation at step 1) with 15 episodes of the one task, a run's point its
# last evaluation; the six methods of table singletask, 3 seeds: 18 runs, two at a time.
# 3 seeds, not 2: at 2 seeds the paper's comparison SHARSA (κ 0.5) above SARSA was close
# (SHARSA 53.3, 86.7%; SARSA 66.7, 33.3%), and so was n-SAC+BC against SAC+BC (0, 20% vs 13.3,
# 13.3%).
# The task: single-task 1, the paper's. Chosen by seed-0 checks of SHARSA (κ 0.5) and SAC+BC
# (record: results/benchmarks/singletask_task_check.md). Single-task 2 was tried first (goal 2
# separates SHARSA, 13-33%, from SAC+BC and flow BC, 0%, in the goal-conditioned calibration
# runs) but is hopeless here: SHARSA, SAC+BC and SARSA seed 0 were 0.0% at 10K, 20K and 30K
# steps (archived runs c061f9dbc31e138d, 730dd915c75f75b8, 268671e18161593c); without hindsight
# goal relabelling, 0.1M play transitions rarely show that task's reward. Single-task 1 is
# neither trivial nor hopeless: SHARSA 6.7/6.7/53.3% and SAC+BC 0/0/13.3% at 10K/20K/30K
# (a2032bdfb23862f4, c1299adbefc15bd8, now this preset's own seed-0 runs).
# Cost, measured (wall times of this preset's runs, two at a time on the 2 cores): ~15-17 min
# a run (SARSA, IQL, SAC+BC, n-SAC+BC), ~19 min (SHARSA); an evaluation of 15 episodes
# 0.2-0.6 min: ~5 core-hours for the 18 runs.
# Spread it over sessions (`python -m hr.sweep --notebook singletask --max-runs N`): finished
# runs are archived in results/runs/ and an interrupted run resumes from its last checkpoint.
preset: cpu
tasks: [puzzle-3x3-singletask-task1]
methods: [iql]
sizes: [1]
early_step: 30000
easy_methods: []
# table singletask's columns: SARSA = IQL with expectile 0.5; SHARSA (κ 0.7) = IQL value
# learning inside SHARSA
variants:
  SARSA: {methods: [iql], agent: {expectile: 0.5, actor_loss: awr, alpha: 10.0}}
  IQL: {methods: [iql], agent: {expectile: 0.7, actor_loss: awr, alpha: 10.0}}
  SAC+BC: {methods: [sacbc]}
  n-SAC+BC: {methods: [nsacbc]}
  SHARSA (κ 0.5): {methods: [sharsa]}
  SHARSA (κ 0.7): {methods: [sharsa], agent: {value_learning: iql, value_expectile: 0.7}}
