"""One writer per folder (hr.locks): a live holder refuses, a dead one's lock is taken over."""

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time

import pytest

from hr import locks

HOLD = """
import sys, time
from hr import locks
with locks.hold(sys.argv[1], "holding for a test"):
    print("held", flush=True)
    time.sleep(600)
"""


def start_holder(folder):
    """A real second process that holds ``folder``'s lock until it is killed."""
    proc = subprocess.Popen([sys.executable, "-c", HOLD, str(folder)], stdout=subprocess.PIPE,
                            text=True)
    assert proc.stdout.readline().strip() == "held"
    return proc


def test_a_live_process_holds_the_folder_and_its_sigkilled_lock_is_taken_over(tmp_path):
    proc = start_holder(tmp_path)
    try:
        with pytest.raises(locks.LockedError, match=f"in use by process {proc.pid} "
                                                    r"\(holding for a test, since "):
            with locks.hold(tmp_path, "second"):
                pass
        assert locks.holder(tmp_path)["pid"] == proc.pid  # the holder's lock is left alone
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    assert (tmp_path / ".lock").exists()  # a SIGKILLed process leaves its lock behind ...
    with locks.hold(tmp_path, "after the kill") as path:  # ... which is stale: taken over
        assert locks.holder(tmp_path)["pid"] == os.getpid()
        assert locks.holder(tmp_path)["purpose"] == "after the kill"
    assert not path.exists()


def test_waiting_for_a_holder_that_finishes(tmp_path):
    proc = start_holder(tmp_path)
    threading.Timer(1.0, proc.kill).start()
    t0 = time.monotonic()
    with locks.hold(tmp_path, "patient", wait=30, poll=0.1):
        assert 0.5 < time.monotonic() - t0 < 30
    proc.wait()


def test_reentrant_in_one_thread_held_for_another(tmp_path):
    with locks.hold(tmp_path, "outer"):
        with locks.hold(tmp_path, "inner"):  # a sweep run, then the training it calls
            assert locks.holder(tmp_path)["purpose"] == "outer"
        assert (tmp_path / ".lock").exists()  # the inner exit does not release the outer
        seen = []

        def other():
            try:
                with locks.hold(tmp_path, "other thread"):
                    seen.append("took it")
            except locks.LockedError as e:
                seen.append(str(e))

        t = threading.Thread(target=other)
        t.start()
        t.join()
        assert seen and "another thread" in seen[0]
    assert not (tmp_path / ".lock").exists()


def test_a_reused_pid_does_not_keep_a_lock(tmp_path):
    # Our own pid with another start time: the process that wrote it is gone.
    me = {"host": socket.gethostname(), "pid": os.getppid(),
          "started": locks.process_start(os.getppid()) + 1}
    (tmp_path / ".lock").write_text(json.dumps(me))
    assert locks.is_stale(me)
    with locks.hold(tmp_path, "new"):
        assert locks.holder(tmp_path)["pid"] == os.getpid()


def test_other_hosts_locks_are_refused_or_taken_over(tmp_path):
    other = {"host": "some-other-node", "pid": 1, "purpose": "training"}
    (tmp_path / ".lock").write_text(json.dumps(other))
    with pytest.raises(locks.LockedError, match="on host some-other-node.*delete .*\\.lock"):
        with locks.hold(tmp_path, "mine"):
            pass
    with locks.hold(tmp_path, "sweep", other_hosts="take over"):
        assert locks.holder(tmp_path)["host"] == socket.gethostname()


def test_several_locks_in_one_folder(tmp_path):
    with locks.hold(tmp_path, "shard 0", name=".shard-0.lock"):
        with locks.hold(tmp_path, "shard 1", name=".shard-1.lock"):
            assert {p.name for p in tmp_path.iterdir()} == {".shard-0.lock", ".shard-1.lock"}
    assert not any(tmp_path.iterdir())
