"""Shared by the benchmark scripts: where results go and what machine made them."""

from __future__ import annotations

import datetime as _dt
import json
import os
from pathlib import Path

from hr import provenance

RESULTS = provenance.repo_root() / "results" / "benchmarks"


def machine() -> dict:
    out = {"device": provenance.device_info(), "versions": provenance.package_versions(),
           **provenance.git_commit()}
    try:
        out["load_average"] = [round(x, 2) for x in os.getloadavg()]
    except OSError:
        pass
    return out


def write(name: str, record: dict, markdown: str) -> tuple[Path, Path]:
    """Write ``<name>.json`` and ``<name>.md`` atomically under results/benchmarks/, with the
    checkout's folders relative to it (a record names no machine's layout)."""
    RESULTS.mkdir(parents=True, exist_ok=True)
    markdown = provenance.without_root(markdown)
    record = {**provenance.relative_paths(record), "machine": machine(),
              "finished_at": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")}
    dev = record["machine"]["device"]
    markdown = (
        markdown.rstrip() + "\n\n"
        f"Machine: {dev['cpu']} ({dev['cpu_cores']} cores), JAX platform {dev['platform']} "
        f"({dev['device_kind']}); load average at the end "
        f"{record['machine'].get('load_average')}; commit {record['machine']['commit'][:10]}"
        f"{' (dirty)' if record['machine']['dirty'] else ''}; {record['finished_at']}.\n"
    )
    paths = []
    for suffix, text in ((".json", json.dumps(record, indent=2) + "\n"), (".md", markdown)):
        path = RESULTS / f"{name}{suffix}"
        tmp = path.with_name(f".tmp-{path.name}")
        tmp.write_text(text)
        os.replace(tmp, path)
        paths.append(path)
    return paths[0], paths[1]
