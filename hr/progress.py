"""Progress of the library's long loops (toy study groups, sweeps, data generation, training).

:func:`bar` returns an object with the part of tqdm's interface the loops use (``update``,
``set_postfix_str``, ``write``, ``close``, a context manager). Where its lines go:

- **a side channel**, when the environment variable ``HR_PROGRESS_FILE`` names a file (as
  ``python -m hr.workbook`` sets it for the notebook's kernel): each update appends one JSON
  line (``{"desc", "done", "total", "unit", "current", "elapsed", "remaining", "final"}``, at
  most one every ``interval`` seconds and one at the end), which the runner prints on the
  terminal while the notebook runs. Nothing goes to the notebook's own output.
- otherwise **a text bar** on stderr (``tqdm.std``: no ipywidgets needed, so it also works
  and updates inside Jupyter);
- nowhere, when ``disable`` is true (``write`` too: the loops' per-step notes are silent);
  ``quiet`` is the same except that the side channel, when there is one, still gets the
  counts (training runs inside a sweep's workers report their steps this way).

Several threads may feed one bar (its methods hold a lock): :meth:`Bar.running` names each
piece of work while it runs (the toy study's training groups), and the postfix then says how many
pieces are done and which run now (``2/6 groups done; training: a; b``).

The bar counts only the work done now: ``initial`` (work already done, e.g. resumed from a
checkpoint) is shown as done but does not count towards the speed, so the remaining time is
estimated from this session's rate.
"""

from __future__ import annotations

import contextlib
import json
import os
import sys
import threading
import time

ENV = "HR_PROGRESS_FILE"
INTERVAL = 15.0  # seconds between two lines of one bar on the side channel

__all__ = ["ENV", "bar", "Bar", "note", "format_line", "format_seconds"]


def format_seconds(s: float | None) -> str:
    """``75 -> '1m15s'``, ``3725 -> '1h02m'``, ``None -> '?'``."""
    if s is None or s != s or s < 0:
        return "?"
    s = int(round(s))
    if s < 60:
        return f"{s}s"
    if s < 3600:
        return f"{s // 60}m{s % 60:02d}s"
    return f"{s // 3600}h{(s % 3600) // 60:02d}m"


def format_line(rec: dict) -> str:
    """One side-channel record as the terminal line the runner prints."""
    if "note" in rec:
        return f"{rec.get('desc') or 'note'}: {rec['note']}"
    done, total, unit = rec.get("done", 0), rec.get("total"), rec.get("unit", "")
    count = f"{_num(done)}/{_num(total)} {unit}" if total else f"{_num(done)} {unit}"
    pct = f" ({100 * done / total:.0f}%)" if total else ""
    parts = [f"{rec.get('desc', '')}: {count.strip()}{pct}"]
    if rec.get("current"):
        parts.append(str(rec["current"]))
    parts.append(f"elapsed {format_seconds(rec.get('elapsed'))}")
    if rec.get("final"):
        parts.append("done")
    elif total:
        parts.append(f"~{format_seconds(rec.get('remaining'))} left")
    return " | ".join(parts)


def _num(n) -> str:
    return f"{n:,}" if isinstance(n, int) else f"{n:,.0f}"


def _append(path: str, rec: dict) -> None:
    # One write of one line per record: lines of several processes do not interleave.
    line = json.dumps(rec, default=str) + "\n"
    try:
        fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            os.write(fd, line.encode())
        finally:
            os.close(fd)
    except OSError:
        pass  # progress is never worth failing the work for


def note(text: str, desc: str = "") -> None:
    """A one-line message for the user: to the side channel when there is one, else stderr.

    For what a loop did not have to do, e.g. ``"9 groups, all from the cache"``.
    """
    path = os.environ.get(ENV)
    if path:
        _append(path, {"desc": desc, "note": text, "t": time.time()})
    else:
        print(f"{desc}: {text}" if desc else text, file=sys.stderr)


class Bar:
    """See the module docstring; made by :func:`bar`."""

    def __init__(self, total: int | None, desc: str = "", unit: str = "it", initial: int = 0,
                 disable: bool = False, quiet: bool = False, interval: float = INTERVAL,
                 parts: int | None = None, parts_unit: str = "parts", doing: str = "running", **tqdm_kw):
        self.total, self.desc, self.unit = total, desc, unit
        self.parts, self.parts_unit, self.doing = parts, parts_unit, doing
        self.parts_done, self.now = 0, []  # pieces of work finished, and those running (names)
        self._lock = threading.RLock()
        self.n = self.initial = int(initial)
        self.current = ""
        self.t0 = time.time()
        self.interval = interval
        self._last = 0.0
        self._closed = False
        self.path = None if disable else os.environ.get(ENV) or None
        self._tqdm = None
        if not (disable or quiet) and self.path is None:
            from tqdm.std import tqdm  # only for a bar drawn on this terminal

            self._tqdm = tqdm(total=total, desc=desc, unit=unit, initial=initial, file=sys.stderr,
                              **tqdm_kw)
        self.disable = disable
        self.quiet = quiet

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _record(self, final: bool = False) -> dict:
        elapsed = time.time() - self.t0
        rate = (self.n - self.initial) / elapsed if elapsed > 0 else 0.0
        remaining = (self.total - self.n) / rate if (self.total and rate > 0) else None
        return {"desc": self.desc, "done": self.n, "total": self.total, "unit": self.unit,
                "current": self.current, "elapsed": round(elapsed, 1),
                "remaining": None if remaining is None else round(remaining, 1), "final": final,
                "t": time.time()}

    def _emit(self, force: bool = False) -> None:
        if self.path is None:
            return
        now = time.time()
        if force or now - self._last >= self.interval:
            self._last = now
            _append(self.path, self._record())

    def update(self, n: int = 1) -> None:
        with self._lock:
            self.n += n
            if self._tqdm is not None:
                self._tqdm.update(n)
            self._emit()

    def set_postfix_str(self, s: str = "", refresh: bool = True, _force: bool = True) -> None:
        """What is being done now (shown after the counts); a change is reported at once."""
        with self._lock:
            changed = s != self.current
            self.current = s
            if self._tqdm is not None:
                self._tqdm.set_postfix_str(s, refresh=refresh)
            self._emit(force=changed and _force)

    @contextlib.contextmanager
    def running(self, name: str):
        """Name one piece of the bar's work (e.g. a training group) while the block runs; on
        exit it counts as done (of ``parts``). Threads may run pieces at once."""
        with self._lock:
            self.now.append(name)
            self._show_parts()
        try:
            yield self
        finally:
            with self._lock:
                self.now.remove(name)
                self.parts_done += 1
                self._show_parts()

    def _show_parts(self) -> None:
        of = f"/{self.parts}" if self.parts is not None else ""
        self.set_postfix_str(f"{self.parts_done}{of} {self.parts_unit} done; {self.doing}: " + "; ".join(self.now))

    def set_postfix(self, **kw) -> None:
        """Figures that change at every update (e.g. a speed): shown, not reported at once."""
        self.set_postfix_str(", ".join(f"{k}={v}" for k, v in kw.items()), _force=False)

    def write(self, s: str) -> None:
        """A line for the user (nothing when disabled or quiet)."""
        if self.disable or self.quiet:
            return
        if self._tqdm is not None:
            self._tqdm.write(s, file=sys.stderr)
        else:
            _append(self.path, {"desc": self.desc, "note": s, "t": time.time()})

    def close(self) -> None:
        with self._lock:
            if self._closed:
                return
            self._closed = True
            if self._tqdm is not None:
                self._tqdm.close()
            elif self.path is not None:
                _append(self.path, self._record(final=True))


def bar(total: int | None, desc: str = "", unit: str = "it", initial: int = 0, disable: bool = False,
        quiet: bool = False, interval: float = INTERVAL, parts: int | None = None, parts_unit: str = "parts",
        doing: str = "running", **tqdm_kw) -> Bar:
    """A progress bar for a long loop (see the module docstring); ``parts``, ``parts_unit`` and
    ``doing`` word the postfix of :meth:`Bar.running` (``2/6 groups done; training: ...``)."""
    return Bar(total, desc=desc, unit=unit, initial=initial, disable=disable, quiet=quiet,
               interval=interval, parts=parts, parts_unit=parts_unit, doing=doing, **tqdm_kw)
