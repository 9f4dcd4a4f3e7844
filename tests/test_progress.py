"""Progress lines: the side channel's records, their terminal form, and `python -m hr.workbook`
printing them while a notebook runs."""

import json
import os
import subprocess
import sys

import notebook_checks
import pytest

from hr import progress, workbook


def records(path):
    return [json.loads(line) for line in path.read_text().splitlines()]


def test_side_channel_records_counts_current_work_and_remaining_time(tmp_path, monkeypatch):
    path = tmp_path / "p.jsonl"
    monkeypatch.setenv(progress.ENV, str(path))
    now = [100.0]
    monkeypatch.setattr(progress.time, "time", lambda: now[0])
    bar = progress.bar(total=10, desc="sweep", unit="runs", initial=2, interval=5.0)  # t0 = 100
    now[0] = 110.0
    bar.set_postfix_str("running: a")  # 0 done in this session: no rate, no estimate
    now[0] = 120.0
    bar.update(2)                      # 2 in 20 s: 6 left at 0.1/s = 60 s
    bar.set_postfix(speed=3)           # not forced, and 0 s since the last line: not reported
    now[0] = 130.0
    bar.close()
    recs = records(path)
    assert [r["done"] for r in recs] == [2, 4, 4]
    assert recs[0]["current"] == "running: a" and recs[0]["remaining"] is None
    assert recs[1]["elapsed"] == 20.0 and recs[1]["remaining"] == pytest.approx(60.0)
    assert recs[2]["final"] and not recs[1]["final"]
    assert progress.format_line(recs[1]) == "sweep: 4/10 runs (40%) | running: a | elapsed 20s | ~1m00s left"
    assert progress.format_line(recs[2]).endswith("| elapsed 30s | done")


def test_threads_feed_one_bar_and_name_what_runs(tmp_path, monkeypatch):
    import threading

    path = tmp_path / "p.jsonl"
    monkeypatch.setenv(progress.ENV, str(path))
    bar = progress.bar(total=400, desc="toy", unit="steps", interval=0.0, parts=2, parts_unit="groups",
                       doing="training")
    both = threading.Barrier(2)

    def work(name):
        with bar.running(name):
            both.wait()  # both are running now
            for _ in range(200):
                bar.update(1)
            both.wait()

    threads = [threading.Thread(target=work, args=(n,)) for n in ("a", "b")]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    bar.close()
    assert bar.n == 400 and bar.parts_done == 2 and bar.now == []
    currents = [r["current"] for r in records(path)]
    assert any(c in ("0/2 groups done; training: a; b", "0/2 groups done; training: b; a") for c in currents)
    assert currents[-1] == "2/2 groups done; training: "


def test_quiet_and_disabled_bars(tmp_path, monkeypatch, capsys):
    path = tmp_path / "p.jsonl"
    monkeypatch.setenv(progress.ENV, str(path))
    quiet = progress.bar(total=3, desc="train", quiet=True, interval=0.0)
    quiet.update(1)
    quiet.write("step 1: overall success 0.0")  # silent: a note of a quiet bar goes nowhere
    quiet.close()
    off = progress.bar(total=3, desc="off", disable=True, interval=0.0)
    off.update(3)
    off.write("nothing")
    off.close()
    recs = records(path)
    assert [r["desc"] for r in recs] == ["train", "train"] and not any("note" in r for r in recs)
    progress.note("9 of 9 groups read back from the cache", desc="toy_horizon")
    assert progress.format_line(records(path)[-1]) == "toy_horizon: 9 of 9 groups read back from the cache"
    assert capsys.readouterr().err == ""
    # Without a side channel: a text bar and notes on stderr (no widgets).
    monkeypatch.delenv(progress.ENV)
    progress.note("cached", desc="sweep")
    with progress.bar(total=2, desc="plain") as b:
        b.update(2)
    err = capsys.readouterr().err
    assert "sweep: cached" in err and "plain: 100%" in err


def test_format_seconds():
    assert [progress.format_seconds(s) for s in (0, 59.4, 75, 3725, None, -1)] == [
        "0s", "59s", "1m15s", "1h02m", "?", "?"]


def test_tail_prints_what_is_appended(tmp_path):
    path = tmp_path / "p.jsonl"
    out = tmp_path / "out.txt"
    with open(out, "w") as f, workbook.ProgressTail(path, "nb ci", poll=0.05, file=f):
        progress._append(str(path), {"desc": "sweep", "done": 1, "total": 4, "unit": "runs",
                                     "current": "running: x", "elapsed": 5, "remaining": 15})
        progress._append(str(path), {"desc": "sweep", "note": "3 of 7 runs already finished"})
    lines = out.read_text().splitlines()
    assert lines[0].startswith("[nb ci ") and lines[0].endswith(
        "] sweep: 1/4 runs (25%) | running: x | elapsed 5s | ~15s left")
    assert lines[1].endswith("sweep: 3 of 7 runs already finished")


@pytest.mark.slow
def test_workbook_prints_progress_lines_while_the_notebook_runs(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(workbook.ROOT)}
    env.pop(progress.ENV, None)
    proc = subprocess.run(
        [sys.executable, "-m", "hr.workbook", "toy_horizon", "--preset", "ci",
         f"results_root={tmp_path / 'results'}", f"cache_dir={tmp_path / 'cache'}"],
        capture_output=True, text=True, env=env, timeout=1200, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    lines = [line for line in proc.stderr.splitlines() if line.startswith("[toy_horizon ci ")]
    assert any("toy_horizon: " in line and " groups to train" in line and "steps (" in line
               and "left" in line for line in lines), proc.stderr[-3000:]
    assert any("groups done; training: " in line for line in lines)  # the groups running now
    assert any(line.endswith("| done") for line in lines)
    out = tmp_path / "results" / "toy_horizon" / "ci"
    last = proc.stdout.strip().splitlines()[-1]
    # The folder is shown relative to the current directory (here tmp_path).
    assert last.startswith("toy_horizon (ci) finished in ") and last.endswith(" in results/toy_horizon/ci")
    assert ": 5 figures, " in last and " CSV files, the executed notebook and provenance.json in " in last
    # The notebook itself holds none of these lines (they went to the terminal), and no noise.
    nb = (out / "toy_horizon.ipynb").read_text()
    assert "groups to train" not in nb and "elapsed" not in nb
    notebook_checks.check_clean(out / "toy_horizon.ipynb")
