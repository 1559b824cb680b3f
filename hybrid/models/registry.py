"""One registry of models, built from configs with a ``"type"`` key (Pointcept style).

>>> from hybrid.models.registry import MODELS
>>> sorted(MODELS)  # doctest: +SKIP
['dual_task_pointnet2', 'pointnet2_cls_msg', ...]
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

MODELS: dict[str, Callable[..., Any]] = {}


def register_model(name: str) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """Class decorator adding a model constructor under ``name``."""
    def decorate(cls: Callable[..., Any]) -> Callable[..., Any]:
        if name in MODELS:
            raise ValueError(f"model type {name!r} is registered twice")
        MODELS[name] = cls
        return cls
    return decorate


def build_model(config: Mapping[str, Any]) -> Any:
    """Build a model from ``{"type": name, **kwargs}``; an unknown type lists the known ones."""
    import hybrid.models  # noqa: F401  (registers the model zoo)

    if "type" not in config:
        raise ValueError(f"model config needs a 'type' key; known types: {', '.join(sorted(MODELS))}")
    kwargs = dict(config)
    name = kwargs.pop("type")
    if name not in MODELS:
        raise ValueError(f"unknown model type {name!r}; known types: {', '.join(sorted(MODELS))}")
    return MODELS[name](**kwargs)
