"""Typed configs: frozen dataclasses whose defaults are the paper's, built strictly.

Every path by which settings reach the code (YAML presets, papermill parameters, command-line
``key=value`` overrides) goes through :func:`build`, so an unknown key or a value of the wrong
type stops the run at once with a message naming the key.
"""

from __future__ import annotations

import _thread
import dataclasses
import difflib
import functools
import math
import re
import signal
import sys
import threading
import types
import typing
from collections.abc import Collection, Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml


class ConfigError(ValueError):
    """A setting is unknown, of the wrong type, or out of range, or a file or folder the user
    named cannot be used. The message names it. Every entry point reports it as one line
    ``error: <message>`` with exit status 2."""


def os_error(e: OSError, doing: str) -> ConfigError:
    """An OS error met while ``doing`` something with the user's files (a read-only folder, a
    full disk, a missing file) as a :class:`ConfigError` that says what failed and where:
    ``cannot write results/toy_horizon: permission denied (/abs/path)``."""
    why = (e.strerror or str(e) or type(e).__name__).lower()
    where = e.filename if e.filename is not None else None
    if getattr(e, "filename2", None):
        where = f"{where} -> {e.filename2}"
    return ConfigError(f"cannot {doing}: {why}" + (f" ({where})" if where else ""))


def exit_status(e: BaseException, doing: str, interrupted: str, known: tuple = ()) -> int:
    """What an entry point does with an error that stopped it: print one line ``error: ...``
    to stderr and return the exit status, 2 for a :class:`ConfigError`, one of ``known`` or
    an :class:`OSError` (met while ``doing``), 130 for Ctrl-C (the line is ``interrupted``);
    anything else (a bug) is raised again, with its traceback."""

    if isinstance(e, KeyboardInterrupt):
        line, code = interrupted, 130
    elif isinstance(e, (ConfigError, *known)):
        line, code = str(e), 2
    elif isinstance(e, OSError):
        line, code = str(os_error(e, doing)), 2
    else:
        raise e
    print(f"error: {line}", file=sys.stderr)
    return code


class Interrupts:
    """Ctrl-C for a command line, never lost: ``with Interrupts() as ctrl_c:`` around its work,
    then ``ctrl_c.seen`` says whether a SIGINT came, whatever the exception it ended as.

    Python raises ``KeyboardInterrupt`` wherever the main thread is when SIGINT arrives, and
    two places lose it: a garbage-collector callback (JAX registers one, which runs at every
    collection) or a ``__del__`` method, where Python prints "Exception ignored" and goes on;
    and the import of a compiled extension, which turns it into an ``ImportError`` (numpy's
    ``import_array()`` prints the interrupt's traceback first, through :data:`sys.excepthook`).
    The first is delivered again (:data:`sys.unraisablehook`: the main thread is interrupted
    once more, a moment later, out of that callback), the second is recognised by ``seen`` and
    its printed traceback dropped. Where SIGINT is ignored (a background job of a
    non-interactive shell: the shell's choice), it stays ignored."""

    def __init__(self):
        self.seen = False
        self._saved = None
        self._done = False
        self._again = None

    def __enter__(self):
        self._saved = (signal.getsignal(signal.SIGINT), sys.unraisablehook, sys.excepthook)
        # Signal handlers belong to the main thread (a command line called from another
        # thread keeps Python's behaviour).
        if self._saved[0] is signal.default_int_handler and threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, self._on_sigint)
            sys.unraisablehook = self._on_unraisable
            sys.excepthook = self._on_excepthook
        return self

    def __exit__(self, *exc):
        # The command has ended (and said so): an interrupt still to be delivered again is
        # dropped, here, before Python's handler is back.
        self._done = True
        if self._again is not None:
            self._again.cancel()
            self._again.join()
        handler, hook, excepthook = self._saved
        if signal.getsignal(signal.SIGINT) == self._on_sigint:  # a bound method: equal, not identical
            signal.signal(signal.SIGINT, handler)
        if sys.unraisablehook == self._on_unraisable:
            sys.unraisablehook = hook
        if sys.excepthook == self._on_excepthook:
            sys.excepthook = excepthook
        return False

    def _on_sigint(self, signum, frame):
        if self._done:
            return
        self.seen = True
        raise KeyboardInterrupt

    def _interrupt_again(self) -> None:
        if not self._done:
            _thread.interrupt_main()

    def _on_unraisable(self, unraisable) -> None:
        if unraisable.exc_type is KeyboardInterrupt:
            # Raised again in the main thread in a moment, out of this hook and the callback
            # (raised in the hook, it would be lost the same way).
            if not self._done:
                self._again = threading.Timer(0.05, self._interrupt_again)
                self._again.daemon = True
                self._again.start()
            return
        self._saved[1](unraisable)

    def _on_excepthook(self, exc_type, exc, tb) -> None:
        # Inside the command nothing reaches this hook but a compiled extension's PyErr_Print:
        # numpy's import_array() prints the error that stopped numpy's import (our interrupt,
        # a traceback) before raising ImportError, which the command reports in one line.
        if self.seen and issubclass(exc_type, KeyboardInterrupt):
            return
        self._saved[2](exc_type, exc, tb)


def catches_interrupts(main):
    """A command line's ``main`` run inside :class:`Interrupts`: a Ctrl-C that a library would
    lose is delivered again."""

    @functools.wraps(main)
    def wrapped(*args, **kwargs):
        with Interrupts():
            return main(*args, **kwargs)

    return wrapped


_NAME_CHARS = set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_+-.")


def require_name(value: Any, name: str) -> str:
    """A folder name taken from user input (a preset, a notebook): a non-empty string of
    letters, digits and ``_ + - .`` that does not start with ``.`` or ``-``, so it can never be
    a path (no separator, not ``.`` or ``..``) nor one of the hidden temporary folders the
    writers make beside it."""
    text = value if isinstance(value, str) else None
    ok = bool(text) and set(text) <= _NAME_CHARS and text[0] not in ".-" and len(text) <= 100
    got = "nothing" if value in (None, "") else repr(value)
    require(ok, name, "must be a folder name (letters, digits, '_', '+', '-', '.'; not starting "
            f"with '.' or '-'; no '/'), got {got}")
    return text


def _coerce(name: str, value: Any, tp: Any) -> Any:
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if tp is Any:
        return value
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _coerce(name, value, arg)
            except ConfigError as e:
                errors.append(str(e))
        raise ConfigError(errors[0] if errors else f"{name}: bad value {value!r}")
    if origin is tuple:
        if not isinstance(value, list | tuple):
            raise ConfigError(f"parameter '{name}' must be a list, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(f"{name}[{i}]", v, args[0]) for i, v in enumerate(value))
        if len(args) != len(value):
            raise ConfigError(f"parameter '{name}' must have {len(args)} entries, got {value!r}")
        return tuple(_coerce(f"{name}[{i}]", v, a) for i, (v, a) in enumerate(zip(value, args)))
    if origin is typing.Literal:
        if value not in args:
            raise ConfigError(f"parameter '{name}' must be one of {list(args)}, got {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"parameter '{name}' must be true or false, got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                return int(value)
            raise ConfigError(f"parameter '{name}' must be an integer, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"parameter '{name}' must be a number, got {value!r}")
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"parameter '{name}' must be a string, got {value!r}")
        return value
    if dataclasses.is_dataclass(tp):
        if isinstance(value, tp):
            return value
        if not isinstance(value, Mapping):
            raise ConfigError(f"parameter '{name}' must be a mapping, got {value!r}")
        return build(tp, value, prefix=f"{name}.")
    return value


def build(cls: type, values: Mapping[str, Any] | None = None, prefix: str = "", **overrides):
    """Make ``cls`` (a dataclass) from ``values``; reject unknown keys and mistyped values.

    The message of the error names the offending key, and suggests the closest known key
    for a likely typo. A NaN or infinite number is refused wherever it appears (no setting
    means anything by it). ``cls.validate()`` runs afterwards when the class defines it.
    """
    merged = dict(values or {})
    merged.update(overrides)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    hints = typing.get_type_hints(cls)
    unknown = [k for k in merged if k not in fields]
    if unknown:
        msgs = []
        for k in unknown:
            close = difflib.get_close_matches(k, list(fields), n=1)
            hint = f" (did you mean '{prefix}{close[0]}'?)" if close else ""
            msgs.append(f"'{prefix}{k}'{hint}")
        raise ConfigError(
            f"unknown parameter {', '.join(msgs)} for {cls.__name__}; "
            f"known: {', '.join(prefix + f for f in fields)}"
        )
    kwargs = {k: _coerce(prefix + k, v, hints[k]) for k, v in merged.items()}
    for k, v in kwargs.items():
        require_finite(v, prefix + k)
    obj = cls(**kwargs)
    if hasattr(obj, "validate"):
        obj.validate()
    return obj


@functools.lru_cache(maxsize=1)
def _unique_key_loader():
    class UniqueKeyLoader(yaml.SafeLoader):
        """``yaml.safe_load`` that refuses a mapping with the same key twice (plain YAML keeps
        the last one without a word)."""

        def construct_mapping(self, node, deep=False):
            seen: dict = {}
            for key_node, _ in node.value:
                key = self.construct_object(key_node, deep=True)
                try:
                    first = seen.setdefault(key, key_node.start_mark.line + 1)
                except TypeError:  # an unhashable key: the base class says so
                    continue
                if first != key_node.start_mark.line + 1:
                    raise ConfigError(f"duplicate key {key!r} at line {key_node.start_mark.line + 1}"
                                      f" (first at line {first})")
            return super().construct_mapping(node, deep)

    return UniqueKeyLoader


def read_yaml(path, what: str = "setting") -> dict:
    """A YAML file holding a mapping of ``what: value``, strictly: a missing file or a folder,
    malformed YAML (with its line and column) and a duplicated key (with both lines) raise
    :class:`ConfigError` naming the file."""


    path = Path(path)
    if path.is_dir():
        raise ConfigError(f"{path} is a folder, not a YAML file")
    if not path.is_file():
        raise ConfigError(f"{path} does not exist")
    try:
        values = yaml.load(path.read_text(), Loader=_unique_key_loader())  # noqa: S506 (a SafeLoader)
    except ConfigError as e:
        raise ConfigError(f"{path}: {e}") from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(e, "problem", None) or str(e).splitlines()[0]
        raise ConfigError(f"{path}: malformed YAML{where}: {problem}") from None
    except (OSError, UnicodeDecodeError) as e:
        raise ConfigError(f"{path}: cannot be read ({e})") from None
    values = values or {}
    if not isinstance(values, dict):
        raise ConfigError(f"{path} must hold a mapping of {what}: value")
    return values


def yaml_lines(path) -> dict[str, int]:
    """``{key: line}`` of the mappings in a YAML file, nested keys dotted (``agent_config.alpha``);
    empty where the file cannot be read or parsed."""


    try:
        root = yaml.compose(Path(path).read_text(), Loader=yaml.SafeLoader)
    except (OSError, UnicodeDecodeError, yaml.YAMLError):
        return {}
    lines: dict[str, int] = {}

    def walk(node, prefix):
        if isinstance(node, yaml.MappingNode):
            for key, value in node.value:
                if isinstance(key, yaml.ScalarNode):
                    lines.setdefault(prefix + key.value, key.start_mark.line + 1)
                    walk(value, f"{prefix}{key.value}.")

    walk(root, "")
    return lines


_PARAMETER_NAMED = re.compile(r"parameter '([^']+)'")


def naming_file(message: str, path, given: Collection[str] = (), prefixes: Sequence[str] = ("",),
                shown: str | None = None) -> str:
    """``message`` (a :class:`ConfigError`'s, naming ``parameter 'x'``) with the YAML file
    ``path`` and the line of ``x`` in front when the value came from that file:
    ``run.yaml, line 3: parameter 'agent_config' must be a mapping ...``. Unchanged when ``x``
    is not in the file or was set again elsewhere (``given``: the keys set on the command
    line, dotted as in :func:`yaml_lines`). ``x`` is looked up under each of ``prefixes`` (a
    setting named without its section, e.g. ``agent_config.``), then its enclosing keys
    (``data.seed`` is in the file's ``data:``). ``shown``: how the message names the file
    (default: ``path``)."""
    found = _PARAMETER_NAMED.search(message)
    if not found:
        return message
    parts = re.sub(r"\[\d+\]", "", found.group(1)).split(".")
    lines = yaml_lines(path)
    for prefix in prefixes:
        for k in range(len(parts), 0, -1):
            key = prefix + ".".join(parts[:k])
            if key in lines:
                return message if key in given else f"{shown or path}, line {lines[key]}: {message}"
    return message


def parse_override(text: str) -> tuple[str, Any]:
    """``'key=value'`` -> ``(key, value)``, the value read as YAML (numbers, lists, bools)."""

    if "=" not in text:
        raise ConfigError(f"override {text!r} must look like key=value")
    key, raw = text.split("=", 1)
    try:
        return key.strip(), yaml.load(raw, Loader=_unique_key_loader())  # noqa: S506 (a SafeLoader)
    except yaml.YAMLError as e:
        raise ConfigError(f"override {text!r}: malformed value ({getattr(e, 'problem', None) or e})") from None


def require(cond: bool, name: str, message: str) -> None:
    """Raise a :class:`ConfigError` naming ``name`` unless ``cond`` holds."""
    if not cond:
        raise ConfigError(f"parameter '{name}' {message}")


def require_finite(value: Any, name: str) -> None:
    """Refuse a NaN or infinite float in ``value`` (a number, or lists / tuples / mappings of
    them), naming the setting."""
    if isinstance(value, float) and not math.isfinite(value):
        raise ConfigError(f"parameter '{name}' must be a finite number, got {value}")
    if isinstance(value, list | tuple):
        for i, v in enumerate(value):
            require_finite(v, f"{name}[{i}]")
    elif isinstance(value, Mapping):
        for k, v in value.items():
            require_finite(v, f"{name}.{k}")


SEED_LIMIT = 2**32


def require_seed(value: int | None, name: str = "seed") -> None:
    """Seeds are unsigned 32-bit integers (``jax.random.PRNGKey`` and NumPy's generators
    would silently wrap anything else): refuse values outside ``[0, 2^32)``."""
    require(value is None or 0 <= value < SEED_LIMIT, name,
            f"must be in [0, 2^32) = [0, {SEED_LIMIT - 1}], got {value}")


def to_dict(cfg) -> dict:
    return dataclasses.asdict(cfg)


# Settings added to the configs after runs were first made, with the value that reproduces the
# earlier behaviour: at that value a setting is left out of a run's identity, so runs finished
# (and archived in git) before it existed keep their ids. When you add a config field whose
# default changes nothing, list it here; never change the default of a field listed here. Read by the sweep
# (hr.sweep.runs: run identity) and by the training loop (hr.train: an older run folder resumes).
NEUTRAL_SETTINGS: dict[str, dict] = {
    "agent_config": {
        # SHARSA options of the ablations (notebooks/sharsa_ablations.ipynb).
        "value_learning": "sarsa", "value_expectile": 0.7, "high_extraction": "rejection",
        "high_alpha": 1.0,
    },
    "train": {"eval_from": 1, "eval_at": []},
}


# The training loop's schedule of logs (pure, no JAX): hr.train writes it, and what checks or
# describes a run's logs without training (the sweep's verify_run and extension check, a study
# config's validate and scope) reads it here.


def evaluation_steps(steps: int, eval_interval: int, eval_from: int = 1,
                     eval_at: Sequence[int] = ()) -> list[int]:
    """The steps a run of ``steps`` steps evaluates at (its ``eval.csv`` rows), in order: step 1
    when ``eval_from <= 1``, every ``eval_interval`` steps from ``eval_from`` on (none when
    ``eval_interval`` is 0), and the steps of ``eval_at``; what :func:`hr.train.train` does."""
    evals = [int(s) for s in eval_at if 1 <= int(s) <= steps]
    if eval_interval > 0:
        first = max(eval_from, 2)
        start = -(-first // eval_interval) * eval_interval
        evals += ([1] if eval_from <= 1 and steps >= 1 else []) + list(range(start, steps + 1, eval_interval))
    return sorted(set(evals))


def logged_steps(steps: int, log_interval: int, eval_interval: int, eval_from: int = 1,
                 eval_at: Sequence[int] = ()) -> tuple[list[int], list[int]]:
    """The steps of the rows a finished run's ``train.csv`` and ``eval.csv`` hold, from its
    settings (what :func:`hr.train.train` writes: every ``log_interval`` and the last step; the
    evaluations of :func:`evaluation_steps`), so a finished run's logs can be checked."""
    train_steps = list(range(log_interval, steps + 1, log_interval))
    if not train_steps or train_steps[-1] != steps:
        train_steps.append(steps)
    return train_steps, evaluation_steps(steps, eval_interval, eval_from, eval_at)
