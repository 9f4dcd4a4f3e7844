"""Is generated play data the same on every machine? (results/benchmarks/generation_cpu.md)

An AVX-512 machine made other puzzle-3x3 shards than the machines before it from the same seed:
the committed runs of the study cpu_levelled record (provenance ``data_sha256``) the content
digest of the data they trained on. This script makes the study's first 3 shards (10 episodes
of 1001 rows, 1 val episode, seed 0) twice in fresh processes, with NumPy's AVX-512 kernels as
the machine has them and with them off (hr.envs.generate.NUMPY_KERNELS_OFF; the generator's
own workers), and sets their digests beside those the archived runs recorded.

    python benchmarks/generation_cpu.py [cache/datasets/puzzle-3x3-play-v0-e10-l1001-s0]

With a folder (made by the generator, as a sweep makes it), the digests of its first 3, 10, 30
(...) shards too, against the archived runs of each size.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _record import write

from hr import provenance
from hr.envs.generate import NUMPY_KERNELS_OFF

ROOT = provenance.repo_root()
FOLDER = "puzzle-3x3-play-v0-e10-l1001-s0"
SHARDS = 3
# In-process on purpose (make_shard, not generate): the kernels are what the process has.
MAKE = ("import sys, json; from pathlib import Path; from hr.envs import generate as gen; "
        "from hr.data import content_digest; out = Path(sys.argv[1]); out.mkdir(parents=True); "
        "[gen.make_shard(gen.ShardJob(gen.generatable_task('puzzle-3x3'), i, 0, str(out), 10, 1, 1001)) "
        "for i in range(int(sys.argv[2]))]; "
        "files = [gen.shard_paths(out, gen.generatable_task('puzzle-3x3'), i)[k] for k in (0, 1) "
        "for i in range(int(sys.argv[2]))]; "
        "print(json.dumps({'digest': content_digest(files), 'refusal': gen.numpy_kernels_refusal()}))")


def cpu() -> dict:
    info = {}
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            k, _, v = line.partition(":")
            k = k.strip()
            if k in ("cpu family", "model", "model name") and k not in info:
                info[k] = v.strip()
            if k == "flags" and "avx512f" not in info:
                info["avx512f"] = "avx512f" in v.split()
    except OSError:
        pass
    return info


def archived(shards: int = SHARDS) -> dict[str, list[str]]:
    seen: dict[str, list[str]] = {}
    for spec_path in sorted((ROOT / "results/runs").glob("*/run.json")):
        spec = json.loads(spec_path.read_text())
        if not spec["data"]["folder"].endswith(FOLDER) or spec["num_shards"] != shards:
            continue
        digest = json.loads((spec_path.parent / "provenance.json").read_text()).get("data_sha256")
        if digest:
            seen.setdefault(digest, []).append(spec_path.parent.name)
    return seen


def main() -> None:
    made = {}
    for label, off in (("as the machine has them", False), ("AVX-512 off", True)):
        env = {k: v for k, v in os.environ.items() if k != "NPY_DISABLE_CPU_FEATURES"}
        if off:
            env["NPY_DISABLE_CPU_FEATURES"] = " ".join(NUMPY_KERNELS_OFF)
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            out = subprocess.run([sys.executable, "-c", MAKE, str(Path(tmp) / "d"), str(SHARDS)], env=env,
                                 capture_output=True, text=True, check=True)
            made[label] = {**json.loads(out.stdout.strip().splitlines()[-1]),
                           "seconds": round(time.perf_counter() - t0, 1)}
    runs = archived()
    lines = ["# Generated play data on this machine and on the ones before it", "",
             "The study cpu_levelled's puzzle-3x3 data (folder `" + FOLDER + f"`), its first {SHARDS} shards "
             "(train and val), made in a fresh process each way; `hr.data.content_digest` of the arrays. "
             "The archived runs on those shards record the digest of what they trained on "
             "(`data_sha256`).", "",
             "| NumPy kernels | digest | archived runs with it | seconds |", "|---|---|---|---|"]
    for label, m in made.items():
        lines.append(f"| {label} | `{m['digest'][:16]}` | {len(runs.get(m['digest'], []))} | {m['seconds']} |")
    other = {d: ids for d, ids in runs.items() if d not in {m["digest"] for m in made.values()}}
    lines += ["", f"Archived runs with another digest: {sum(map(len, other.values()))}.", "",
              f"This machine: {cpu()}. NumPy's kernels on it (refusal of hr.envs.generate with them as "
              f"they are): {made['as the machine has them']['refusal'] or 'none (no AVX-512 kernels)'}."]
    same = [label for label, m in made.items() if m["digest"] in runs]
    lines += ["", "Reading: " + (f"the archived runs' data is what this machine makes with NumPy's kernels "
                                 f"{' and '.join(same)}." if same else "no way of making it here matches the "
                                 "archived runs' data.")]
    cached = cached_digests(Path(sys.argv[1])) if len(sys.argv) > 1 else {}
    if cached:
        lines += ["", f"The folder `{Path(sys.argv[1]).name}` (a sweep's cache), made by "
                  "`hr.envs.generate.generate` (its workers), against the archived runs of each size:", "",
                  "| shards | digest | archived runs with it | with another |", "|---|---|---|---|"]
        for n, d in cached.items():
            seen = archived(n)
            lines.append(f"| {n} | `{d[:16]}` | {len(seen.get(d, []))} | "
                         f"{sum(len(v) for k, v in seen.items() if k != d)} |")
    write("generation_cpu", {"folder": FOLDER, "shards": SHARDS, "made": made, "archived": runs,
                             "cached": cached, "cpu": cpu(), "kernels_off": list(NUMPY_KERNELS_OFF)},
          "\n".join(lines))


def cached_digests(folder: Path) -> dict[int, str]:
    """The digest of the first n shards of a generated ``folder``, for each size n that
    archived runs trained on and the folder holds."""
    from hr.data import content_digest
    from hr.envs.generate import generatable_task, shard_paths

    task = generatable_task("puzzle-3x3")
    sizes = sorted({json.loads(p.read_text())["num_shards"] for p in (ROOT / "results/runs").glob("*/run.json")
                    if json.loads(p.read_text())["data"]["folder"].endswith(FOLDER)})
    out = {}
    for n in sizes:
        files = [shard_paths(folder, task, i)[k] for k in (0, 1) for i in range(n)]
        if all(f.is_file() for f in files):
            out[n] = content_digest(files)
    return out


if __name__ == "__main__":
    main()
