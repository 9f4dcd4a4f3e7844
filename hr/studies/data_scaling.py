"""The data-scaling study (``notebooks/data_scaling.ipynb``, sections 5-6 and appendix A):
every method trained on 1M to 1B transitions of each task; figures ``teaser``, ``flat_data`` /
``hrl_data``, ``flat_main`` / ``hrl_main``, ``flat_easy``, tables ``results_1``, ``results_2``.

Its config, :class:`DataScalingConfig`, is the config of every sweep notebook
(:data:`StudyConfig`): the ablation notebooks are *variants* of this grid, so that the runs they
share with it (same resolved settings, same run id) are trained once. :func:`study_runs` builds
the grid's runs for :mod:`hr.sweep`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import pandas as pd

from hr import methods as method_table
from hr import plotting, readings, stats, sweep, tables
from hr.config import build, evaluation_steps, require
from hr.evaluation import goal_columns
from hr.methods import AGENTS
from hr.presets import load_preset, notebook_defaults
from hr.sweep import Run, expand
from hr.tasks import Task
from hr.train import TrainConfig

__all__ = ["DataScalingConfig", "StudyConfig", "study_runs", "variant_order", "scaling", "training_curves",
           "teaser", "PAPER_COMPARISONS", "reading", "points_label", "footnote",
           "preset_scope", "seeds_text", "scope", "points_what", "episodes_text",
           "hyp_table", "levelling_table", "levelling_markdown", "levelling_summary", "LEVELLED",
           "extension_twins", "extension_evals", "EXTENSION_COLUMNS", "extension_cells", "CELL_MEETS",
           "paper_predicts", "against_paper", "levelling_caveat", "PAPER_RULE"]


@dataclasses.dataclass(frozen=True)
class DataScalingConfig:
    """Parameters of ``notebooks/data_scaling.ipynb``. Defaults are the ``cpu`` preset.

    The grid is ``methods x tasks x sizes x seeds`` plus ``easy_methods x easy_tasks x sizes x
    seeds`` (figure ``flat_easy``); runs the two grids share are run once. ``sizes`` are numbers
    of shards of ``episodes_per_shard`` episodes of ``episode_length`` rows (the paper: 1000 x
    1001, so 1, 10, 100, 1000 shards are 1M .. 1B); ``task_sizes`` / ``task_data`` override
    them per task and ``data_folders`` points a task at user-provided OGBench files (needed for
    humanoidmaze, whose data cannot be generated here). ``steps = None`` is each task's paper
    value (5M; 2.5M for cube-double and puzzle-4x4). ``early_step`` is the evaluation of table
    ``results_1`` (the paper's 1M); ``results_2`` and the scaling curves use the mean of the
    last ``last_k`` evaluations (the paper: 3, its 4.5M, 4.75M and 5M; a short run evaluated at
    a third, two thirds and the end of training reads its last one, so that the point is the
    trained policy, not an average over training).

    ``variants`` (the ablation notebooks) maps a label to ``{"methods": [...], "agent": {...},
    "train": {...}, "seeds": n}`` (each key optional): that variant runs ``methods`` (default:
    the grid's) with the agent-config and training overrides given, on every task and size, with
    ``seeds`` seeds (default: ``seeds``; a variant whose runs another notebook shares takes all
    of that run set's seeds, so that one run set gives one number everywhere); empty (the
    default) is the plain grid. Variants that resolve to the same settings are one run.
    """

    preset: str = "cpu"
    """papermill_params/<notebook>/<preset>.yaml, and the results folder's name"""
    tasks: tuple[str, ...] = ("puzzle-3x3",)
    """the grid's tasks (or singletasks, ``<task>-singletask[-taskN]``)"""
    methods: tuple[str, ...] = ("fbc", "sacbc", "nsacbc", "sharsa")
    """hr.methods keys; also those of a variant that names none"""
    easy_tasks: tuple[str, ...] = ()
    """the tasks of figure flat_easy (the short-horizon contrast)"""
    easy_methods: tuple[str, ...] = ("fbc", "iql", "crl", "sacbc")
    """the methods of figure flat_easy"""
    sizes: tuple[int, ...] = (1, 10)
    """dataset sizes, in shards of episodes_per_shard episodes"""
    task_sizes: dict = dataclasses.field(default_factory=dict)
    """{task: [shards, ...]}"""
    seeds: int = 3
    """seeds per point (a variant may set its own)"""
    steps: int | None = 30_000
    """gradient steps per run; None: the task's paper value (5M / 2.5M)"""
    eval_interval: int = 10_000
    """steps between evaluations"""
    early_step: int = 10_000
    """the evaluation of table results_1"""
    eval_episodes: int = 15
    """episodes per evaluation goal"""
    last_k: int = 1
    """evaluations a run's point averages"""
    extension_steps: int | None = None
    """levelling check: runs trained on to this many steps (hr.sweep.extend) judge their budget"""
    eval_max_steps: int | None = None
    """episode step limit; None: the registered episode length"""
    batch_size: int | None = 256
    """None: the trainer's (hr.train.TrainConfig), the paper's 1024"""
    hidden: tuple[int, ...] | None = (256, 256, 256, 256)
    """every network's MLP; None: the paper's [1024] * 4"""
    common_overrides: dict = dataclasses.field(default_factory=dict)
    """agent settings for every method"""
    agent_overrides: dict = dataclasses.field(default_factory=dict)
    """{method: {setting: value}}"""
    task_agent_overrides: dict = dataclasses.field(default_factory=dict)
    """{task: {method: {setting: value}}}, over agent_overrides on that task (an alpha tuned per task)"""
    train_overrides: dict = dataclasses.field(default_factory=lambda: {"eval_from": 10_000})
    """hr.train.TrainConfig settings (eval_from: no step-1 evaluation)"""
    variants: dict = dataclasses.field(default_factory=dict)
    """{label: {"methods", "agent", "train", "seeds"}}; the first is the default"""
    episodes_per_shard: int = 100
    """play episodes per shard (1000: ~1M transitions)"""
    episode_length: int = 1001
    """rows per play episode (OGBench: 1001)"""
    data_seed: int = 0
    """seed of the generated data"""
    task_data: dict = dataclasses.field(default_factory=dict)
    """{task: {episodes_per_shard, episode_length}}"""
    data_folders: dict = dataclasses.field(default_factory=dict)
    """{task: folder of user-provided OGBench shards}"""
    dataset_root: str = "cache/datasets"
    """where generated datasets are kept"""
    runs_root: str = "cache/runs"
    """where runs train (checkpoints, CSVs)"""
    runs_archive: str | None = "results/runs"
    """finished runs' CSVs, kept in git and reused (None: off)"""
    backend: str = "local"
    """local (worker processes) or ray"""
    workers: int = 2
    """local worker processes (runs at a time)"""
    threads_per_run: int | None = 1
    """XLA / BLAS thread hint per run (None: no limit)"""
    generate_workers: int = 2
    """processes generating dataset shards"""
    ray_address: str | None = None
    """None: RAY_ADDRESS, else a local Ray instance"""
    ray_resources: dict = dataclasses.field(default_factory=lambda: {"num_cpus": 1})
    """Ray resources per run"""
    eval_workers: int = 1
    """environment-stepping processes per run"""
    max_runs: int | None = None
    """start at most this many unfinished runs now"""
    require_complete: bool = True
    """stop before writing results unless every run finished"""
    results_root: str = "results"
    """where results/<notebook>/<preset>/ is written"""

    def validate(self) -> None:
        for name in ("tasks", "methods", "sizes"):
            require(len(getattr(self, name)) > 0, name, "must not be empty")
        for name in ("methods", "easy_methods"):
            unknown = [m for m in getattr(self, name) if m not in AGENTS]
            require(not unknown, name, f"has unknown agent(s) {unknown}; known: {', '.join(AGENTS)}")
        for name, values in (("sizes", self.sizes), *((f"task_sizes.{t}", v) for t, v in self.task_sizes.items())):
            require(all(isinstance(k, int) and k >= 1 for k in values), name,
                    f"must be numbers of shards >= 1, got {list(values)}")
        require(self.seeds >= 1, "seeds", f"must be >= 1, got {self.seeds}")
        require(self.steps is None or self.steps >= 1, "steps", f"must be >= 1, got {self.steps}")
        require(self.eval_interval >= 1, "eval_interval", f"must be >= 1, got {self.eval_interval}")
        require(isinstance(self.train_overrides, Mapping), "train_overrides",
                f"must be a mapping, got {self.train_overrides!r}")
        at = self.train_overrides.get("eval_at", [])
        require(isinstance(at, list | tuple) and all(isinstance(x, int) and not isinstance(x, bool) for x in at),
                "train_overrides.eval_at", f"must be a list of steps, got {at!r}")
        for k in ("eval_from", "eval_interval"):
            v = self.train_overrides.get(k, 1)
            require(isinstance(v, int) and not isinstance(v, bool) and v >= (1 if k == "eval_from" else 0),
                    f"train_overrides.{k}", f"must be a step >= {1 if k == 'eval_from' else 0}, got {v!r}")
        require(self.last_k >= 1, "last_k", f"must be >= 1, got {self.last_k}")
        require(self.extension_steps is None or (self.steps is not None and self.extension_steps > self.steps),
                "extension_steps", f"must be more than steps ({self.steps}), or None; got {self.extension_steps!r} "
                "(to train the runs on to it, set both: steps=<extension_steps> extension_steps=null)")
        require(self.early_step >= 1, "early_step", f"must be >= 1, got {self.early_step}")
        if self.steps is not None:
            need = max(3, self.last_k)
            require(self.steps // self.eval_interval >= need, "steps",
                    f"must allow {need} evaluations after step 1 (steps {self.steps} / eval_interval "
                    f"{self.eval_interval} < {need}): the curves need three and the scaling points "
                    f"average the last {self.last_k}")
            require(self.early_step <= self.steps, "early_step",
                    f"must be at most steps ({self.steps}), got {self.early_step}")
        # Table results_1 reads the runs' evaluation of early_step: one they make.
        horizon = self.steps if self.steps is not None else self.early_step + 3 * max(
            self.train_overrides.get("eval_interval", self.eval_interval), 1)
        evals = self.evaluated_steps(horizon)
        if self.early_step not in evals:
            shown = evals if len(evals) <= 8 else [*evals[:6], "...", evals[-1]]
            listed = ", ".join(s if isinstance(s, str) else f"{s:,}" for s in shown) or "none"
            require(False, "early_step",
                    f"must be a step the runs evaluate at (eval_interval, and train_overrides' "
                    f"eval_from and eval_at: {listed}" + (" ..." if self.steps is None else "")
                    + f"), got {self.early_step:,}")
        require(self.eval_episodes >= 1, "eval_episodes", "must be >= 1")
        require(self.batch_size is None or self.batch_size >= 1, "batch_size", "must be >= 1 (or None: the paper's)")
        require(self.hidden is None or (len(self.hidden) > 0 and all(w > 0 for w in self.hidden)),
                "hidden", f"must be positive widths, got {self.hidden}")
        require(self.backend in ("local", "ray"), "backend", f"must be 'local' or 'ray', got {self.backend!r}")
        require(self.workers >= 1, "workers", f"must be >= 1, got {self.workers}")
        require(self.generate_workers >= 1, "generate_workers", "must be >= 1")
        require(self.max_runs is None or self.max_runs >= 0, "max_runs", "must be >= 0")
        for name, mapping in (("task_sizes", self.task_sizes), ("task_data", self.task_data),
                              ("data_folders", self.data_folders),
                              ("task_agent_overrides", self.task_agent_overrides)):
            for t in mapping:
                require(t in self.tasks or t in self.easy_tasks, name,
                        f"names a task not in the grid: '{t}' (tasks {list(self.tasks)}, easy_tasks "
                        f"{list(self.easy_tasks)}); to leave the task out, drop its entry too, e.g. {name}={{}}")
        for t, d in self.task_data.items():
            bad = set(d) - {"episodes_per_shard", "episode_length"}
            require(not bad, f"task_data.{t}", f"has unknown key(s) {sorted(bad)}; "
                    "known: episodes_per_shard, episode_length")
        for name in ("task_sizes", "common_overrides", "agent_overrides", "train_overrides", "task_data",
                     "data_folders", "ray_resources"):
            require(isinstance(getattr(self, name), Mapping), name,
                    f"must be a mapping, got {getattr(self, name)!r}")
        for a in self.agent_overrides:
            require(a in AGENTS, "agent_overrides", f"names an unknown agent '{a}'")
        for t, per in self.task_agent_overrides.items():
            require(isinstance(per, Mapping) and all(isinstance(o, Mapping) for o in per.values()),
                    f"task_agent_overrides.{t}", f"must map methods to settings, got {per!r}")
            for a in per:
                require(a in AGENTS, f"task_agent_overrides.{t}", f"names an unknown agent '{a}'")
        require(isinstance(self.variants, Mapping), "variants", f"must be a mapping, got {self.variants!r}")
        for label, v in self.variants.items():
            require(isinstance(v, Mapping) and not set(v) - {"methods", "agent", "train", "seeds"},
                    f"variants.{label}", f"must be a mapping with keys among methods, agent, train, seeds; "
                    f"got {v!r}")
            require(isinstance(v.get("seeds", 1), int) and v.get("seeds", 1) >= 1, f"variants.{label}.seeds",
                    f"must be a number of seeds >= 1, got {v.get('seeds')!r}")
            unknown = [m for m in v.get("methods", ()) if m not in AGENTS]
            require(not unknown, f"variants.{label}.methods",
                    f"has unknown agent(s) {unknown}; known: {', '.join(AGENTS)}")

    def evaluated_steps(self, steps: int) -> list[int]:
        """The steps a grid run of ``steps`` steps evaluates at (:func:`hr.config.evaluation_steps`
        of its schedule: ``eval_interval``, or ``train_overrides``' own, from
        ``train_overrides.eval_from``, and ``train_overrides.eval_at``), step 1 included when
        ``eval_from`` is 1."""
        o = self.train_overrides
        return evaluation_steps(steps, o.get("eval_interval", self.eval_interval), o.get("eval_from", 1),
                                o.get("eval_at", ()))

    def resources(self) -> dict:
        return dict(self.ray_resources)

    @property
    def batch(self) -> int:
        """The batch size the runs train with (``batch_size``, or the trainer's default)."""
        return self.batch_size if self.batch_size is not None else TrainConfig.batch_size


# The same parameters serve every sweep notebook (data scaling, and the ablations through
# ``variants``).
StudyConfig = DataScalingConfig


def study_runs(cfg: DataScalingConfig) -> list[Run]:
    """The runs of the data-scaling study, main grid then easy grid, each run once."""
    train = {"eval_interval": cfg.eval_interval, "save_interval": cfg.eval_interval,
             "log_interval": max(1, min(cfg.eval_interval // 4, 10_000)),
             "eval_episodes": cfg.eval_episodes, "eval_max_steps": cfg.eval_max_steps,
             **({} if cfg.batch_size is None else {"batch_size": cfg.batch_size}), **cfg.train_overrides}
    if cfg.steps is not None:
        train["steps"] = cfg.steps
    common = dict(cfg.common_overrides)
    if cfg.hidden is not None:
        common.setdefault("actor_hidden", list(cfg.hidden))
        common.setdefault("value_hidden", list(cfg.hidden))
    execution = {"progress": False, "eval_workers": cfg.eval_workers}
    runs: dict[str, Run] = {}
    variants = cfg.variants or {"": {}}
    for methods, tasks in ((cfg.methods, cfg.tasks), (cfg.easy_methods, cfg.easy_tasks)):
        for task in tasks:
            data = {"episodes_per_shard": cfg.episodes_per_shard, "episode_length": cfg.episode_length,
                    "seed": cfg.data_seed, **cfg.task_data.get(task, {})}
            for label, v in variants.items():
                for r in expand(list(v.get("methods", methods)), [task],
                                list(cfg.task_sizes.get(task, cfg.sizes)), list(range(v.get("seeds", cfg.seeds))),
                                variants={label: dict(v.get("agent", {}))}, common_overrides=common,
                                agent_overrides=_agent_overrides(cfg, task),
                                train={**train, **v.get("train", {})}, data=data,
                                data_folders={task: cfg.data_folders[task]} if task in cfg.data_folders else None,
                                dataset_root=cfg.dataset_root, execution=execution):
                    runs.setdefault(r.id, r)
    return list(runs.values())


def extension_twins(cfg: DataScalingConfig, runs: list[Run]) -> dict[str, Run]:
    """``{run id: its twin}`` for each of ``runs`` that trains fewer than ``cfg.extension_steps``
    steps: the same run (every setting, ``train.eval_at`` included) but trained on to
    ``extension_steps``, which :mod:`hr.sweep.extend` seeds from the run's final checkpoint;
    empty when ``extension_steps`` is None. The twins are not part of the study's sweep: a
    levelling check trains them (``python -m hr.sweep ... steps=<extension_steps>``, the same
    runs) and the table reads those that finished."""
    if cfg.extension_steps is None:
        return {}
    return {r.id: dataclasses.replace(r, train={**r.train, "steps": cfg.extension_steps})
            for r in runs if int(r.train["steps"]) < cfg.extension_steps}


def _agent_overrides(cfg: DataScalingConfig, task: str) -> dict:
    """``agent_overrides`` with ``task_agent_overrides[task]`` over it, per method."""
    per_task = cfg.task_agent_overrides.get(task, {})
    return {m: {**cfg.agent_overrides.get(m, {}), **per_task.get(m, {})}
            for m in dict.fromkeys([*cfg.agent_overrides, *per_task])}


def points_label(cfg: DataScalingConfig) -> str:
    """What a run's point is: ``'the last evaluation'`` or ``'the mean of the last 3
    evaluations'`` (``last_k``)."""
    return "the last evaluation" if cfg.last_k == 1 else f"the mean of the last {cfg.last_k} evaluations"


def points_what(cfg: DataScalingConfig, points: pd.DataFrame) -> str:
    """What a table of run points reads, with its steps from the points themselves: ``'the last
    evaluation (step 30,000)'``, ``'the mean of the last 3 evaluations (steps 4,500,000 to
    5,000,000)'``."""
    first = sorted({int(s) for s in points["first_step"]})
    last = sorted({int(s) for s in points["last_step"]})
    if cfg.last_k == 1 or first == last:
        return f"{points_label(cfg)} (step {', '.join(f'{s:,}' for s in last)})"
    return f"{points_label(cfg)} (steps {', '.join(f'{s:,}' for s in first)} to {', '.join(f'{s:,}' for s in last)})"


def episodes_text(cfg: DataScalingConfig) -> str:
    """``'15 episodes per goal per evaluation'``: the episodes behind a success rate."""
    return f"{cfg.eval_episodes} episodes per goal per evaluation"


def footnote(cfg: DataScalingConfig, detail: str = "") -> str:
    """The last line of every sweep notebook's reading: the preset, seeds, episodes, what a
    run's point is, ``detail`` (e.g. the steps or sizes), and how comparisons are judged."""
    return (f"\n(preset `{cfg.preset}`: {seeds_text(cfg)}, {cfg.eval_episodes} episodes per goal per evaluation, "
            f"success = {points_label(cfg)}" + (f"; {detail}" if detail else "")
            + f"; {readings.rule()}, hr.stats.)")


def _listed(xs) -> str:
    xs = [str(x) for x in xs]
    return xs[0] if len(xs) == 1 else ", ".join(xs[:-1]) + " and " + xs[-1]


def seeds_text(cfg: DataScalingConfig) -> str:
    """``'3 seeds'``, or ``'2 seeds (3: SAC+BC (default), SHARSA)'`` when variants differ."""
    per = {v: s.get("seeds", cfg.seeds) for v, s in cfg.variants.items()}
    other = {v: n for v, n in per.items() if n != cfg.seeds}
    base = stats.count(cfg.seeds, 'seed')
    if not other:
        return base
    by_n = {}
    for v, n in other.items():
        by_n.setdefault(n, []).append(v)
    return base + " (" + "; ".join(f"{n}: {', '.join(vs)}" for n, vs in by_n.items()) + ")"


def preset_scope(cfg: DataScalingConfig, runs=None) -> str:
    """One Markdown bullet saying what a preset runs, every number from its parameters (and
    ``runs``, when given, for the count): tasks and dataset sizes, methods or variants,
    networks, batch, steps, evaluations, seeds, and what a run's point and table results_1 read."""
    short = plotting.short_number
    tasks = list(cfg.tasks) + [t for t in cfg.easy_tasks if t not in cfg.tasks]
    sizes = sorted({n * cfg.task_data.get(t, {}).get("episodes_per_shard", cfg.episodes_per_shard)
                    * cfg.task_data.get(t, {}).get("episode_length", cfg.episode_length)
                    for t in tasks for n in cfg.task_sizes.get(t, cfg.sizes)})
    what = (f"{len(cfg.variants)} variants ({_listed(cfg.variants)})" if cfg.variants
            else f"methods {_listed(method_table.label(m) for m in cfg.methods)}")
    if cfg.steps is not None:
        steps = f"{short(cfg.steps)} steps"
        # The interval schedule from eval_from, and the extra steps of eval_at (step 1's
        # evaluation, at eval_from 1, is not listed: no figure reads it).
        start, at = cfg.train_overrides.get("eval_from", 1), cfg.train_overrides.get("eval_at", ())
        evals = [s for s in cfg.evaluated_steps(cfg.steps) if s != 1 or 1 in at]
        ev = f"evaluated at {_listed(short(s) for s in evals)}" if len(evals) <= 6 else \
            (f"evaluated at {_listed(short(s) for s in at)} and" if at else "evaluated") + \
            f" every {short(cfg.eval_interval)}" + (f" from {short(start)}" if start > cfg.eval_interval else "")
    else:
        per = {t: Task.parse(t).train_steps for t in tasks}
        steps = "each task's paper steps (" + ", ".join(f"{t} {short(v)}" for t, v in per.items()) + ")"
        ev = f"evaluated every {short(cfg.eval_interval)}"
    net = "[1024]x4 (the paper's)" if cfg.hidden is None else f"[{cfg.hidden[0]}]x{len(cfg.hidden)}" \
        if len(set(cfg.hidden)) == 1 else str(list(cfg.hidden))
    count = f"; {len(runs)} runs" if runs is not None else ""
    size_text = _listed(dict.fromkeys(tables.size_label(s) for s in sizes))
    return (f"- **`{cfg.preset}`**: {_listed(tasks)} at {size_text} transitions; "
            f"{what}; {net} networks, batch {cfg.batch}, {steps}, {ev} with {cfg.eval_episodes} episodes per "
            f"goal; {seeds_text(cfg)}{count}. A run's point is {points_label(cfg)}; a table at one step reads "
            f"step {short(cfg.early_step)}.")


def scope(notebook: str, cfg: DataScalingConfig, runs=None) -> str:
    """The notebook's presets in Markdown, every number from their parameters: this run's
    preset (:func:`preset_scope`, with ``runs`` for the count), then the ``paper`` preset's (the
    notebook's defaults under ``papermill_params/<notebook>/paper.yaml``) when this is not it."""
    lines = [preset_scope(cfg, runs)]
    if cfg.preset != "paper":
        paper = build(type(cfg), {**notebook_defaults(notebook), **load_preset(notebook, "paper")})
        lines.append(preset_scope(paper))
    return "\n".join(lines)


def hyp_table(common: pd.DataFrame, per: pd.DataFrame) -> tuple[str, str]:
    """Table ``hyp`` as ``(markdown, latex)`` from :func:`hr.sweep.hyperparameter_table`'s frames,
    without the rows that apply to no run: a setting that is unset (``-``) for every method, and
    a network family's own settings (``agent.transformer_dims``) when no run uses that family."""
    nets = set(common.loc["agent.network"]) if "agent.network" in common.index else set()
    if "agent.network" in per.index:
        nets |= set(per.loc["agent.network"])
    drop = {"agent.transformer_dims"} if "transformer" not in nets else set()
    rows = [(k, str(v)) for k, v in common["value"].items() if k not in drop and str(v) not in ("None", "nan")]
    per = per[[k not in drop and not (per.loc[k].astype(str) == "-").all() for k in per.index]]
    head = ["setting", *per.columns] if len(per.columns) else ["setting", "value"]
    md = ["*Table hyp: the settings of every run, read from the resolved configs (one value: all runs).*", "",
          "| setting | value |", "| --- | --- |"] + [f"| {k} | {v} |" for k, v in rows]
    if len(per):
        md += ["", "| " + " | ".join(head) + " |", "| " + " | ".join(["---"] * len(head)) + " |"]
        md += ["| " + " | ".join([k, *(str(x) for x in r)]) + " |" for k, r in per.iterrows()]
    esc = tables.tex_escape
    tex = [r"\begin{table}[t]", r"\centering", r"\caption{Hyperparameters of every run, read from the resolved "
           r"configs.}", r"\label{table:hyp}", r"\begin{tabular}{ll}", r"\toprule", r"setting & value \\", r"\midrule"]
    tex += [f"{esc(k)} & {esc(v)} \\\\" for k, v in rows] + [r"\bottomrule", r"\end{tabular}"]
    if len(per):
        tex += [r"\\[1ex]", r"\begin{tabular}{l" + "l" * len(per.columns) + "}", r"\toprule",
                " & ".join(esc(h) for h in head) + r" \\", r"\midrule"]
        tex += [" & ".join(esc(x) for x in [k, *(str(v) for v in r)]) + r" \\" for k, r in per.iterrows()]
        tex += [r"\bottomrule", r"\end{tabular}"]
    tex.append(r"\end{table}")
    return "\n".join(md) + "\n", "\n".join(tex) + "\n"


def variant_order(cfg: DataScalingConfig, runs) -> list[str]:
    """The variant labels of ``cfg`` that name runs of ``runs``, in the config's order."""
    have = {r.variant for r in runs}
    return [v for v in cfg.variants if v in have]





# --------------------------------------------------------------------------------------------
# The reading: the paper's comparisons judged from this run's numbers (hr.readings).
# --------------------------------------------------------------------------------------------

# The paper's claims at a given dataset size, as "a is above b": value horizon reduction beats its
# flat counterpart (n-step SAC+BC vs SAC+BC), and SHARSA beats the standard methods.
PAPER_COMPARISONS = (("nsacbc", "sacbc"), ("sharsa", "sacbc"), ("sharsa", "fbc"), ("sharsa", "nsacbc"))


# The paper's title claim, per method family and task kind: flat (standard) methods stop improving
# with data on the long-horizon tasks (the main grid) but improve on the easy ones (figure
# flat_easy); horizon reduction keeps improving.
RISES, STOPS = "rises", "stops"
PREDICTION = {RISES: "predicted to improve", STOPS: "predicted to stop improving"}
PAPER_RULE = ("'predicted to improve' agrees when the slope rises and contradicts when it is flat or falls; "
              "'predicted to stop improving' agrees when it is flat or falls and contradicts when it rises "
              "with improvement shown up to the largest size (a rise that is not shown past a smaller size "
              "cannot tell); otherwise cannot tell. A run stopped mid-climb reads below where it levels off, so "
              "a verdict that rests on a rise needs every run below the largest size to meet the levelling "
              "criterion, and one that rests on a flat or falling slope every run above the smallest; "
              "otherwise cannot tell")


def paper_predicts(method: str, easy: bool) -> str:
    """What the paper's title claim predicts for ``method`` on a task: :data:`RISES` for a
    horizon-reduction method anywhere and a flat one on an easy task (figure flat_easy),
    :data:`STOPS` for a flat method on a main-grid (long-horizon) task."""
    return RISES if easy or method_table.is_reduced(method) else STOPS


def against_paper(method: str, sc: stats.Scaling, easy: bool) -> tuple[str, str]:
    """``(prediction, 'agrees' | 'contradicts' | 'cannot tell')``: this run's slope verdict
    (:func:`hr.stats.scaling`) beside :func:`paper_predicts`, by :data:`PAPER_RULE`."""
    p = paper_predicts(method, easy)
    if p == RISES:
        v = {"rises": "agrees", "flat": "contradicts", "falls": "contradicts"}.get(sc.verdict, "cannot tell")
    elif sc.verdict in ("flat", "falls"):
        v = "agrees"
    elif sc.verdict == "rises" and sc.plateau is not None and sc.plateau == sc.sizes[-1]:
        v = "contradicts"
    else:
        v = "cannot tell"
    return p, v


def levelling_caveat(verdict: str, sc: stats.Scaling, unlevelled) -> str:
    """Why runs that do not meet the levelling criterion, at the sizes ``unlevelled``, leave
    ``verdict`` (:func:`against_paper`'s 'agrees' or 'contradicts') unshown; '' when they do
    not (:data:`PAPER_RULE`'s last sentence). A run stopped mid-climb reads below where it
    levels off: at a size below the largest it can make a rise that is not there, at one above
    the smallest it can hide one."""
    if verdict not in ("agrees", "contradicts"):
        return ""
    rise, sizes = sc.verdict == "rises", sorted(sc.sizes)
    bad = sorted(s for s in set(unlevelled) if (s < sizes[-1] if rise else s > sizes[0]))
    if not bad:
        return ""
    return (f"it {'is ' * (sc.verdict == 'flat')}{sc.verdict}, but not every run at "
            f"{_listed(tables.size_label(s) for s in bad)} meets the levelling criterion: "
            + ("a smaller size stopped mid-climb can make a rise" if rise else
               "a larger size stopped mid-climb can hide a rise"))


def _why(verdict: str, sc: stats.Scaling) -> str:
    if verdict == "cannot tell" and sc.verdict == "rises" and sc.plateau is not None:
        return f"cannot tell (it rises, but is not shown to improve past {tables.size_label(sc.plateau)})"
    return verdict if sc.verdict == "cannot tell" else f"{verdict} (it {'is ' * (sc.verdict == 'flat')}{sc.verdict})"


def reading(cfg: DataScalingConfig, points: pd.DataFrame, levelling: pd.DataFrame | None = None) -> str:
    """The notebook's reading (Markdown), computed from ``points`` (one row per run: task,
    method, size, seed, success): per task (the grid's, then the easy ones) and dataset size,
    the leader and each of :data:`PAPER_COMPARISONS` whose two methods ran (holds / reversed /
    tie / cannot tell, by the claim rule of :mod:`hr.stats`), SHARSA's mean as a multiple of
    SAC+BC's and in points above flow BC's; then, per method, whether it is shown to improve
    from the smallest to the largest dataset, its slope over log10 dataset size and where it
    plateaus (:func:`hr.stats.scaling`), and that beside the paper's claim (:func:`against_paper`);
    and, given the :func:`levelling_table` of the runs, how many of them levelled off."""
    label = method_table.label
    order = list(dict.fromkeys([*cfg.methods, *cfg.easy_methods]))
    lines = []
    for task in dict.fromkeys([*cfg.tasks, *cfg.easy_tasks]):
        sub = points[points.task == task]
        if sub.empty:
            lines.append(f"- **{task}**: no finished runs.")
            continue
        sizes = sorted(set(int(s) for s in sub["size"]))
        at = {s: readings.by(sub[sub["size"] == s], "method", order=order) for s in sizes}
        for size in sizes:
            g = at[size]
            lines.append(f"- **{task}, {tables.size_label(size)} transitions**: "
                         + ", ".join(readings.describe(label(m), v) for m, v in g.items())
                         + f"; {readings.best({label(m): v for m, v in g.items()})}.")
            for a, b in PAPER_COMPARISONS:
                if a in g and b in g:
                    lines.append(f"  - paper: {label(a)} above {label(b)}: "
                                 f"{readings.compare(g[a], g[b]).says(label(a), label(b))}.")
            if "sharsa" in g and ("sacbc" in g or "fbc" in g):
                sh = 100 * g["sharsa"].mean()
                parts = []
                if "sacbc" in g:
                    sa = 100 * g["sacbc"].mean()
                    parts.append(f"{sh / sa:.1f}x SAC+BC's" if sa > 0 else "SAC+BC's is 0")
                if "fbc" in g:
                    parts.append(f"{sh - 100 * g['fbc'].mean():+.1f} points over flow BC's")
                lines.append("  - SHARSA's mean success is " + " and ".join(parts) + " (means only, not a claim).")
        if len(sizes) > 1:
            small, big = sizes[0], sizes[-1]
            more = {m: readings.compare(at[big][m], at[small][m]) for m in at[big] if m in at[small]}
            helped = [label(m) for m, c in more.items() if c.verdict == "holds"]
            lines.append(f"- **{task}, from {tables.size_label(small)} to {tables.size_label(big)}** "
                         "(above = improves with data): "
                         + "; ".join(f"{label(m)} {c}" for m, c in more.items())
                         + f". Shown to improve with more data: {', '.join(helped) or 'none'} "
                         f"(of {stats.count(len(more), 'method')}).")
            slopes = {m: stats.scaling(sub[sub.method == m]) for m in order if (sub.method == m).any()}
            lines.append(f"  - **slope over log10 dataset size** ({len(sizes)} sizes, "
                         f"{tables.size_label(small)} to {tables.size_label(big)}), and where it plateaus:")
            lines += [f"    - {sc.says(label(m), tables.size_label)}." for m, sc in slopes.items()]
            easy = task in cfg.easy_tasks
            judged = {m: against_paper(m, sc, easy) for m, sc in slopes.items()}
            caveat = {}
            if levelling is not None and not levelling.empty:
                short = levelling[(levelling.task == task) & ~levelling.levelled.astype(bool)]
                for m, (p, v) in judged.items():
                    caveat[m] = levelling_caveat(v, slopes[m], short.loc[short.method == m, "size"].astype(int))
                    if caveat[m]:
                        judged[m] = (p, "cannot tell")
            tally = {v: sum(j[1] == v for j in judged.values()) for v in ("agrees", "contradicts", "cannot tell")}
            lines.append(f"  - **beside the paper**: {task} is "
                         + ("an easy task here (figure flat_easy), on which the paper predicts that flat methods "
                            "improve with data" if easy else
                            "a main-grid task here (the paper's long-horizon role), on which the paper predicts "
                            "that flat methods stop improving with data")
                         + " and horizon reduction keeps improving. This run: "
                         + "; ".join(f"{label(m)} ({PREDICTION[p]}) "
                                     + (f"cannot tell ({caveat[m]})" if caveat.get(m) else _why(v, slopes[m]))
                                     for m, (p, v) in judged.items())
                         + f" ({tally['agrees']} agree, {tally['contradicts']} contradict, "
                         f"{tally['cannot tell']} cannot tell, of {stats.count(len(judged), 'method')}).")
            if cfg.steps is not None:
                seen = cfg.steps * cfg.batch
                lines.append(f"  - every size trains the same {cfg.steps:,} steps of batch {cfg.batch} "
                             f"({seen / 1e6:.1f}M sampled transitions): "
                             + ", ".join(f"{seen / s:.1f} passes over {tables.size_label(s)}" for s in sizes)
                             + "; a comparison across sizes is at this fixed update budget.")
    if levelling is not None:
        lines.append(levelling_summary(levelling))
    steps = sorted(set(int(s) for s in points["last_step"])) if "last_step" in points else []
    lines.append(footnote(cfg, f"last evaluation at step {', '.join(f'{s:,}' for s in steps)}" if steps else ""))
    lines.append(f"({stats.SLOPE_RULE}; beside the paper: {PAPER_RULE}.)")
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# The levelling table: each run's learning curve judged by hr.stats.levelling.
# --------------------------------------------------------------------------------------------

# meet the criterion (not stopped mid-climb)
LEVELLED = stats.LEVELLED


def extension_evals(cfg: DataScalingConfig, runs: list[Run], root, archive=None) -> pd.DataFrame | None:
    """The evaluations (:func:`hr.sweep.load_evals`) of the finished :func:`extension_twins` of
    ``runs``, with a column ``extends``: the id of the run each twin extends. None when no twin
    has finished (or ``extension_steps`` is None)."""
    done = {i: t for i, t in extension_twins(cfg, runs).items()
            if sweep.run_status(root, t, archive) == "finished"}
    if not done:
        return None
    ev = sweep.load_evals(list(done.values()), root, archive=archive)
    return ev.assign(extends=ev["run"].map({t.id: i for i, t in done.items()}))


EXTENSION_COLUMNS = ["extension_run", "extension_check", "extension_before", "extension_after", "extension_gain",
                     "extension_allowed", "extension_welch_p"]


def _curve(g: pd.DataFrame) -> list[tuple[int, float]]:
    return list(zip(g["step"].astype(int), g["success"].astype(float)))


def levelling_table(evals: pd.DataFrame, eval_episodes: int, extensions: pd.DataFrame | None = None,
                    last_k: int = 3) -> pd.DataFrame:
    """One row per run of ``evals`` (:func:`hr.sweep.load_evals`), in its order: task, method,
    variant (when any run has a non-empty one), size, seed, run, the episodes of one evaluation
    (``eval_episodes`` times the run's goals, its ``eval/taskN_success`` columns), the steps and
    success of its last third's evaluations (space-separated), the verdict of
    :func:`hr.stats.levelling`, whether it meets the criterion (:data:`LEVELLED`) and the numbers
    it was judged from (NaN where the verdict needed none).

    With ``extensions`` (:func:`extension_evals`), the columns :data:`EXTENSION_COLUMNS` too: a
    run with a finished twin gets its :func:`hr.stats.extension_check` (the mean of the last
    ``last_k`` evaluations at the run's last step against the twin's after it), which decides
    whether it meets the criterion with its cell (:func:`extension_cells`): the runs of a cell
    whose seeds show the point within ±5 points of the extension's or falling
    (:data:`CELL_MEETS`) meet it, those of a cell that rose do not, and otherwise a run's own
    check can only fail it ('rose'); with ``k = max(last_k, 3)`` evaluations a side."""
    numbers = ["last_third_mean", "spread", "allowed_spread", "middle_third_mean", "climb", "allowed_climb",
               "last_third_trend"]
    with_variant = "variant" in evals and evals["variant"].fillna("").astype(str).ne("").any()
    keys = ["task", "method", *(["variant"] if with_variant else []), "size", "seed", "run"]
    twins = dict(tuple(extensions.groupby("extends", sort=False))) if extensions is not None else {}
    rows = []
    for run, g in evals.groupby("run", sort=False):
        goals = sum(g[c].notna().any() for c in goal_columns(g.columns))
        episodes = int(eval_episodes) * max(goals, 1)
        curve = _curve(g)
        lv = stats.levelling(curve, episodes)
        at = dict(curve)
        last = lv.get("last_third_steps", [])
        row = {**{k: g[k].iloc[0] for k in keys}, "episodes": episodes,
               "last_third_steps": " ".join(str(int(t)) for t in last),
               "last_third_success": " ".join(f"{at[t]:.4f}" for t in last),
               "verdict": lv["verdict"], "levelled": lv["verdict"] in LEVELLED,
               **{k: float(lv.get(k, float("nan"))) for k in numbers}}
        if extensions is not None:
            row.update({c: float("nan") for c in EXTENSION_COLUMNS}, extension_run="", extension_check="")
        if run in twins:
            twin = twins[run]
            chk = stats.extension_check(_curve(twin), max(at), episodes, k=max(last_k, 3))
            row.update(extension_run=twin["run"].iloc[0], extension_check=chk["verdict"],
                       extension_before=float(chk.get("before_mean", float("nan"))),
                       extension_after=float(chk.get("after_mean", float("nan"))),
                       extension_gain=float(chk.get("gain", float("nan"))),
                       extension_allowed=float(chk.get("allowed", float("nan"))),
                       extension_welch_p=float(chk.get("welch_p", float("nan"))))
            if chk["verdict"] == "rose":  # stopped mid-climb, whatever the curve's verdict
                row["levelled"] = False
        rows.append(row)
    table = pd.DataFrame(rows, columns=[*keys, "episodes", "last_third_steps", "last_third_success", "verdict",
                                        "levelled", *numbers,
                                        *(EXTENSION_COLUMNS if extensions is not None else [])])
    # A run's own check cannot show that it stopped rising (three evaluations against three): a
    # cell whose seeds together show the point within ±5 points of where training on takes it
    # (or falling) meets the criterion; one whose seeds show a rise does not.
    for c in extension_cells(table).itertuples():
        if c.shows in CELL_MEETS or c.shows == "rose":
            at = table["extension_gain"].notna()
            for k in ("task", "method", "size", *(["variant"] if with_variant else [])):
                at &= table[k] == getattr(c, k)
            table.loc[at, "levelled"] = c.shows in CELL_MEETS
    return table


def levelling_markdown(table: pd.DataFrame) -> str:
    """:func:`levelling_table` as Markdown (success and its errors in percent), with the
    criterion (:data:`hr.stats.LEVELLING`) under it, and the extension check
    (:data:`hr.stats.EXTENSION`) when the table has one."""
    label = method_table.label
    variant = "variant" in table.columns
    extended = "extension_check" in table.columns

    def pct(x):
        return "" if pd.isna(x) else f"{100 * x:.1f}"

    head = ["task", "method", *(["variant"] if variant else []), "size", "seed", "episodes",
            "last third (step: success %)", "verdict", "last-third mean (%)", "spread / allowed (points)",
            "climb over the middle third / allowed (points)", "last-third trend (points; spread runs)",
            *(["extension check: mean of the last evaluations at the budget -> after (%)",
               "meets the criterion"] if extended else [])]
    md = ["*Table levelling: each run's learning curve judged by hr.stats.levelling"
          + (", and by hr.stats.extension_check where the run was trained on" if extended else "")
          + f"; {int(table['levelled'].sum())} of {len(table)} runs meet the criterion.*", "",
          "| " + " | ".join(head) + " |", "| " + " | ".join(["---"] * len(head)) + " |"]
    for _, r in table.iterrows():
        last = ", ".join(f"{int(t):,}: {100 * float(v):.1f}" for t, v in
                         zip(str(r["last_third_steps"]).split(), str(r["last_third_success"]).split()))
        cells = [r["task"], label(r["method"]), *([r["variant"] or ""] if variant else []),
                 tables.size_label(r["size"]), str(int(r["seed"])), str(int(r["episodes"])), last, r["verdict"],
                 pct(r["last_third_mean"]),
                 "" if pd.isna(r["spread"]) else f"{pct(r['spread'])} / {pct(r['allowed_spread'])}",
                 "" if pd.isna(r["climb"]) else f"{pct(r['climb'])} / {pct(r['allowed_climb'])}",
                 "" if pd.isna(r["last_third_trend"]) else f"{100 * r['last_third_trend']:+.1f}"]
        if extended:
            chk = r["extension_check"] if isinstance(r["extension_check"], str) else ""
            nums = ("" if pd.isna(r["extension_gain"]) else
                    f": {pct(r['extension_before'])} -> {pct(r['extension_after'])} (binomial error "
                    f"±{pct(r['extension_allowed'])}, Welch p " + ("-" if pd.isna(r["extension_welch_p"]) else
                                                                   f"{r['extension_welch_p']:.3f}") + ")")
            cells += [chk + nums, "yes" if r["levelled"] else "no"]
        md.append("| " + " | ".join(str(c) for c in cells) + " |")
    return "\n".join(md + ["", stats.LEVELLING, "", *([stats.EXTENSION, ""] if extended else [])])


WITHIN = f"within ±{100 * stats.TIE_MARGIN:.0f} points"
CELL_MEETS = (WITHIN, "fell")  # cells whose runs meet the criterion


def extension_cells(table: pd.DataFrame) -> pd.DataFrame:
    """Per task, method (and variant) and size of :func:`levelling_table` with extension checks:
    the seeds checked, their mean gain (the mean of the last evaluations after the extension
    minus at the budget, paired within each run) and its 95% interval over seeds
    (:func:`hr.stats.interval`), and what it shows: 'rose' / 'fell' when the interval excludes 0
    with at least :data:`hr.stats.MIN_SEEDS` seeds (the budget stops the cell's runs mid-climb,
    or past a peak), 'within ±5 points' when it lies inside :data:`hr.stats.TIE_MARGIN`, else
    'cannot tell' (at fewer seeds always). One run's check cannot see a rise smaller than its
    evaluations' error; the cell's seeds together can."""
    cols = ["task", "method", *(["variant"] if "variant" in table.columns else []), "size"]
    out = ["seeds", "mean_gain", "low", "high", "shows"]
    if "extension_gain" not in table.columns:
        return pd.DataFrame(columns=[*cols, *out])
    if table["extension_gain"].notna().any() and table[table["extension_gain"].notna()].duplicated(
            [*cols, "seed"]).any():
        raise ValueError("extension_cells: a cell holds two extended runs of one seed")
    rows = []
    for key, g in table[table["extension_gain"].notna()].groupby(cols, sort=False):
        judged, iv, _ = stats.one_sample(g["extension_gain"], stats.TIE_MARGIN, bounds=(-1.0, 1.0))
        shows = {"above": "rose", "below": "fell", "within": WITHIN}.get(judged, "cannot tell")
        rows.append({**dict(zip(cols, key)), "seeds": iv.n, "mean_gain": iv.mean, "low": iv.low, "high": iv.high,
                     "shows": shows})
    return pd.DataFrame(rows, columns=[*cols, *out])


def levelling_summary(table: pd.DataFrame) -> str:
    """The reading's line on :func:`levelling_table`: how many runs meet the criterion, by
    verdict and per task and method."""
    if table.empty:
        return "- **levelling** (hr.stats.levelling): no runs."
    counts = table["verdict"].value_counts()
    ok = [f"{counts[v]} {v}" for v in LEVELLED if v in counts]
    rest = [f"{n} {v}" for v, n in counts.items() if v not in LEVELLED]
    per = "; ".join(f"{task} {method_table.label(m)} {int(g['levelled'].sum())}/{len(g)}"
                    for (task, m), g in table.groupby(["task", "method"], sort=False))
    checked = table[table["extension_check"].fillna("").astype(str).ne("")] if "extension_check" in table else []
    ext = ""
    if len(checked):
        by_curve = checked["verdict"].isin(LEVELLED)
        verdicts = checked["extension_check"].value_counts()
        ext = (f"; {stats.count(len(checked), 'run')} trained on past the budget to test it directly "
               f"(hr.stats.extension_check): " + ", ".join(f"{n} {v}" for v, n in verdicts.items())
               + f"; with their cells' checks {int((checked['levelled'] & ~by_curve).sum())} whose curve's verdict "
               f"did not meet the criterion meet it and {int((~checked['levelled'] & by_curve).sum())} whose "
               "verdict did do not")
        cells = extension_cells(table)
        ext += ("; per cell, the mean gain from training on (paired over seeds, 95% interval): "
                + "; ".join(f"{c.task} {method_table.label(c.method)} {tables.size_label(c.size)} "
                            f"{_points(c.mean_gain)} points "
                            + (f"[{_points(c.low)}, {_points(c.high)}]" if pd.notna(c.low) else "[n/a]")
                            + f" over {stats.count(int(c.seeds), 'seed')}: {c.shows}"
                            for c in cells.itertuples()))
    if ext:  # the curves' verdicts are not the whole count: say them as such
        verdicts = f" (by their curves' verdicts: {', '.join(ok + rest)})"
    else:
        verdicts = (f" ({', '.join(ok)})" if ok else "") + (f"; the others: {', '.join(rest)}" if rest else "")
    return (f"- **levelling** (hr.stats.levelling, table `levelling`): {int(table['levelled'].sum())} of "
            f"{len(table)} runs meet the criterion" + verdicts + ext + f". Per task and method: {per}.")


def _points(x: float) -> str:
    """A success difference in signed points, one decimal, no '-0.0'."""
    return f"{round(100 * x, 1) + 0.0:+.1f}"


# --------------------------------------------------------------------------------------------
# Figures. Inputs are the frames of hr.sweep.load_evals and hr.tables.last_k_average; every
# method in its style of hr.plotting.METHOD_STYLES.
# --------------------------------------------------------------------------------------------


def _tasks(df, tasks):
    return [t for t in (tasks or list(dict.fromkeys(df["task"]))) if t in set(df["task"])]


def scaling(points: pd.DataFrame, methods=None, tasks=None, value: str = "success",
            ylabel: str = "success (%)"):
    """Success against dataset size (log scale), one panel per task, one line per method (mean
    over seeds, a 95% interval from 3 seeds). ``points``: one row per run (task, method, size,
    seed, value), e.g. from :func:`hr.tables.last_k_average`."""
    df, order, styles = plotting.labelled_methods(points, methods)
    if df.empty:
        raise ValueError("scaling: no points for the requested methods")
    df[value] = 100 * df[value]
    tasks = _tasks(df, tasks)
    fig, axes = plotting.panel_grid(len(tasks))
    n = []
    for ax, task in zip(axes, tasks):
        sub = df[df["task"] == task]
        n.append(plotting.lines(ax, sub, "size", value, "label", order, styles))
        plotting.log_count_axis(ax, sub["size"], "dataset size (transitions)")
        plotting.percent_axis(ax, ylabel if ax.get_subplotspec().is_first_col() else "")
        ax.set_title(task)
    return plotting.finish(fig, styles, note=plotting.spread_note(n))


def training_curves(evals: pd.DataFrame, methods=None, tasks=None, value: str = "success"):
    """Success against gradient steps: one panel per task and dataset size (wrapping at four a
    row), one line per method. ``evals``: :func:`hr.sweep.load_evals`."""
    df, order, styles = plotting.labelled_methods(evals, methods)
    if df.empty:
        raise ValueError("training_curves: no evaluations for the requested methods")
    df[value] = 100 * df[value]
    cells = [(task, size) for task in _tasks(df, tasks) for size in sorted(set(int(s) for s in df["size"]))
             if ((df["task"] == task) & (df["size"] == size)).any()]
    fig, axes = plotting.panel_grid(len(cells))
    n = []
    for ax, (task, size) in zip(axes, cells):
        sub = df[(df["task"] == task) & (df["size"] == size)]
        n.append(plotting.lines(ax, sub, "step", value, "label", order, styles))
        plotting.steps_axis(ax)
        plotting.percent_axis(ax, "success (%)" if ax.get_subplotspec().is_first_col() else "")
        ax.set_title(f"{task}, {tables.size_label(size)}")
    return plotting.finish(fig, styles, note=plotting.spread_note(n))


def teaser(points: pd.DataFrame, methods=None, value: str = "success"):
    """The aggregate: success averaged over the tasks against dataset size, standard methods
    dashed and horizon reduction solid (mean over seeds of the task average)."""
    df, order, styles = plotting.labelled_methods(points, methods)
    if df.empty:
        raise ValueError("teaser: no points for the requested methods")
    n_tasks = df["task"].nunique()
    agg = df.groupby(["method", "label", "size", "seed"], as_index=False)[value].mean()
    agg[value] = 100 * agg[value]
    fig, (ax,) = plotting.panel_grid(1)
    n = plotting.lines(ax, agg, "size", value, "label", order, styles)
    plotting.log_count_axis(ax, agg["size"], "dataset size (transitions)")
    plotting.percent_axis(ax, f"success (%), mean over {n_tasks} tasks" if n_tasks > 1 else "success (%)")
    if n_tasks == 1:
        ax.set_title(str(df["task"].iloc[0]))
    return plotting.finish(fig, styles, ncol=2, note="standard offline RL dashed, horizon reduction solid; "
                           + plotting.spread_note(n))
