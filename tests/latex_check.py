"""Compile LaTeX tables with pdflatex (the tests of hr.tables and of the committed results)."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest


def pdflatex() -> str:
    exe = shutil.which("pdflatex")
    if exe is None:
        if os.environ.get("HR_REQUIRE_PDFLATEX"):  # set by .ci/run, which installs it
            pytest.fail("pdflatex is missing (HR_REQUIRE_PDFLATEX is set): install texlive-latex-base "
                        "and texlive-latex-recommended")
        pytest.skip("pdflatex is not installed (apt-get install texlive-latex-base texlive-latex-recommended)")
    return exe


def compile_tables(tex_paths, tmp_path):
    """Compile a document (article, booktabs) that inputs every table; ``(returncode, log tail)``."""
    doc = tmp_path / "doc.tex"
    doc.write_text("\\documentclass{article}\n\\usepackage{booktabs}\n\\begin{document}\n"
                   + "".join(f"\\input{{{Path(p).resolve().as_posix()}}}\n\\clearpage\n" for p in tex_paths)
                   + "\\end{document}\n")
    proc = subprocess.run([pdflatex(), "-interaction=nonstopmode", "-halt-on-error", doc.name],
                          cwd=tmp_path, capture_output=True, text=True, timeout=120)
    return proc.returncode, proc.stdout[-3000:]
