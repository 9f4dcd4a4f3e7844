"""The notebooks' parameters cells, written from where each default is stated once.

A study's parameters are the fields of its config class, each with its default and a docstring
(``hr.studies.data_scaling.StudyConfig`` for the sweep notebooks); a notebook's ``cpu`` preset
(``papermill_params/<notebook>/cpu.yaml``) states only what that notebook changes. The
notebook's parameters cell, which papermill reads and overrides, follows from the two: one line a
field, its ``cpu`` value, its docstring and, where it differs, the ``paper`` preset's value.

    python -m hr.parameters            # rewrite every such notebook's parameters cell
    python -m hr.parameters --check    # exit 1 naming each cell that does not follow

``tests/test_parameters.py`` fails when a committed cell does not follow.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import functools
import inspect
import json
import sys
import textwrap
from collections.abc import Mapping
from pathlib import Path

from hr.presets import ROOT, load_preset, plain
from hr.studies.data_scaling import StudyConfig
from hr.studies.registry import SWEEP_NOTEBOOKS
from hr.studies.toy_horizon import ToyStudyConfig

__all__ = ["CONFIGS", "field_docs", "literal", "cell_source", "expected_cell", "write", "main"]

# Each parameterised notebook's config class.
CONFIGS: dict[str, type] = {"toy_horizon": ToyStudyConfig, **{nb: StudyConfig for nb in SWEEP_NOTEBOOKS}}
HEADER = ("# Parameters (papermill overrides these): the `cpu` preset, written by `python -m hr.parameters`\n"
          "# from {cls} (a docstring per field) and papermill_params/{nb}/cpu.yaml.\n")
COMMENT_COLUMN = 39
WIDTH = 110  # ruff's line length (120), with room
SHORT = 48  # a paper value longer than this is left to paper.yaml


@functools.cache
def field_docs(cls: type) -> dict[str, str]:
    """``{field: docstring}``: the string literal under each field of a dataclass's body."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    body = tree.body[0].body
    docs = {}
    for field, nxt in zip(body, body[1:]):
        if (isinstance(field, ast.AnnAssign) and isinstance(field.target, ast.Name)
                and isinstance(nxt, ast.Expr) and isinstance(nxt.value, ast.Constant)
                and isinstance(nxt.value.value, str)):
            docs[field.target.id] = " ".join(nxt.value.value.split())
    missing = [f.name for f in dataclasses.fields(cls) if f.name not in docs]
    if missing:
        raise ValueError(f"{cls.__name__}: field(s) {missing} have no docstring")
    return docs


def literal(value) -> str:
    """A Python literal of a parameter's value, as the cells write them (``30_000``,
    ``["a", "b"]``, ``{"k": 1}``, ``None``)."""
    if isinstance(value, bool) or value is None:
        return repr(value)
    if isinstance(value, int):
        return f"{value:_}" if abs(value) >= 10_000 else str(value)
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(literal(v) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{literal(str(k))}: {literal(v)}" for k, v in value.items()) + "}"
    raise TypeError(f"no literal for {value!r}")


def _pretty(value, indent: int, lead: int = 0) -> str:
    """``literal(value)``, broken over lines (a mapping or list an item a line, recursively,
    each level 4 spaces in) where one line would pass :data:`WIDTH`: ``indent`` is the line's
    indent, ``lead`` what stands before the value on its first line."""
    one = literal(value)
    if lead + len(one) + 1 <= WIDTH or not isinstance(value, Mapping | list | tuple) or not value:
        return one
    pad = " " * (indent + 4)
    if isinstance(value, Mapping):
        items = [f"{pad}{literal(str(k))}: " for k in value]
        items = [f"{head}{_pretty(v, indent + 4, len(head))}," for head, v in zip(items, value.values())]
    else:
        items = [f"{pad}{_pretty(v, indent + 4, len(pad))}," for v in value]
    close = "}" if isinstance(value, Mapping) else "]"
    return ("{" if close == "}" else "[") + "\n" + "\n".join(items) + "\n" + " " * indent + close


def _line(name: str, value, comment: str) -> str:
    """``name = value  # comment``, the comments in one column; a line too long for that puts
    its comment above it."""
    code = f"{name} = {_pretty(value, 0, len(name) + 3)}"
    first = code.split("\n")[0]
    if "\n" not in code and len(f"{code:<{COMMENT_COLUMN}}# {comment}") <= WIDTH:
        return f"{code:<{COMMENT_COLUMN}}# {comment}"
    if "\n" in code and len(f"{first:<{COMMENT_COLUMN}}# {comment}") <= WIDTH:
        return f"{first:<{COMMENT_COLUMN}}# {comment}" + code[len(first):]
    return f"# {name}: {comment}\n{code}"


def cell_source(cls: type, notebook: str, values: Mapping, paper: Mapping | None = None) -> str:
    """The parameters cell of ``notebook`` with ``values`` (every field of ``cls``)."""
    docs = field_docs(cls)
    lines = [HEADER.format(cls=f"{cls.__module__}.{cls.__qualname__}", nb=notebook).rstrip("\n")]
    for f in dataclasses.fields(cls):
        value = plain(values[f.name])
        comment = docs[f.name]
        if paper is not None and f.name in paper and f.name != "preset":
            p = plain(paper[f.name])
            if p != value and len(literal(p)) <= SHORT:
                comment += f"; paper: {literal(p)}"
        lines.append(_line(f.name, value, comment))
    return "\n".join(lines) + "\n"


def preset_values(notebook: str, preset: str = "cpu") -> dict:
    """Every field's value under ``preset``: the config's defaults, then the preset file."""
    cls = CONFIGS[notebook]
    defaults = {f.name: getattr(cls(), f.name) for f in dataclasses.fields(cls)}
    return {**defaults, **load_preset(notebook, preset)}


def expected_cell(notebook: str) -> str:
    paper = load_preset(notebook, "paper") if (ROOT / "papermill_params" / notebook / "paper.yaml").exists() else None
    return cell_source(CONFIGS[notebook], notebook, preset_values(notebook, "cpu"), paper)


def _notebook(notebook: str) -> tuple[Path, dict, dict]:
    path = ROOT / "notebooks" / f"{notebook}.ipynb"
    nb = json.loads(path.read_text())
    cells = [c for c in nb["cells"] if "parameters" in c.get("metadata", {}).get("tags", [])]
    if len(cells) != 1:
        raise ValueError(f"{path.name} must have one cell tagged 'parameters'")
    return path, nb, cells[0]


def current_cell(notebook: str) -> str:
    return "".join(_notebook(notebook)[2]["source"])


def write(notebook: str) -> bool:
    """Rewrite ``notebook``'s parameters cell; True if it changed."""
    path, nb, cell = _notebook(notebook)
    want = expected_cell(notebook)
    if "".join(cell["source"]) == want:
        return False
    cell["source"] = want.splitlines(keepends=True)
    path.write_text(json.dumps(nb, indent=1, ensure_ascii=False) + "\n")
    return True


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m hr.parameters", description=__doc__.split("\n")[0])
    ap.add_argument("notebooks", nargs="*", help=f"default: all of {', '.join(CONFIGS)}")
    ap.add_argument("--check", action="store_true", help="only say which cells do not follow")
    args = ap.parse_args(argv)
    unknown = [nb for nb in args.notebooks if nb not in CONFIGS]
    if unknown:
        print(f"error: no parameters to write for {unknown}; known: {', '.join(CONFIGS)}", file=sys.stderr)
        return 2
    stale = []
    for nb in args.notebooks or CONFIGS:
        if args.check:
            if current_cell(nb) != expected_cell(nb):
                stale.append(nb)
        elif write(nb):
            print(f"notebooks/{nb}.ipynb: parameters cell rewritten")
    if stale:
        print(f"error: the parameters cells of {', '.join(stale)} do not follow their configs and "
              f"cpu presets; run python -m hr.parameters", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
