"""Typed configs: frozen dataclasses whose defaults are the paper's, built strictly.

Every path by which settings reach the code (YAML presets, papermill parameters, command-line
``key=value`` overrides) goes through :func:`build`, so an unknown key or a value of the wrong
type stops the run at once with a message naming the key.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Mapping
from typing import Any


class ConfigError(ValueError):
    """A setting is unknown, of the wrong type, or out of range. The message names it."""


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
        import difflib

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


def parse_override(text: str) -> tuple[str, Any]:
    """``'key=value'`` -> ``(key, value)``, the value read as YAML (numbers, lists, bools)."""
    import yaml

    if "=" not in text:
        raise ConfigError(f"override {text!r} must look like key=value")
    key, raw = text.split("=", 1)
    return key.strip(), yaml.safe_load(raw)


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
