"""Configuration as dataclasses: defaults in code (the values of [Dual-task] and
[DetSMRF]), overridable from a YAML/JSON file and from ``key=value`` strings on the
command line; the values used are saved beside every output and checkpoint.

Nested dataclasses are addressed with dots: ``mrf.lam=0.7``.
"""

from __future__ import annotations

import dataclasses
import json
import os
import types
import typing
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, TypeVar

import yaml

from hybrid.errors import InputError

T = TypeVar("T")


def check_number(value: object, name: str, target_type: type, *, min_val: float | None = None,
                 max_val: float | None = None, include_boundaries: str = "both") -> int | float:
    """A numeric option, checked as the classical packages check their parameters.

    :func:`estimator_base.check_param` (same arguments, same errors): scikit-learn's
    ``check_scalar`` messages, bools and NaN/inf refused, an ``int`` or ``float`` returned.
    It loads on the first call, so that ``hybrid --help`` does not import numpy.

    Examples
    --------
    >>> import numbers
    >>> check_number(3, "votes", numbers.Integral, min_val=1)
    3
    >>> check_number(0, "votes", numbers.Integral, min_val=1)
    Traceback (most recent call last):
    ...
    ValueError: votes == 0, must be >= 1.
    """
    from estimator_base import check_param

    return check_param(value, name, target_type, min_val=min_val, max_val=max_val,
                       include_boundaries=include_boundaries)


def check_choice(value: object, name: str, options: Iterable[str]) -> str:
    """``value`` if it is one of ``options``, else an :class:`InputError` listing them.

    The one check of every string option of :mod:`hybrid` (config fields, function
    arguments), so that all of them say the same thing.

    Examples
    --------
    >>> check_choice("step", "lr_schedule", ("step", "cosine"))
    'step'
    >>> check_choice("linear", "lr_schedule", ("step", "cosine"))
    Traceback (most recent call last):
    ...
    hybrid.errors.InputError: lr_schedule must be one of step, cosine, got 'linear'
    """
    options = tuple(options)
    if value not in options:
        raise InputError(f"{name} must be one of {', '.join(map(str, options))}, got {value!r}")
    return str(value)


def config_to_dict(config: Any) -> dict:
    """A plain (JSON/YAML-ready) dict of a dataclass config, nested ones included."""
    return json.loads(json.dumps(dataclasses.asdict(config), default=str))


def config_from_dict(cls: type[T], data: Mapping[str, Any]) -> T:
    """Build ``cls`` from a (possibly partial, possibly nested) mapping.

    Unknown keys raise :class:`InputError` listing the valid ones.
    """
    if not isinstance(data, Mapping):
        raise InputError(f"{cls.__name__} config must be a mapping, got {type(data).__name__}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    hints = typing.get_type_hints(cls)
    unknown = set(data) - set(fields)
    if unknown:
        raise InputError(
            f"unknown {cls.__name__} option(s) {', '.join(sorted(unknown))}; "
            f"valid: {', '.join(fields)}"
        )
    kwargs = {}
    for key, value in data.items():
        sub = _dataclass_type(hints[key])
        if sub and isinstance(value, Mapping):
            kwargs[key] = config_from_dict(sub, value)
        elif sub and value is not None:
            options = [f.name for f in dataclasses.fields(sub)]
            raise InputError(f"{key!r} is a section of options ({', '.join(options)}), not "
                             f"a value (got {value!r}); set one of them, e.g. "
                             f"{key}.{options[0]}=...")
        elif _takes_float(hints[key]) and isinstance(value, str | int) and not isinstance(
                value, bool):
            kwargs[key] = _to_float(cls.__name__, key, value)
        else:
            kwargs[key] = value
    try:
        return cls(**kwargs)
    except (TypeError, ValueError) as exc:
        raise InputError(f"invalid {cls.__name__} config: {exc}") from None


def load_config(cls: type[T], path: str | os.PathLike | None = None,
                overrides: Iterable[str] = (), *, base: Mapping[str, Any] | None = None) -> T:
    """Defaults of ``cls``, updated by ``base`` (a partial nested mapping, e.g. fitted
    values), then by the YAML/JSON file at ``path``, then by ``key=value`` overrides
    (values parsed as YAML scalars: ``0.5``, ``true``, ``[1,2]``)."""
    data: dict = config_to_dict(cls())
    if base is not None:
        _merge(data, base, cls.__name__)
    if path is not None:
        from hybrid.fileio import check_input_file

        path = check_input_file(path, "config file")
        try:
            loaded = yaml.safe_load(path.read_text()) or {}
        except (yaml.YAMLError, UnicodeDecodeError) as exc:
            detail = " ".join(str(exc).split())
            raise InputError(f"config file {path} is not valid YAML/JSON: {detail}") from None
        if not isinstance(loaded, Mapping):
            raise InputError(f"config file {path} must hold a YAML/JSON mapping of options "
                             f"(e.g. 'mrf: {{lam: 0.7}}'), got {type(loaded).__name__} "
                             f"{str(loaded)[:40]!r}")
        try:
            _merge(data, loaded, cls.__name__)
        except InputError as exc:
            raise InputError(f"config file {path}: {exc}") from None
    for item in overrides:
        key, sep, raw = item.partition("=")
        if not sep:
            raise InputError(f"override {item!r} must look like key=value (e.g. mrf.lam=0.7)")
        node = data
        *parents, leaf = key.strip().split(".")
        for part in parents:
            if not isinstance(node.get(part), dict):
                raise InputError(f"override {item!r}: {part!r} is not a config section")
            node = node[part]
        if leaf not in node:
            raise InputError(f"override {item!r}: unknown option {leaf!r}; valid: {', '.join(node)}")
        node[leaf] = yaml.safe_load(raw)
    return config_from_dict(cls, data)


def save_config(config: Any, path: str | os.PathLike) -> Path:
    """Write the config used, as YAML, atomically."""
    from hybrid.fileio import write_atomic

    text = yaml.safe_dump(config_to_dict(config), sort_keys=False)
    return write_atomic(path, lambda p: p.write_text(text))


def _merge(base: dict, update: Mapping, where: str) -> None:
    if not isinstance(update, Mapping):
        raise InputError(f"config for {where} must be a mapping, got {update!r}")
    for key, value in update.items():
        if key not in base:
            raise InputError(f"unknown option {key!r} in {where}; valid: {', '.join(base)}")
        if isinstance(base[key], dict) and isinstance(value, Mapping):
            _merge(base[key], value, f"{where}.{key}")
        else:
            base[key] = value


def _takes_float(hint: Any) -> bool:
    # ``float`` or ``float | None``
    if isinstance(hint, types.UnionType) or typing.get_origin(hint) is typing.Union:
        return {a for a in typing.get_args(hint) if a is not type(None)} == {float}
    return hint is float


def _to_float(where: str, key: str, value: str | int) -> float:
    # YAML 1.1 reads "5e-4" (no dot) as a string: accept it for a float option
    try:
        return float(value)
    except ValueError:
        raise InputError(f"invalid {where} config: {key} must be a number, got {value!r}") from None


def _dataclass_type(hint: Any) -> type | None:
    if dataclasses.is_dataclass(hint):
        return hint
    if isinstance(hint, types.UnionType) or typing.get_origin(hint) is typing.Union:
        for arg in typing.get_args(hint):
            if dataclasses.is_dataclass(arg):
                return arg
    return None
