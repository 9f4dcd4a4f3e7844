# The notebook's defaults: real, small results committed under results/sharsa_ablations/cpu/.
# puzzle-3x3 at 0.1M transitions (1 shard of 100 play episodes of 1001 rows), with exactly the
# data, network, batch, step and evaluation settings of data_scaling's cpu preset ([256] * 4,
# batch 256, 30K steps, evaluations at 10K / 20K / 30K with 15 episodes per goal), so the
# default SHARSA variant (SARSA, rejection sampling, BCE) *is* data_scaling's SHARSA run at 1
# shard (same run ids, shared through cache/runs and results/runs) and is trained once; it takes
# all 3 of data_scaling's seeds (`seeds: 3`), so one run set gives one number in every notebook.
# 6 distinct settings x 2 seeds = 12 runs, 2 of them data_scaling's, two at a time.
# Cost, as run (the runs' wall times, every session of a resumed one, two at a time on the 2
# cores; `python -m hr.costs`): the 10 new runs took ~7.2 core-hours, 30-66 min a run (some
# beside other jobs). Spread it over sessions with `python -m hr.sweep --notebook
# sharsa_ablations --max-runs N`; finished runs are archived and an interrupted run resumes from
# its last checkpoint.
preset: cpu
methods: [sharsa]
sizes: [1]
seeds: 2
variants:
  SARSA: {methods: [sharsa], seeds: 3}
  IQL κ=0.7: {methods: [sharsa], agent: {value_learning: iql, value_expectile: 0.7}}
  IQL κ=0.9: {methods: [sharsa], agent: {value_learning: iql, value_expectile: 0.9}}
  rejection sampling: {methods: [sharsa], seeds: 3}
  DDPG+BC (Gaussian): {methods: [sharsa], agent: {high_extraction: ddpgbc}}
  FQL (flow): {methods: [sharsa], agent: {high_extraction: fql}}
  BCE: {methods: [sharsa], seeds: 3}
  regression: {methods: [sharsa], agent: {value_loss: squared}}
