"""The repository explains itself: every document a tracked file cites is in the repository."""

import re
import subprocess
from pathlib import Path

from hr import workbook

ROOT = workbook.ROOT
# A cited document: a name or path ending in .md, not part of a longer word, a template
# (``<name>.md``, ``{name}.md``) or a suffix alone (``".md"``).
CITATION = re.compile(r"(?<![\w{}<>$.\\/-])((?:\.\./|\./)?[A-Za-z0-9_][\w.-]*(?:/[\w.-]+)*\.md)\b")


def tracked_files() -> list[Path]:
    out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    return [ROOT / p for p in out.decode().split("\0") if p]


# An output the file itself writes, not a citation: ``out.path("x.md")``, ``out / "x.md"`` (quotes
# escaped inside a notebook's JSON).
WRITTEN = re.compile(r'(?:\.path\(|/ )\\?"([\w.-]+\.md)\\?"')


def citations(text: str) -> list[str]:
    written = set(WRITTEN.findall(text))
    return [c for c in CITATION.findall(text) if c not in written]


def test_the_pattern_finds_citations_and_skips_templates():
    text = ("see semantics.md section 2, [tasks](docs/tasks.md), ../paper/x.md; writes ``stem.md``? "
            "no: <stem>.md, {name}.md, f'{n}.md', with_suffix('.md'), README.md")
    assert citations(text) == ["semantics.md", "docs/tasks.md", "../paper/x.md", "stem.md", "README.md"]
    # Files a notebook or test writes are outputs, not citations.
    assert citations('out.path("counts.md").write_text(md); (out / "counts.md").read_text()') == []
    assert citations('"out.path(\\"counts.md\\")"') == []


def test_no_tracked_file_cites_a_document_the_repository_lacks():
    files = tracked_files()
    names = {p.name for p in files}
    missing = []
    for path in files:
        rel = path.relative_to(ROOT)
        # Executed notebooks are copies made by the runs; tests/test_committed_results.py checks them.
        if rel.parts[0] == "results" and path.suffix == ".ipynb":
            continue
        if rel == Path(__file__).resolve().relative_to(ROOT):  # this file's own examples
            continue
        try:
            text = path.read_text()
        except (UnicodeDecodeError, FileNotFoundError):
            continue
        for ref in citations(text):
            target = Path(ref)
            if (path.parent / target).exists() or (ROOT / target).exists():
                continue
            if len(target.parts) == 1 and target.name in names:
                continue
            missing.append(f"{rel}: {ref}")
    assert not missing, "cited documents that are not in the repository:\n" + "\n".join(sorted(set(missing)))
