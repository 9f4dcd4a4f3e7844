"""What the project installs is what it imports, and what it pins is what made its results.

- Every third-party module imported by the library, the notebooks, the benchmarks or the tests
  comes from a distribution that ``pyproject.toml`` declares (the library and notebooks: the
  base dependencies, or the ``ray`` extra for the optional Ray backend; the tests: the
  ``test`` extra too).
- ``constraints.txt`` pins the versions recorded in the committed results' ``provenance.json``
  files, so ``pip install -e . -c constraints.txt`` installs the set that made them.
"""

from __future__ import annotations

import ast
import importlib.metadata as md
import json
import re
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
# Import names whose distribution is named otherwise, for when the distribution is not installed.
ALIASES = {"yaml": "pyyaml", "orbax": "orbax-checkpoint", "IPython": "ipython"}


def _norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def _requirement_names(reqs) -> set[str]:
    return {_norm(re.split(r"[\s\[<>=!~;]", r, maxsplit=1)[0]) for r in reqs}


def _declared() -> tuple[set[str], dict[str, set[str]]]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    extras = {k: _requirement_names(v) for k, v in project.get("optional-dependencies", {}).items()}
    return _requirement_names(project["dependencies"]), extras


def _imports(source: str) -> set[str]:
    out = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.add(node.module.split(".")[0])
    return out


def _notebook_sources(path: Path):
    for cell in json.loads(path.read_text())["cells"]:
        if cell["cell_type"] == "code":
            lines = "".join(cell["source"]).splitlines()
            yield "\n".join(line for line in lines if not line.lstrip().startswith(("%", "!")))


def _third_party(files) -> dict[str, set[str]]:
    """Third-party import name -> the files importing it (the standard library, ``hr`` and
    modules that are files of the same folder or of ``benchmarks/`` and ``tests/`` left out)."""
    found: dict[str, set[str]] = {}
    for path in files:
        sources = _notebook_sources(path) if path.suffix == ".ipynb" else [path.read_text()]
        # the project's own script folders (tests import benchmarks/record_runs.py, say)
        local = {p.stem for folder in (path.parent, ROOT / "benchmarks", ROOT / "tests") for p in folder.glob("*.py")}
        for src in sources:
            for mod in _imports(src) - set(sys.stdlib_module_names) - local - {"hr", "__future__"}:
                found.setdefault(mod, set()).add(path.relative_to(ROOT).as_posix())
    return found


def _distributions(module: str) -> set[str]:
    dists = md.packages_distributions().get(module)
    return {_norm(d) for d in dists} if dists else {_norm(ALIASES.get(module, module))}


def _undeclared(files, allowed: set[str]) -> dict[str, list[str]]:
    return {mod: sorted(where) for mod, where in _third_party(files).items()
            if not _distributions(mod) & allowed}


def test_library_notebooks_and_benchmarks_import_only_declared_packages():
    base, extras = _declared()
    files = [*(ROOT / "hr").rglob("*.py"), *(ROOT / "notebooks").glob("*.ipynb"),
             *(ROOT / "benchmarks").glob("*.py")]
    assert not _undeclared(files, base | extras.get("ray", set())), (
        "imported but not in pyproject.toml's dependencies")


def test_tests_import_only_declared_packages():
    base, extras = _declared()
    allowed = base | extras.get("ray", set()) | extras["test"]
    assert not _undeclared(list((ROOT / "tests").glob("*.py")), allowed)


def test_the_check_sees_an_undeclared_import(tmp_path):
    """The check is not vacuous: a file importing a package that is not declared fails it."""
    (tmp_path / "mod.py").write_text("import numpy\nimport somepackage_nobody_declares.sub\n")
    base, _ = _declared()
    found = {mod for mod in _imports((tmp_path / "mod.py").read_text())
             if not _distributions(mod) & base}
    assert found == {"somepackage_nobody_declares"}


def _constraints() -> dict[str, str]:
    pins = {}
    for line in (ROOT / "constraints.txt").read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            name, version = line.split("==")
            pins[_norm(name)] = version.strip()
    return pins


def test_constraints_pin_the_versions_of_the_newest_committed_results():
    records = []
    for path in (ROOT / "results").rglob("provenance.json"):
        prov = json.loads(path.read_text())
        if prov.get("versions") and prov.get("finished_at"):
            records.append((prov["finished_at"], path, prov["versions"]))
    assert records, "no committed provenance.json with package versions"
    _, newest, packages = max(records, key=lambda r: r[0])
    pins = _constraints()
    wanted = {_norm(k): v for k, v in packages.items() if k not in ("python", "hr") and v}
    assert {k: pins.get(k) for k in wanted} == wanted, f"constraints.txt differs from {newest}"
