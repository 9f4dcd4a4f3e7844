"""What each committed ``cpu`` study cost, read from its results: the README's cost table.

A sweep study's ``provenance.json`` lists its runs (``run_ids``); each archived run's
``done.json`` has its wall time, one run on one core (runs go two at a time on the 2 cores), so
the sum over a study's runs is its cost in core-hours. Runs shared with a study listed earlier
(the ablations reuse ``data_scaling``'s 0.1M runs) are counted once, where first listed. The
toy study records the sum of its training groups' wall times (``training_wall_time_s``, one group
on one core, two at a time).

    python -m hr.costs            # the markdown table, as the README shows it
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass
from pathlib import Path

from hr import provenance

STUDIES = ("toy_horizon", "data_scaling", "sharsa_ablations", "model_size", "flat_ablations", "singletask")


@dataclass(frozen=True)
class StudyCost:
    notebook: str
    runs: int  # training runs (sweep studies) or training groups (the toy study)
    new_runs: int  # not shared with a study listed before it
    core_hours: float  # of the new runs
    note: str


def study_costs(results: Path | None = None, preset: str = "cpu",
                studies: tuple[str, ...] = STUDIES) -> list[StudyCost]:
    results = Path(results) if results is not None else provenance.repo_root() / "results"
    seen: set[str] = set()
    out = []
    for nb in studies:
        prov = json.loads((results / nb / preset / "provenance.json").read_text())
        if "run_ids" in prov:
            ids = list(prov["run_ids"])
            new = [i for i in ids if i not in seen]
            seconds = sum(json.loads((results / "runs" / i / "done.json").read_text())["wall_time_s"]
                          for i in new)
            seen.update(ids)
            out.append(StudyCost(nb, len(ids), len(new), seconds / 3600, "sum of the runs' wall times"))
        else:
            seconds = float(prov["training_wall_time_s"])
            out.append(StudyCost(nb, int(prov["groups"]), int(prov["groups"]), seconds / 3600,
                                 "sum of the training groups' wall times"))
    return out


def markdown(costs: list[StudyCost]) -> str:
    rows = ["| notebook | runs (new) | core-hours | how counted |", "| --- | ---: | ---: | --- |"]
    rows += [f"| `{c.notebook}` | {c.runs} ({c.new_runs}) | {c.core_hours:.1f} | {c.note} |" for c in costs]
    rows.append(f"| all six | {sum(c.new_runs for c in costs)} | {sum(c.core_hours for c in costs):.1f} | |")
    return "\n".join(rows)


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--results", default=None, help="results folder (default: the checkout's)")
    p.add_argument("--preset", default="cpu")
    args = p.parse_args(argv)
    print(markdown(study_costs(args.results, args.preset)))


if __name__ == "__main__":
    main()
