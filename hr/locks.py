"""One writer per folder: a lock file that names the process holding it.

``with hold(folder, "training"):`` creates ``folder/.lock`` holding the host, process id and
process start time of the holder, and removes it on exit. A second process meets a
:class:`LockedError` naming the holder, unless the holder is gone:

- a lock of a process on this host that no longer runs (or whose id now belongs to another
  process: the start time differs) is stale and is taken over, so a SIGKILLed run never
  blocks its folder;
- a lock from another host cannot be checked from here: ``other_hosts="refuse"`` treats it as
  held (the message says which file to delete if that host's process is gone), ``"take over"``
  takes it (a sweep would otherwise wait forever for a crashed node);
- within one process the lock is re-entrant for the thread that holds it (a sweep holds a run
  folder and the training it calls locks the same folder), and held for any other thread.

Inspecting, taking over and creating a lock happen under ``flock`` on the folder itself, so
two processes that find the same stale lock do not both take it; where ``flock`` is not
available (some network filesystems) the file's exclusive creation still picks one writer.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import os
import signal
import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path

__all__ = ["LOCK", "LockedError", "hold", "holder", "pid_alive", "process_start", "is_stale",
           "describe_exit"]

LOCK = ".lock"

_held: dict[str, list] = {}  # resolved lock path -> [thread id, depth], this process's locks
_held_guard = threading.Lock()


class LockedError(RuntimeError):
    """The folder is held by another process (or thread). The message names the holder."""


def pid_alive(pid: int) -> bool:
    """Whether a process with this id runs on this host (a zombie, killed but not yet reaped
    by its parent, does not)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
        return stat[stat.rindex(")") + 2:].split()[0] not in ("Z", "X")
    except (OSError, ValueError, IndexError):
        return True


def describe_exit(code: int | None) -> str:
    """How a child process ended, from its ``exitcode`` (:mod:`multiprocessing`): ``signal
    SIGKILL`` for -9, ``exit status 3`` for 3."""
    if code is None or code >= 0:
        return f"exit status {code}"
    try:
        return f"signal {signal.Signals(-code).name}"
    except ValueError:
        return f"signal {-code}"


def process_start(pid: int) -> int | None:
    """The start time of process ``pid`` in clock ticks since boot (Linux ``/proc``), which
    tells a process from a later one that reuses its id; None where it cannot be read."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
        return int(stat[stat.rindex(")") + 2:].split()[19])
    except (OSError, ValueError, IndexError):
        return None


def _me() -> dict:
    return {"host": socket.gethostname(), "pid": os.getpid(), "started": process_start(os.getpid())}


def is_stale(info: dict) -> bool:
    """Whether a lock of this host names a process that is gone (False for other hosts)."""
    if info.get("host") != socket.gethostname():
        return False
    try:
        pid = int(info.get("pid", -1))
    except (TypeError, ValueError):
        return True
    if not pid_alive(pid):
        return True
    started = info.get("started")
    now = process_start(pid)
    return started is not None and now is not None and int(started) != now


def holder(folder: str | os.PathLike, name: str = LOCK) -> dict | None:
    """What the lock file of ``folder`` says (None: no lock, or unreadable)."""
    try:
        info = json.loads((Path(folder) / name).read_text())
    except (OSError, json.JSONDecodeError):
        return None
    return info if isinstance(info, dict) else None


@contextlib.contextmanager
def _folder_flock(folder: Path) -> Iterator[None]:
    try:
        import fcntl  # POSIX only: elsewhere the folder lock is skipped (ImportError below)

        fd = os.open(folder, os.O_RDONLY)
    except (ImportError, OSError):
        yield
        return
    try:
        with contextlib.suppress(OSError):
            fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # releases the flock


def _describe(folder: Path, info: dict | None, path: Path) -> str:
    if info is None:
        return f"{folder} is being locked by another process ({path} is being written)"
    since = info.get("since")
    what = info.get("purpose")
    detail = ", ".join(x for x in (what, f"since {since}" if since else None) if x)
    host = info.get("host")
    where = "" if host == socket.gethostname() else f" on host {host}"
    msg = f"{folder} is in use by process {info.get('pid')}{where}" + (f" ({detail})" if detail else "")
    if where:
        msg += f"; if that process is gone, delete {path}"
    return msg


def _try_take(folder: Path, path: Path, purpose: str, other_hosts: str) -> tuple[str, bool] | None:
    """Take the lock; None when taken, else why not and whether waiting can help (not for a
    lock of another host, which may be a crashed node's)."""
    me = _me()
    with _folder_flock(folder):
        info = holder(folder, path.name)
        if path.exists():
            if info is None:
                with contextlib.suppress(OSError):
                    if time.time() - path.stat().st_mtime < 10:
                        return _describe(folder, None, path), True
            elif info.get("host") == me["host"] and info.get("pid") == me["pid"] \
                    and not is_stale(info):
                return (f"{folder} is in use by another thread of this process "
                        f"({info.get('purpose')})", True)
            elif info.get("host") != me["host"]:
                if other_hosts != "take over":
                    return _describe(folder, info, path), False
            elif not is_stale(info):
                return _describe(folder, info, path), True
            with contextlib.suppress(FileNotFoundError):
                path.unlink()  # stale: its process is gone
        record = {**me, "purpose": purpose,
                  "since": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")}
        try:
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            return _describe(folder, holder(folder, path.name), path), True
        with os.fdopen(fd, "w") as f:
            json.dump(record, f)
            f.flush()
            os.fsync(f.fileno())
    return None


@contextlib.contextmanager
def hold(folder: str | os.PathLike, purpose: str, *, name: str = LOCK, wait: float = 0.0,
         poll: float = 0.5, other_hosts: str = "refuse") -> Iterator[Path]:
    """Hold the one-writer lock of ``folder`` (which must exist) for the ``with`` block.

    ``purpose`` says what the holder does (it appears in the message a second process gets).
    ``wait``: seconds to wait for a live holder of this host to finish (``float('inf')``: as
    long as it takes) before raising :class:`LockedError` (another host's lock is not waited
    for: its holder may be gone). ``name``: the lock file's name, so one folder
    can hold several locks (one per shard). Yields the lock file's path.
    """
    if other_hosts not in ("refuse", "take over"):
        raise ValueError(f"other_hosts must be 'refuse' or 'take over', got {other_hosts!r}")
    folder = Path(folder)
    path = folder / name
    key = str(path.absolute())
    me = threading.get_ident()
    with _held_guard:
        entry = _held.get(key)
        if entry is not None and entry[0] == me:
            entry[1] += 1
            nested = True
        else:
            nested = False
    if nested:
        try:
            yield path
        finally:
            with _held_guard:
                _held[key][1] -= 1
        return
    deadline = time.monotonic() + wait
    while True:
        with _held_guard:
            entry = _held.get(key)
        if entry is not None:
            refused = f"{folder} is in use by another thread of this process", True
        else:
            refused = _try_take(folder, path, purpose, other_hosts)
        if refused is None:
            break
        why, waitable = refused
        if not waitable or time.monotonic() + poll > deadline:
            raise LockedError(why)
        time.sleep(poll)
    with _held_guard:
        _held[key] = [me, 1]
    try:
        yield path
    finally:
        with _held_guard:
            _held.pop(key, None)
        with _folder_flock(folder):
            info = holder(folder, name)
            mine = _me()
            if info is not None and info.get("pid") == mine["pid"] \
                    and info.get("host") == mine["host"]:
                with contextlib.suppress(FileNotFoundError):
                    path.unlink()
