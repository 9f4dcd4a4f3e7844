"""The import graph of ``hr/``: every import (at the top of a file or inside a function) goes
down the layers the README's layout section states, and no module reaches itself again."""

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# The layers, bottom first (README "Layout"): a module may import its own layer and those below.
LAYERS = [
    ("ground", ["hr", "hr.config", "hr.locks", "hr.progress", "hr.provenance", "hr.stats",
                "hr.losses", "hr.networks", "hr.checkpoints", "hr.tasks", "hr.presets", "hr.envs",
                "hr.envs.combination_lock", "hr.envs.ogbench_envs"]),
    ("data", ["hr.data", "hr.sampling", "hr.envs.generate", "hr.evaluation"]),
    ("agents", ["hr.agents", "hr.agents.*"]),
    ("methods", ["hr.methods"]),
    ("engine", ["hr.train", "hr.sweep", "hr.sweep.*"]),
    ("presentation", ["hr.tables", "hr.plotting", "hr.readings", "hr.costs"]),
    ("studies", ["hr.studies", "hr.studies.*"]),
    ("entry points", ["hr.workbook", "hr.parameters", "hr.studies.cli", "hr.sweep.__main__"]),
]


def modules() -> dict[str, Path]:
    out = {}
    for path in sorted((ROOT / "hr").rglob("*.py")):
        parts = list(path.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def layer_of(module: str) -> int:
    """The layer a module is in: an exact name wins over a ``pkg.*`` pattern."""
    exact = [i for i, (_, names) in enumerate(LAYERS) if module in names]
    if exact:
        return exact[-1]
    for i, (_, names) in reversed(list(enumerate(LAYERS))):
        if any(n.endswith(".*") and module.startswith(n[:-1]) for n in names):
            return i
    raise AssertionError(f"module {module} is in no layer of LAYERS (README 'Layout')")


def imports(path: Path, known: set[str]) -> set[str]:
    """The ``hr`` modules a file imports, anywhere in it (``from hr import x`` names module
    ``hr.x`` when there is one, else the package)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [f"{node.module}.{a.name}" if f"{node.module}.{a.name}" in known else node.module
                     for a in node.names]
        else:
            continue
        for name in names:
            while name and name not in known:
                name = name.rpartition(".")[0]
            if name.startswith("hr"):
                out.add(name)
    return out


def graph() -> dict[str, set[str]]:
    mods = modules()
    return {m: imports(p, set(mods)) - {m} for m, p in mods.items()}


def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(edges.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return out


def test_every_module_is_in_a_layer_and_imports_only_downwards():
    edges = graph()
    # a package's __init__ may be imported from below it (the parent package of a submodule)
    up = [f"{m} ({LAYERS[layer_of(m)][0]}) imports {t} ({LAYERS[layer_of(t)][0]})"
          for m, ts in sorted(edges.items()) for t in sorted(ts)
          if layer_of(t) > layer_of(m) and not m.startswith(t + ".")]
    assert up == []


def test_the_import_graph_has_no_cycle():
    assert cycles(graph()) == []


def test_the_check_sees_function_local_imports_and_cycles(tmp_path):
    src = "def f():\n    from hr.workbook import run\n    return run\n"
    path = tmp_path / "m.py"
    path.write_text(src)
    assert imports(path, {"hr", "hr.workbook"}) == {"hr.workbook"}
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_the_readme_states_the_layers():
    text = (ROOT / "README.md").read_text()
    section = text[text.index("## Layout"):]
    stated = re.findall(r"^\d\. \*\*([^*]+)\*\*", section, flags=re.M)
    assert stated == [name for name, _ in LAYERS]


def local_imports_without_reason(path: Path) -> list[str]:
    """Imports inside a function (or class body) with no comment saying why, on their line or
    on the line above the import block they open."""
    lines = path.read_text().splitlines()
    tree = ast.parse("\n".join(lines))
    top = {id(n) for n in tree.body}
    out = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.Import | ast.ImportFrom) or id(node) in top:
            continue
        if isinstance(node, ast.ImportFrom) and node.module == "__future__":
            continue
        i = node.lineno - 1
        block_start = i
        while block_start > 0 and lines[block_start - 1].strip().startswith(("import ", "from ")):
            block_start -= 1
        if "#" in lines[i] or lines[block_start - 1].strip().startswith("#"):
            continue
        out.append(f"{path.relative_to(ROOT)}:{node.lineno}: {lines[i].strip()}")
    return out


def test_imports_are_at_the_top_unless_a_comment_says_why():
    found = [x for path in modules().values() for x in local_imports_without_reason(path)]
    assert found == []
