"""The notebooks' presets and the paths their parameters name (the ground floor the studies,
the sweep and the runner share).

``papermill_params/<notebook>/<preset>.yaml`` is a preset; :func:`load_preset` reads it (a
duplicated key refused), :func:`notebook_defaults` the values of a notebook's ``parameters``
cell (its ``cpu`` preset: :mod:`hr.parameters` writes the cell), and :func:`resolve` makes a
path parameter absolute (relative ones are the repository's).
"""

from __future__ import annotations

import json
from pathlib import Path

from hr import provenance
from hr.config import ConfigError, naming_file, read_yaml, require_name

__all__ = ["ROOT", "preset_path", "load_preset", "preset_error", "notebook_parameters", "notebook_defaults", "plain",
           "resolve"]

ROOT = provenance.repo_root()


def preset_path(notebook: str, preset: str) -> Path:
    return ROOT / "papermill_params" / notebook / f"{preset}.yaml"


def load_preset(notebook: str, preset: str) -> dict:
    require_name(notebook, "notebook")
    require_name(preset, "preset")
    path = preset_path(notebook, preset)
    if not path.exists():
        known = sorted(p.stem for p in path.parent.glob("*.yaml"))
        raise ConfigError(f"no preset '{preset}' for {notebook} (known: {', '.join(known)})")
    values = read_yaml(path, what="parameter")
    values.setdefault("preset", preset)
    return values


def preset_error(message: str, notebook: str, preset: str, overrides: dict | None = None) -> str:
    """A :class:`ConfigError`'s message about a parameter that the preset file set (and the
    ``key=value`` overrides did not) with the file and the line in front
    (:func:`hr.config.naming_file`)."""
    path = preset_path(notebook, preset)
    if not path.is_file():
        return message
    return naming_file(message, path, given=set(overrides or {}), shown=provenance.shown_path(path))


def notebook_parameters(nb_path: Path) -> set[str]:
    """The names a notebook's parameters cell defines, as papermill reads them."""
    import papermill  # seconds to import: only when a notebook is run or checked

    return set(papermill.inspect_notebook(str(nb_path)))


def notebook_defaults(notebook: str) -> dict:
    """The values of a notebook's parameters cell (our own notebooks' Python literals and
    simple expressions such as ``[128] * 3``, over as many lines as they take)."""
    nb = json.loads((ROOT / "notebooks" / f"{notebook}.ipynb").read_text())
    cells = [c for c in nb["cells"] if "parameters" in c.get("metadata", {}).get("tags", [])]
    if len(cells) != 1:
        raise ConfigError(f"{notebook}.ipynb must have one cell tagged 'parameters'")
    namespace: dict = {}
    exec("".join(cells[0]["source"]), {"__builtins__": {}}, namespace)  # noqa: S102 (our notebooks)
    return namespace


def plain(value):
    """A value as JSON has it (tuples as lists, keys as strings), so that a resolved config
    and a preset file's YAML compare equal when they say the same."""
    return json.loads(json.dumps(value, default=str))


def resolve(path: str | Path) -> Path:
    """A path from a parameter: absolute as given, relative to the repository otherwise."""
    path = Path(path)
    return path if path.is_absolute() else ROOT / path
