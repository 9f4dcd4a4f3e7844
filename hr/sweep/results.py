"""Reading results back: the finished runs' CSVs as one frame (:func:`load_evals`,
:func:`load_train`) and the hyperparameter table of a grid, read from the resolved configs."""
from __future__ import annotations

import os
from collections.abc import Iterable, Sequence

import pandas as pd

from hr.sweep.execute import finished_dir, run_dir
from hr.sweep.runs import NEUTRAL_SETTINGS, Run

__all__ = ['load_evals', 'load_train', 'hyperparameter_table']

# --------------------------------------------------------------------------------------------
# Reading results back
# --------------------------------------------------------------------------------------------


def _key_columns(run: Run) -> dict:
    return {"run": run.id, "method": run.agent, "variant": run.variant, "task": run.task,
            "dataset": run.data.dataset_name, "num_shards": run.num_shards, "size": run.size,
            "seed": run.seed}


def _load(runs: Iterable[Run], root, name: str, finished_only: bool, archive=None):
    frames = []
    for r in runs:
        d = finished_dir(root, r, archive)
        if d is None:
            if finished_only:
                continue
            d = run_dir(root, r)
        path = d / name
        if not path.is_file():
            continue
        df = pd.read_csv(path)
        if "success" not in df.columns and "eval/overall_success" in df.columns:
            df["success"] = df["eval/overall_success"]
        for k, v in _key_columns(r).items():
            df[k] = v
        frames.append(df)
    if not frames:
        return pd.DataFrame(columns=list(_key_columns(runs[0]) if runs else []))
    df = pd.concat(frames, ignore_index=True)
    keys = list(_key_columns(runs[0]))
    return df[keys + [c for c in df.columns if c not in keys]]


def load_evals(runs: Sequence[Run], root: str | os.PathLike = "cache/runs",
               finished_only: bool = True, archive: str | os.PathLike | None = None):
    """The ``eval.csv`` rows of the runs (finished ones by default), with the run's keys
    (``run, method, variant, task, dataset, num_shards, size, seed``) as columns, and
    ``success`` (the overall success, ``eval/overall_success`` of :mod:`hr.train`)."""
    return _load(runs, root, "eval.csv", finished_only, archive)


def load_train(runs: Sequence[Run], root: str | os.PathLike = "cache/runs",
               finished_only: bool = True, archive: str | os.PathLike | None = None):
    """The ``train.csv`` rows of the runs, with the run's keys as columns."""
    return _load(runs, root, "train.csv", finished_only, archive)


def hyperparameter_table(runs: Sequence[Run]):
    """The settings of the runs as the paper's tables show them, from the resolved configs:
    ``(common, per_method)`` frames; ``common`` holds the settings with one value across every
    run (one column), ``per_method`` those that differ, one column per ``(task, method)``. A
    training setting at its neutral value in every run (:data:`NEUTRAL_SETTINGS`: one added
    after runs were made, e.g. ``eval_at`` empty) changes nothing and is left out."""
    cols = {}
    for r in runs:
        name = f"{r.task} / {r.agent}{f' [{r.variant}]' if r.variant else ''}"
        flat = {**{f"agent.{k}": v for k, v in r.agent_config.items()},
                **{f"train.{k}": v for k, v in r.train.items()},
                "data.episodes_per_shard": r.data.episodes_per_shard,
                "data.episode_length": r.data.episode_length}
        cols.setdefault(name, {k: str(v) if isinstance(v, list | tuple) else v for k, v in flat.items()})
    df = pd.DataFrame(cols)
    neutral = {f"train.{k}": str(v) if isinstance(v, list | tuple) else v
               for k, v in NEUTRAL_SETTINGS["train"].items()}
    df = df.drop(index=[k for k, v in neutral.items() if k in df.index and (df.loc[k] == v).all()])
    sizes = sorted({r.size for r in runs})
    one = df.apply(lambda row: row.dropna().astype(str).nunique() <= 1 and row.notna().all(), axis=1)
    common = df[one].iloc[:, :1].rename(columns={df.columns[0]: "value"}) if len(df.columns) else df
    per = df[~one].fillna("-")
    common = pd.concat([common, pd.DataFrame({"value": [", ".join(str(s) for s in sizes),
                                                        len({r.seed for r in runs})]},
                                             index=["dataset sizes (transitions)", "seeds"])])
    return common, per

