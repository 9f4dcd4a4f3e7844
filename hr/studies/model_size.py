"""The model-size ablation (``notebooks/model_size.ipynb``; figure ``sacbc_size``, rows 1-2 of
``flat_abl``): its ladder of networks, parameter counts read from the models themselves and its
figures. Its runs are variants of the data-scaling grid
(:func:`hr.studies.data_scaling.study_runs`).

Paper, section 4 and appendix C ("Larger networks", "Transformers"): SAC+BC with wider and
deeper MLPs "up to 35x larger models with 591M parameters", residual MLPs (ResMLPs) of the same
widths, the largest trained with lr 1e-4 instead of 3e-4, and two Transformers on vector inputs
with ``(T_r, T_l, T_k, T_n, T_m) = (2048, 16, 128, 4, 128)`` (3M parameters) and
``(2048, 8, 256, 10, 1024)`` (41M; batch 256).

The paper does not list the intermediate rungs; :func:`paper_ladder` is ours: the default
``[1024] * 4``, twice and four times as wide, then twice as deep, ``[4096] * 8``. The paper's
sizes come out when an agent's parameters are counted **with its target networks** (the
parameters it holds, optimizer state aside): SAC+BC ``[1024] * 4`` holds 16.5M on puzzle-4x6,
``[4096] * 8`` holds 590.7M (the paper's 591M, 35.7x), the Transformers 3.5M and 41.2M
(:func:`param_counts` returns both this total and the trainable count without the targets).
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from typing import Any

import jax
import numpy as np
import pandas as pd

from hr import methods, plotting, readings
from hr.data import from_episodes
from hr.envs.ogbench_envs import make_env
from hr.methods import AGENTS, agent_config
from hr.networks import param_count
from hr.studies.data_scaling import (
    StudyConfig,
    episodes_text,
    footnote,
    points_label,
    points_what,
    scope,
    study_runs,
    variant_order,
)
from hr.tables import tex_escape
from hr.tasks import Task
from hr.train import make_sampler

__all__ = ["StudyConfig", "scope", "points_what", "episodes_text",
           "study_runs", "points_label", "variant_order", "PAPER_TRANSFORMERS", "LARGEST_LR", "ladder",
           "paper_ladder", "ladder_variants", "task_dims", "example_batch", "param_counts", "count_label",
           "family_of", "architecture", "count_frame", "count_tables", "FAMILIES", "families",
           "TRANSFORMER_NOTE", "note", "by_family", "reading", "sacbc_size", "flat_abl_size", "bars", "size_scaling"]

# Appendix C: (T_r, T_l, T_k, T_n, T_m); the larger one ran with batch 256.
PAPER_TRANSFORMERS = {"Transformer 3M": (2048, 16, 128, 4, 128),
                      "Transformer 41M": (2048, 8, 256, 10, 1024)}
LARGEST_LR = 1e-4  # appendix C: the largest (591M) model's learning rate (default 3e-4)
_LABEL = {"mlp": "MLP", "resmlp": "ResMLP"}


def rung_name(network: str, width: int, depth: int) -> str:
    """``'MLP [1024]x4'``: the variant label of one rung of the ladder."""
    return f"{_LABEL[network]} [{width}]x{depth}"


def ladder(mlp: Sequence[Sequence[int]] = (), resmlp: Sequence[Sequence[int]] = (),
           transformers: Mapping[str, Sequence[int]] | None = None,
           low_lr: Sequence[str] = (), lr: float = LARGEST_LR) -> dict[str, dict]:
    """``{name: agent overrides}`` for MLPs and ResMLPs of the given ``(width, depth)`` pairs and
    Transformers of the given dims; the rungs named in ``low_lr`` also get ``lr``."""
    out: dict[str, dict] = {}
    for network, rungs in (("mlp", mlp), ("resmlp", resmlp)):
        for width, depth in rungs:
            hidden = [int(width)] * int(depth)
            out[rung_name(network, width, depth)] = {"network": network, "actor_hidden": list(hidden),
                                                     "value_hidden": list(hidden)}
    for name, dims in (transformers or {}).items():
        out[name] = {"network": "transformer", "transformer_dims": [int(d) for d in dims]}
    for name in low_lr:
        if name not in out:
            raise KeyError(f"low_lr names '{name}', which is not a rung: {list(out)}")
        out[name]["lr"] = float(lr)
    return out


def paper_ladder() -> dict[str, dict]:
    """The paper-scale ladder: MLPs ``[1024]x4`` (the default), ``[2048]x4``, ``[4096]x4``,
    ``[4096]x8`` (591M, lr 1e-4); ResMLPs of the same three widths, ``[W]xD`` having ``D``
    residual blocks of two dense layers each (the reference code's convention): ``[1024]x4``
    (43M), ``[2048]x4`` (170M) and ``[4096]x3`` (507M, lr 1e-4; four blocks would be 675M,
    beyond the paper's largest model, 591M); and the two Transformers."""
    return ladder(mlp=[(1024, 4), (2048, 4), (4096, 4), (4096, 8)],
                  resmlp=[(1024, 4), (2048, 4), (4096, 3)],
                  transformers=PAPER_TRANSFORMERS,
                  low_lr=[rung_name("mlp", 4096, 8), rung_name("resmlp", 4096, 3)])


def ladder_variants(rungs: Mapping[str, Mapping[str, Any]], methods: Sequence[str] = ("sacbc",),
                    train: Mapping[str, Mapping[str, Any]] | None = None) -> dict[str, dict]:
    """The ladder as :class:`StudyConfig` ``variants``: ``{name: {"methods", "agent",
    "train"}}`` (``train`` maps a rung's name to its training overrides, e.g. the large
    Transformer's ``{"batch_size": 256}``)."""
    return {name: {"methods": list(methods), "agent": dict(over),
                   **({"train": dict(train[name])} if train and name in train else {})}
            for name, over in rungs.items()}


@functools.cache
def task_dims(task: str) -> tuple[int, int, int]:
    """``(observation, action, goal)`` dims of a task's ``oraclerep`` environment (``'puzzle-3x3'``
    or a dataset name), from OGBench's environment and its task goals."""
    env = make_env(Task.parse(task))
    try:
        obs, info = env.reset(options=dict(task_id=1))
        return int(len(obs)), int(env.action_space.shape[0]), int(len(info["goal"]))
    finally:
        env.close()


def example_batch(agent: str, config, dims: tuple[int, int, int], batch_size: int = 2):
    """A batch of the agent's own sampler (flat or hierarchical) from a small synthetic dataset
    with the given ``(observation, action, goal)`` dims: what ``Agent.create`` is shown."""
    obs_dim, act_dim, goal_dim = dims
    episodes, length = 2, 128
    rng = np.random.default_rng(0)
    terminals = np.zeros(episodes * length)
    terminals[length - 1::length] = 1
    data = from_episodes(rng.normal(size=(episodes * length, obs_dim)), terminals,
                         rng.uniform(-1, 1, size=(episodes * length, act_dim)),
                         goal_reps=rng.normal(size=(episodes * length, goal_dim)))
    return make_sampler(AGENTS[agent], config, batch_size)(jax.random.PRNGKey(0), data)


def param_counts(agent: str, task: str, overrides: Mapping[str, Any] | None = None,
                 dims: tuple[int, int, int] | None = None, concrete: bool = False) -> dict[str, int]:
    """Parameters of agent ``agent`` on ``task`` with config ``overrides``, counted from the model.

    The agent is created (:meth:`Agent.create`) on an example batch of the task's dims
    (``dims`` or :func:`task_dims`) and its parameter leaves summed. By default the creation is
    abstract (``jax.eval_shape``: shapes only, so a 591M model costs no memory); ``concrete``
    really initialises it. Returns ``{network: count}`` for the trained networks,
    ``{"target/<network>": count}`` for the target copies, ``trainable`` (the sum of the former)
    and ``total`` (trainable + targets: what the paper's sizes count).
    """
    cfg = agent_config(agent, task, **dict(overrides or {}))
    batch = example_batch(agent, cfg, dims or task_dims(task))

    def create(key):
        return AGENTS[agent].create(key, batch, cfg)

    key = jax.random.PRNGKey(0)
    model = create(key) if concrete else jax.eval_shape(create, key)
    counts = {name: param_count(p) for name, p in model.params.items()}
    targets = {f"target/{name}": param_count(p) for name, p in model.target_params.items()}
    trainable = sum(counts.values())
    return {**counts, **targets, "trainable": trainable, "total": trainable + sum(targets.values())}


def count_label(n: float) -> str:
    """``590_680_079 -> '591M'``, ``3_493_000 -> '3.5M'``, ``41_000 -> '41K'``."""
    for scale, suffix in ((1e9, "B"), (1e6, "M"), (1e3, "K")):
        if n >= scale:
            v = n / scale
            return f"{v:.1f}{suffix}" if v < 10 else f"{v:.0f}{suffix}"
    return str(int(n))


FAMILIES = {"mlp": "MLP", "resmlp": "ResMLP", "transformer": "Transformer"}


def family_of(agent: str, agent_config: Mapping[str, Any]) -> str:
    """``'MLP'``, ``'ResMLP'`` or ``'Transformer'`` for SAC+BC (and any flat method) runs;
    ``'horizon reduction'`` for the reference methods (n-SAC+BC, SHARSA, ...)."""
    if methods.is_reduced(agent):
        return "horizon reduction"
    return FAMILIES[agent_config.get("network", "mlp")]


def architecture(agent_config: Mapping[str, Any]) -> str:
    """The network in words: ``'[1024]x4'`` or ``'T=(2048, 16, 128, 4, 128)'``."""
    if agent_config.get("network", "mlp") == "transformer":
        return "T=(" + ", ".join(str(d) for d in agent_config["transformer_dims"]) + ")"
    hidden = list(agent_config["value_hidden"])
    if len(set(hidden)) == 1:
        return f"[{hidden[0]}]x{len(hidden)}"
    return str(hidden)


def count_frame(runs):
    """One row per ``(task, variant)`` of the runs: method, family, architecture, learning rate,
    and the parameter counts of :func:`param_counts` (``params`` = the total with targets)."""
    rows, seen = [], set()
    for r in runs:
        if (r.task, r.variant) in seen:
            continue
        seen.add((r.task, r.variant))
        counts = param_counts(r.agent, r.task, dict(r.agent_config))
        nets = {k: v for k, v in counts.items() if k not in ("trainable", "total")}
        rows.append({"task": r.task, "variant": r.variant, "method": r.agent,
                     "family": family_of(r.agent, r.agent_config),
                     "architecture": architecture(r.agent_config), "lr": r.agent_config["lr"],
                     "batch_size": r.train["batch_size"], "params": counts["total"],
                     "trainable": counts["trainable"],
                     "networks": ", ".join(f"{k} {count_label(v)}" for k, v in nets.items() if v > 1)})
    return pd.DataFrame(rows)


def count_tables(counts) -> tuple[str, str]:
    """The parameter counts as Markdown and LaTeX tables (exact numbers and rounded)."""
    cols = ["task", "variant", "method", "architecture", "lr", "batch_size", "params", "trainable"]
    head = ["task", "variant", "method", "network", "lr", "batch", "parameters (with targets)",
            "trainable"]

    def cells(row):
        return [str(row.task), str(row.variant), str(row.method), str(row.architecture), f"{row.lr:g}",
                str(row.batch_size), f"{row.params:,} ({count_label(row.params)})",
                f"{row.trainable:,} ({count_label(row.trainable)})"]

    body = [cells(row) for row in counts[cols].itertuples(index=False)]
    md = "\n".join(["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
                   + ["| " + " | ".join(c) + " |" for c in body]) + "\n"

    tex = ["\\begin{table}[h]", "\\centering", "\\small", "\\begin{tabular}{" + "l" * 4 + "r" * 4 + "}",
           "\\toprule", " & ".join(head) + " \\\\", "\\midrule"]
    tex += [" & ".join(tex_escape(c) for c in row) + " \\\\" for row in body]
    tex += ["\\bottomrule", "\\end{tabular}",
            "\\caption{SAC+BC networks of the model-size ablation and their parameter counts, "
            "read from the models (with the target critics).}", "\\label{table:model_size_params}",
            "\\end{table}"]
    return md, "\n".join(tex) + "\n"


def families(counts) -> list[str]:
    """The network families of ``count_frame(runs)``, in the order of :data:`FAMILIES`."""
    return [f for f in FAMILIES.values() if f in set(counts.family)]





# --------------------------------------------------------------------------------------------
# Figures
# --------------------------------------------------------------------------------------------


# What the numbers of a Transformer's label are (appendix C's (T_r, T_l, T_k, T_n, T_m)).
TRANSFORMER_NOTE = ("Transformer (T_r, T_l, T_k, T_n, T_m): the input is projected to T_r = T_l x T_k "
                    "units and split into T_l tokens of width T_k, then T_n blocks of 4-head attention "
                    "and an MLP of width T_m")


def note(counts, shown=None) -> str | None:
    """The figures' caption line for the networks in ``counts`` (those of ``shown`` when given,
    the variants a figure draws): what a Transformer's numbers are, when it draws one."""
    fam = counts if shown is None else counts[counts.variant.isin(list(shown))]
    return TRANSFORMER_NOTE if "Transformer" in set(fam["family"]) else None


def default_variant(cfg: StudyConfig, counts) -> str | None:
    """The label of the SAC+BC network that is the data-scaling default (an MLP of
    ``cfg.hidden``): its runs are those of every other notebook's SAC+BC, drawn in SAC+BC's
    style."""
    if cfg.hidden is None:
        return None
    arch = architecture({"network": "mlp", "value_hidden": list(cfg.hidden)})
    hit = counts[(counts.family == "MLP") & (counts.architecture == arch)]
    return str(hit.variant.iloc[0]) if len(hit) else None


def _default_kw(default: str | None) -> dict:
    if default is None:
        return {}
    return {"default_labels": [default], "default": f"SAC+BC default ({default})", "default_method": "SAC+BC"}


def by_family(counts, order) -> dict[str, list[str]]:
    """``{family: [variant labels in order]}`` of the SAC+BC networks (the references left out)."""
    return {f: [v for v in order if v in set(counts[counts.family == f].variant)] for f in families(counts)
            if f != "horizon reduction"}


def reading(cfg: StudyConfig, points: pd.DataFrame, counts: pd.DataFrame, families: Sequence[str], runs) -> str:
    """The notebook's reading (Markdown) from ``points`` (one row per run: task, variant, seed,
    success) and ``counts`` (:func:`count_frame`): per task, the SAC+BC networks from the
    smallest to the largest, within each family the largest against the smallest, and how many
    reach the best horizon-reduction reference (above it, or equal within the tie margin); each
    judged by the claim rule of :mod:`hr.stats`. The paper's claim: no size of
    SAC+BC closes the gap to horizon reduction."""
    pts = points.merge(counts[["task", "variant", "family", "params"]], on=["task", "variant"])
    lines = []
    for task in cfg.tasks:
        sub = pts[pts.task == task]
        if sub.empty:
            lines.append(f"- **{task}**: no finished runs.")
            continue
        nets = sub[sub.family != "horizon reduction"]
        params = nets.groupby("variant").params.first().sort_values()
        g = readings.by(nets, "variant", order=list(params.index))
        lines.append(f"- **{task}**: SAC+BC networks {readings.best(g)}; "
                     + ", ".join(readings.describe(f"{v} ({count_label(params[v])})", x) for v, x in g.items())
                     + ".")
        for fam in families:
            members = [v for v in g if nets[nets.variant == v].family.iloc[0] == fam]
            if len(members) > 1:
                small, big = members[0], members[-1]
                lines.append(f"  - {fam}: from {count_label(params[small])} to {count_label(params[big])} "
                             f"parameters ({params[big] / params[small]:.0f}x): "
                             + readings.compare(g[big], g[small]).says(big, small) + ".")
        ref = readings.by(sub[sub.family == "horizon reduction"], "variant")
        if ref:
            rv = max(ref, key=lambda v: ref[v].mean())
            verdicts = {v: readings.compare(g[v], ref[rv]).verdict for v in g}
            reach = [v for v, c in verdicts.items() if c in ("holds", "tie")]
            below = [v for v, c in verdicts.items() if c == "reversed"]
            rp = sub[sub.variant == rv].params.iloc[0]
            lines.append(f"  - Horizon reduction: {readings.describe(f'{rv} ({count_label(rp)})', ref[rv])}; "
                         f"SAC+BC networks shown to reach it (above it, or equal to within "
                         f"{100 * readings.TIE_MARGIN:.0f} points): {len(reach)} of {len(g)}"
                         + (f" ({', '.join(reach)})" if reach else "")
                         + f"; shown below it: {len(below)} of {len(g)}.")
    lines.append(footnote(cfg, f"{len(runs)} runs, {sorted(set(r.train['steps'] for r in runs))} steps"))
    return "\n".join(lines)


def sacbc_size(evals, counts, order, tasks=None, reference=(), default=None):
    """Figure ``sacbc_size``: training curves of SAC+BC with the MLP ladder (every network if
    there is no MLP), horizon reduction as the reference; ``default`` (:func:`default_variant`)
    in SAC+BC's style."""
    fams = by_family(counts, order)
    mlps = fams.get("MLP") or [v for labs in fams.values() for v in labs]
    return plotting.variant_curves(evals, {"SAC+BC, MLP": mlps}, tasks=tasks, reference=reference,
                                   note=note(counts, mlps), **_default_kw(default if default in mlps else None))


def flat_abl_size(evals, counts, order, tasks=None, reference=(), default=None):
    """Rows 1-2 of figure ``flat_abl``: MLPs and ResMLPs, then Transformers."""
    fams = by_family(counts, order)
    panels = {"MLP / ResMLP": fams.get("MLP", []) + fams.get("ResMLP", []),
              "Transformer": fams.get("Transformer", [])}
    return plotting.variant_curves(evals, {k: v for k, v in panels.items() if v}, tasks=tasks,
                                   reference=reference, note=note(counts), **_default_kw(default))


def bars(points, counts, order, tasks=None, reference=(), default=None):
    """Success per network, one panel per family, horizon reduction beside each."""
    return plotting.variant_bars(points, by_family(counts, order), reference=reference, tasks=tasks,
                                 note=note(counts), **_default_kw(default))


def size_scaling(points, counts, families=None, tasks=None, reference=(), value: str = "success"):
    """Success against parameter count (log x), one line per network family, one panel per task
    (figure ``sacbc_size`` as a scaling curve). ``points``: one row per run with ``task`` and
    ``variant``; ``counts``: ``task, variant, family, params`` (:func:`count_frame`);
    ``reference`` variants are horizontal lines in their method's style at their mean over
    seeds."""
    df = points.merge(counts[["task", "variant", "family", "params"]], on=["task", "variant"], how="inner")
    if df.empty:
        raise ValueError("size_scaling: no points for the counted variants")
    df[value] = 100 * df[value]
    fams = [f for f in (families or list(dict.fromkeys(counts["family"])))
            if f in set(df["family"]) and f != "horizon reduction"]
    tasks = [t for t in (tasks or list(dict.fromkeys(df["task"]))) if t in set(df["task"])]
    styles = plotting.styles_for(fams)
    ref_styles = plotting.styles_for(list(reference))
    fig, axes = plotting.panel_grid(len(tasks))
    n = []
    for ax, task in zip(axes, tasks):
        sub = df[(df["task"] == task) & df["family"].isin(fams)]
        n.append(plotting.lines(ax, sub, "params", value, "family", fams, styles))
        for ref in reference:
            r = 100 * points[(points["task"] == task) & (points["variant"] == ref)][value]
            if len(r):
                st = ref_styles[ref]
                mean, low, high = plotting.band(r)
                ax.axhline(mean, color=st.colour, ls=st.linestyle, zorder=1, lw=plotting.LINE_WIDTH)
                if len(r) >= plotting.MIN_SEEDS_FOR_SPREAD:
                    ax.axhspan(low, high, color=st.colour, alpha=0.1, lw=0)
        plotting.log_count_axis(ax, sub["params"], "parameters (with target networks)")
        plotting.percent_axis(ax, "success (%)" if ax.get_subplotspec().is_first_col()
                              else "")
        ax.set_title(task)
    legend = {**styles, **ref_styles}
    return plotting.finish(fig, legend, note="; ".join(x for x in (plotting.spread_note(n), note(counts)) if x))
