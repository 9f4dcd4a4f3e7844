"""Checks every sweep notebook's tests share: its parameters are the study config's fields, its
``cpu`` preset is its defaults, its presets resolve to distinct runs, and a ``ci`` run into temp
folders writes each figure (PNG and PDF) and an executed notebook without warnings, errors, ANSI
codes or stray prints (:func:`notebook_problems`, also used on the committed results)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import yaml

from hr import sweep, workbook
from hr.config import build
from hr.studies.data_scaling import StudyConfig, study_runs

notebook_defaults = workbook.notebook_defaults

# The settings an ablation's cpu preset keeps equal to data_scaling's so that its default runs
# are data_scaling's runs (seeds may be fewer: the shared runs are then a subset).
SHARED_RUN_KEYS = ("tasks", "episodes_per_shard", "episode_length", "data_seed", "batch_size",
                   "steps", "eval_interval", "eval_episodes", "eval_max_steps", "hidden",
                   "common_overrides", "agent_overrides", "train_overrides")


def preset(notebook: str, name: str) -> StudyConfig:
    return build(StudyConfig, workbook.load_preset(notebook, name))


def check_parameters_are_the_config_fields(notebook: str) -> None:
    nb = workbook.ROOT / "notebooks" / f"{notebook}.ipynb"
    assert workbook.notebook_parameters(nb) == set(StudyConfig.__dataclass_fields__)


def check_cpu_preset_is_the_notebook_default(notebook: str, complete: bool = True) -> None:
    """Every key of the cpu preset has the notebook's default value (checked one key at a time
    on top of the defaults, so that cross-field validation holds), and the whole preset is the
    defaults; ``complete``: the preset alone (the study config's defaults for what it does not
    name) is the notebook's defaults too."""
    defaults = notebook_defaults(notebook)
    cpu = yaml.safe_load(workbook.preset_path(notebook, "cpu").read_text())
    assert set(cpu) <= set(defaults)
    base = build(StudyConfig, defaults)
    for key, value in cpu.items():
        assert build(StudyConfig, {**defaults, key: value}) == base, key
    assert build(StudyConfig, {**defaults, **cpu}) == base
    if complete:
        assert preset(notebook, "cpu") == base


def check_preset_resolves_to_distinct_runs(notebook: str, name: str) -> list[sweep.Run]:
    cfg = preset(notebook, name)
    runs = study_runs(cfg)
    assert len({r.id for r in runs}) == len(runs) > 0
    return runs


def run_ci(notebook: str, tmp_path, figures) -> object:
    """Run the notebook's ci preset with every root in ``tmp_path``; check where it wrote and
    that each figure exists as PNG and PDF. Returns the results folder."""
    params = {"results_root": str(tmp_path / "results"), "runs_root": str(tmp_path / "runs"),
              "dataset_root": str(tmp_path / "datasets")}
    out = workbook.run(notebook, "ci", params, progress=False)
    assert out == tmp_path / "results" / notebook / "ci"
    for fig in figures:
        for ext in ("png", "pdf"):
            assert (out / f"{fig}.{ext}").stat().st_size > 1000, fig
    check_clean(out / f"{notebook}.ipynb")
    return out


# What an executed notebook must not show: errors, anything on stderr (warnings, bars, logs),
# ANSI colour codes, widgets, warnings or tracebacks printed to stdout, training's own prints.
_NOISE = re.compile(r"Traceback \(most recent call last\)|\w+Warning\b|GLFWError|IProgress|"
                    r"^step \d+: overall success", re.MULTILINE)


def notebook_problems(path) -> list[str]:
    """The noisy outputs of an executed notebook, one line each (cell index and what)."""
    nb = json.loads(Path(path).read_text())
    problems = []
    for i, cell in enumerate(nb.get("cells", [])):
        for out in cell.get("outputs", []):
            kind = out.get("output_type")
            if kind == "error":
                problems.append(f"cell {i}: error {out.get('ename')}: {out.get('evalue', '')[:120]}")
                continue
            if kind == "stream":
                text = "".join(out.get("text", ""))
                if out.get("name") == "stderr":
                    problems.append(f"cell {i}: stderr: {text.strip()[:160]!r}")
                    continue
            else:
                data = out.get("data", {})
                if "application/vnd.jupyter.widget-view+json" in data:
                    problems.append(f"cell {i}: a widget (a progress bar that needs ipywidgets)")
                text = "".join(v if isinstance(v, str) else "".join(v)
                               for k, v in data.items() if k.startswith("text/"))
            if "\x1b[" in text:
                problems.append(f"cell {i}: ANSI escape codes: {text[text.index(chr(27)):][:80]!r}")
            m = _NOISE.search(text)
            if m:
                problems.append(f"cell {i}: {m.group(0)!r} in {text[max(0, m.start() - 60):m.end() + 60]!r}")
    return problems


def check_clean(path) -> None:
    """Fail with every noisy output of an executed notebook listed."""
    problems = notebook_problems(path)
    assert not problems, f"{path} is not clean:\n" + "\n".join(problems)


def check_bold_follows_the_rule(long) -> None:
    """A table's long-form CSV marks bold exactly the cells :func:`hr.tables.bold_mask` picks
    from its means and intervals (a ci run's numbers decide whether any is bold)."""
    from hr import tables
    from hr.stats import Interval

    rows = [c for c in long.columns if c not in ("method", "mean", "std", "n", "low", "high", "bold")]
    cells = long.assign(iv=[Interval(r["mean"], r["std"], int(r["n"]) if r["n"] == r["n"] else 0, r["low"], r["high"])
                            for _, r in long.iterrows()])
    means = long.pivot(index=rows, columns="method", values="mean")
    ivs = cells.pivot(index=rows, columns="method", values="iv")
    expected = tables.bold_mask(means, ivs)
    assert (long.pivot(index=rows, columns="method", values="bold").astype(bool) == expected).all().all()
