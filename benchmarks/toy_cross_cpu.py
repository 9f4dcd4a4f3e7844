"""Write results/benchmarks/toy_cross_cpu/README.md from the committed CSVs: toy_horizon's cpu
preset on two CPU models (results/toy_horizon/cpu/, and the second machine's run kept in
results/benchmarks/toy_cross_cpu/), and the check that the processor, not the code, moved the
numbers (the H = 20 groups retrained with the training commit's code on the second machine).

    python benchmarks/toy_cross_cpu.py
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
HERE = ROOT / "results/benchmarks/toy_cross_cpu"
METRICS = ["success", "final_success", "td_error", "q_error"]


def _means(summary: pd.DataFrame) -> pd.DataFrame:
    horizon = summary[summary.study == "horizon"]
    return (horizon.groupby(["horizon", "method"])
            .agg(q=("q_error", "mean"), td=("td_error", "mean"), succ=("success", "mean"))
            .unstack("method"))


def main() -> None:
    intel = pd.read_csv(ROOT / "results/toy_horizon/cpu/summary.csv")
    amd = pd.read_csv(HERE / "summary_amd_epyc.csv")
    old = pd.read_csv(HERE / "summary_h20_at_704097c_amd_epyc.csv")
    pi = json.loads((ROOT / "results/toy_horizon/cpu/provenance.json").read_text())
    pa = json.loads((HERE / "provenance_amd_epyc.json").read_text())
    mi, ma = _means(intel), _means(amd)
    one, n = "1-step DQN", "n-step DQN"
    rows = []
    for h in mi.index:
        def ratio(m, k, h=h):
            return m.loc[h, (k, one)] / m.loc[h, (k, n)]
        rows.append(f"| {h} | {ratio(mi, 'q'):.2f} | {ratio(ma, 'q'):.2f} | {ratio(mi, 'td'):.2f} | "
                    f"{ratio(ma, 'td'):.2f} | {mi.loc[h, ('succ', one)]:.2f} / {mi.loc[h, ('succ', n)]:.2f} | "
                    f"{ma.loc[h, ('succ', one)]:.2f} / {ma.loc[h, ('succ', n)]:.2f} |")
    new20 = amd[(amd.study == "horizon") & (amd.horizon == 20)]
    pairs = old.merge(new20, on=["method", "horizon", "seed"], suffixes=("_old", "_new"))
    same = all((pairs[c + "_old"] == pairs[c + "_new"]).all() for c in METRICS)
    trained = pi["trained_at_commits"][0][:7]
    verdict = "bit-identical" if same else "NOT identical"
    header = ("| H | Q-error ratio (Intel) | Q-error ratio (AMD) | TD-error ratio (Intel) | TD-error ratio (AMD) "
              "| success 1-step / 16-step (Intel) | (AMD) |")
    text = f"""# toy_horizon's cpu preset on two CPU models

The README's first command (`pip install -e . && python -m hr.workbook toy_horizon`, the cpu
preset's defaults) was run on a clean clone of {pa['commit'][:7]} on an {pa['device']['cpu']} machine
(2 cores, {pa['wall_time_s'] / 60:.0f} min, {pa['finished_at']}). The committed
`results/toy_horizon/cpu/` was trained at {trained} on an {pi['device']['cpu']} machine.
Same packages for the toy (JAX, Flax, Optax, NumPy; only MuJoCo differed, which the toy does not use).

The numbers differ, and the cause is the processor, not the code: the H = 20 groups retrained
with the code of {trained} on the same {pa['device']['cpu']} machine (worktree at that commit,
`run_study` with horizons [20] and no ablations, `summary_h20_at_704097c_amd_epyc.csv`) are
{verdict} to the new code's ({len(pairs)} runs: success, final success, TD error and Q error).
XLA compiles different CPU code per processor (vector width, fused kernels), so float results
are reproducible bit for bit on one CPU model, not across models.

Mean over 3 seeds per horizon, 1-step DQN against 16-step DQN:

{header}
| ---: | ---: | ---: | ---: | ---: | --- | --- |
""" + "\n".join(rows) + """

The reading is the same on both: at H = 320 the Q-error ratio is large with TD errors alike (the
paper's direction), while below H = 320 the Q errors are near their floor and their ratio is not
stable from one processor to the other (the table); with 3 seeds a side neither run can claim a
difference (the claim rule needs 4). The committed results are kept (they say where they came
from); this record is the second machine's run (`summary_amd_epyc.csv`, `provenance_amd_epyc.json`),
written by `python benchmarks/toy_cross_cpu.py`.
"""
    (HERE / "README.md").write_text(text)


if __name__ == "__main__":
    main()
