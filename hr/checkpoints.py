"""Agent checkpoints with ``orbax-checkpoint``.

A checkpoint holds the agent's leaves (:meth:`hr.agents.base.Agent.state`: parameters,
target parameters, optimizer state, random key, step) plus a small JSON of loop state. The
static part of an agent (networks, config) is rebuilt from the config, so restoring needs a
*template* agent made with the same config and example batch; the arrays then replace its
leaves exactly (bit for bit).

Orbax writes each step to a temporary folder and renames it when complete, so a run killed
while saving leaves the previous checkpoint intact.
"""

from __future__ import annotations

import atexit
import contextlib
import errno
import gc
import os
import shutil
import sys
import tempfile
import threading
import traceback
import warnings
from pathlib import Path

import jax
import numpy as np
import orbax.checkpoint as ocp

# How orbax (through tensorstore) reports the OS errors of a failed write.
_WRITE_ERRORS = ((errno.ENOSPC, ("No space left on device", "os_error_code='28'")),
                 (errno.EACCES, ("Permission denied", "os_error_code='13'")),
                 (errno.EROFS, ("Read-only file system", "os_error_code='30'")))


def write_failure(e: BaseException, path: Path) -> OSError | None:
    """The OS error behind a failed checkpoint write (``e`` itself when it is one), as an
    :class:`OSError` with its errno and ``path``; None when ``e`` is not an OS error."""
    if isinstance(e, OSError):
        return e
    text = str(e)
    for code, marks in _WRITE_ERRORS:
        if any(m in text for m in marks):
            return OSError(code, os.strerror(code), str(path))
    return None


class _Held:
    discard = False


# File descriptor 2 is the process's: threads saving at once (the toy study's training groups)
# take turns, or one would restore the other's temporary file as stderr.
_STDERR_LOCK = threading.RLock()


@contextlib.contextmanager
def _held_stderr():
    """Hold what is written to file descriptor 2 (by Python, absl or C++ threads) for the
    block, and write it out afterwards unless the block set ``discard``."""
    with _STDERR_LOCK:
        with _hold_stderr() as held:
            yield held


@contextlib.contextmanager
def _hold_stderr():
    held = _Held()
    try:
        buf = tempfile.TemporaryFile()
        saved = os.dup(2)
    except OSError:  # nowhere to hold it (a full /tmp): let it through
        yield held
        return
    sys.stderr.flush()
    os.dup2(buf.fileno(), 2)
    try:
        yield held
    finally:
        sys.stderr.flush()
        os.dup2(saved, 2)
        os.close(saved)
        if not held.discard:
            buf.seek(0)
            text = buf.read()
            if text:
                os.write(2, text)
        buf.close()


def _is_closed_loop_wakeup(unraisable) -> bool:
    """Whether an unraisable exception is a tensorstore write finishing after the asyncio loop
    that awaited it was closed: what a failed save's other writes report, one traceback each,
    whenever they end (during the save, or later, at exit)."""
    exc = unraisable.exc_value
    if not (isinstance(exc, RuntimeError) and str(exc) == "Event loop is closed"):
        return False
    frames = traceback.extract_tb(exc.__traceback__)
    return bool(frames) and frames[-1].filename.endswith(os.path.join("asyncio", "base_events.py"))


def _quiet_closed_loop_wakeups() -> None:
    """From a failed save on, the late wake-ups of its writes (:func:`_is_closed_loop_wakeup`)
    are dropped; every other unraisable exception still goes to the hook that was there. Its
    write coroutines never awaited, in reference cycles with the error, are collected at exit
    (before the warning filters are gone) under a filter, so that Python does not warn of each."""
    previous = sys.unraisablehook
    if getattr(previous, "_hr_quiet", False):
        return
    warnings.filterwarnings("ignore", message="coroutine .* was never awaited", category=RuntimeWarning)
    atexit.register(gc.collect)

    def hook(unraisable):
        if not _is_closed_loop_wakeup(unraisable):
            previous(unraisable)

    hook._hr_quiet = True
    sys.unraisablehook = hook


def _abstract(tree):
    return jax.tree_util.tree_map(ocp.utils.to_shape_dtype_struct, tree)


def save_agent(directory: str | os.PathLike, agent) -> Path:
    """Write ``agent``'s state to ``directory`` (which must not exist yet)."""
    directory = Path(directory).absolute()
    with ocp.StandardCheckpointer() as ckpt:
        ckpt.save(directory, agent.state())
        ckpt.wait_until_finished()
    return directory


def restore_agent(directory: str | os.PathLike, template):
    """``template`` with its state replaced by the one saved in ``directory``."""
    directory = Path(directory).absolute()
    with ocp.StandardCheckpointer() as ckpt:
        state = ckpt.restore(directory, _abstract(template.state()))
    return template.with_state(state)


class Manager:
    """Step-numbered checkpoints of a training run: agent state + loop state (JSON).

    ``save(step, agent, loop_state)`` keeps the newest ``max_to_keep``; ``latest_step()`` is
    the newest *complete* checkpoint (None when there is none); ``restore(step, template)``
    returns ``(agent, loop_state)``.
    """

    def __init__(self, directory: str | os.PathLike, max_to_keep: int = 2):
        self.directory = Path(directory).absolute()
        options = ocp.CheckpointManagerOptions(max_to_keep=max_to_keep, create=True,
                                               enable_async_checkpointing=False)
        self._mgr = ocp.CheckpointManager(self.directory, options=options,
                                          item_names=("agent", "loop"))
        self._failed: set[int] = set()  # steps whose save failed (their folders are removed)

    def latest_step(self) -> int | None:
        self._mgr.reload()
        return self._mgr.latest_step()

    def save(self, step: int, agent, loop_state: dict) -> None:
        """Save ``step``. A write that fails (a full disk, a read-only folder) leaves no partial
        checkpoint folder behind and raises an :class:`OSError` naming the folder (orbax's own
        report is hundreds of lines of ``RESOURCE_EXHAUSTED`` traces from its writer threads,
        which are held back here and shown only when the failure is not an OS error)."""
        with _held_stderr() as held:
            try:
                self._mgr.save(step, args=ocp.args.Composite(
                    agent=ocp.args.StandardSave(agent.state()),
                    loop=ocp.args.JsonSave(loop_state),
                ))
                self._mgr.wait_until_finished()
            except Exception as e:
                self._failed.add(step)
                _quiet_closed_loop_wakeups()
                with contextlib.suppress(Exception):  # its writer threads may still be at work
                    self._mgr.wait_until_finished()
                self._remove_partial()
                failure = write_failure(e, self.directory / str(step))
                if failure is None:
                    raise
                held.discard = True
                raise failure from None

    def restore(self, step: int, template):
        out = self._mgr.restore(step, args=ocp.args.Composite(
            agent=ocp.args.StandardRestore(_abstract(template.state())),
            loop=ocp.args.JsonRestore(),
        ))
        return template.with_state(out["agent"]), dict(out["loop"])

    def unreadable(self, step: int) -> str | None:
        """Why the checkpoint of ``step`` cannot be restored (None: it can): both of its items are
        read in full (no template needed), so a folder that has the step's name but lost files
        or holds damaged ones is found before a run resumes from it."""
        with _held_stderr() as held:
            try:
                self._mgr.restore(step, args=ocp.args.Composite(
                    agent=ocp.args.StandardRestore(), loop=ocp.args.JsonRestore()))
            except Exception as e:  # noqa: BLE001 - what orbax raises for damage is not one type
                held.discard = True
                first = (str(e).strip().splitlines() or [""])[0][:200]
                return f"{type(e).__name__}: {first}" if first else type(e).__name__
        return None

    def raw_state(self, step: int):
        """The saved agent state of ``step`` as plain arrays (no template needed)."""
        return self._mgr.restore(step, args=ocp.args.Composite(
            agent=ocp.args.StandardRestore()))["agent"]

    def _remove_partial(self) -> None:
        for step in self._failed:
            for tmp in self.directory.glob(f"{step}.orbax-checkpoint-tmp*"):
                shutil.rmtree(tmp, ignore_errors=True)

    def close(self) -> None:
        with _held_stderr() as held:
            try:
                self._mgr.close()
            finally:
                # A failed save's threads are done now: what they wrote last goes too.
                held.discard = bool(self._failed)
                self._remove_partial()


def latest_step(directory: str | os.PathLike) -> int | None:
    """The newest complete checkpoint in ``directory`` (:meth:`Manager.latest_step`); None when
    there is none or no such folder (which is not made)."""
    if not Path(directory).is_dir():
        return None
    mgr = Manager(directory)
    try:
        return mgr.latest_step()
    finally:
        mgr.close()


def unreadable(directory: str | os.PathLike, step: int) -> str | None:
    """Why ``directory`` holds no restorable checkpoint of ``step`` (None: it does): it must be
    the newest complete one (:func:`latest_step`) and read in full (:meth:`Manager.unreadable`)."""
    latest = latest_step(directory)
    if latest != step:
        return f"its newest checkpoint is of step {latest}" if latest is not None else "it has no checkpoint"
    mgr = Manager(directory)
    try:
        return mgr.unreadable(step)
    finally:
        mgr.close()


def same_state(a, b) -> bool:
    """Whether two agents' states are bitwise equal (for tests and resume checks)."""
    la, lb = jax.tree_util.tree_leaves(a.state()), jax.tree_util.tree_leaves(b.state())
    return len(la) == len(lb) and all(
        np.array_equal(np.asarray(x), np.asarray(y)) for x, y in zip(la, lb)
    )
