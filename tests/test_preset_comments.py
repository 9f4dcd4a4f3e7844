"""A ``cpu`` preset's comment says what the preset does: the settings it states (seeds, steps,
batch, episodes per goal, which evaluations a point reads) are the preset's values, and the cost
it states is within a quarter of what the committed runs cost (``hr.costs``)."""

import re

import pytest
import yaml

from hr import costs, parameters, workbook

ROOT = workbook.ROOT
PRESETS = sorted((ROOT / "papermill_params").glob("*/cpu.yaml"))


def _comment(path) -> str:
    lines = [line[1:].strip() for line in path.read_text().splitlines() if line.startswith("#")]
    return " ".join(lines)


def _first(pattern: str, text: str):
    m = re.search(pattern, text)
    return next((g for g in m.groups() if g is not None), None) if m else None


def stated_mismatches(comment: str, preset: dict, cost_hours: float | None) -> list[str]:
    """What the comment states that the preset (or its measured cost) contradicts: the first
    mention of each setting is the preset's own (later mentions may describe variants)."""
    out = []
    checks = [(r"(?<![\w.])(\d+) seeds\b", "seeds", int),
              (r"(?<![\w.])(\d+)K steps\b|\bsteps \((\d+)K\)", "steps", lambda s: int(s) * 1000),
              (r"\bbatch \(?(\d+)\)?", "batch_size", int),
              (r"(?<![\w.])(\d+) episodes per goal\b", "eval_episodes", int)]
    for pattern, key, parse in checks:
        value = _first(pattern, comment)
        if value is not None and key in preset and parse(value) != preset[key]:
            out.append(f"says {key} {parse(value)}, the preset has {preset[key]}")
    last_k = preset.get("last_k")
    if last_k == 1 and re.search(r"mean of (all|the last) three|average[sd]? (of )?the three", comment):
        out.append("says a point averages three evaluations, the preset reads the last (last_k 1)")
    hours = [float(h) for h in re.findall(r"~?(\d+(?:\.\d+)?) core-hours", comment)]
    if cost_hours is not None and hours and not any(abs(h - cost_hours) <= 0.25 * cost_hours for h in hours):
        out.append(f"says {hours} core-hours, the committed runs cost {cost_hours:.1f}")
    return out


def test_the_check_finds_what_a_stale_comment_states():
    preset = {"seeds": 3, "steps": 30000, "batch_size": 256, "eval_episodes": 15, "last_k": 1}
    stale = ("[256] * 4, batch 256, 30K steps, 2 seeds, 15 episodes per goal; the scaling figures "
             "read the mean of all three. About 5-6 core-hours in all.")
    assert stated_mismatches(stale, preset, 9.2) == [
        "says seeds 2, the preset has 3",
        "says a point averages three evaluations, the preset reads the last (last_k 1)",
        "says [6.0] core-hours, the committed runs cost 9.2"]
    assert stated_mismatches("batch 256, 30K steps, 3 seeds; ~9 core-hours", preset, 9.2) == []


@pytest.mark.parametrize("path", PRESETS, ids=lambda p: p.parent.name)
def test_cpu_preset_comment_states_what_the_preset_does(path):
    nb = path.parent.name
    by_nb = {c.notebook: c for c in costs.study_costs()}
    cost = by_nb[nb].core_hours if nb in by_nb and nb != "toy_horizon" else None
    preset = (parameters.preset_values(nb) if nb in parameters.CONFIGS
              else yaml.safe_load(path.read_text()))
    assert stated_mismatches(_comment(path), preset, cost) == []
