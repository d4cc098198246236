"""Pickling of frozen data objects that hold read-only mappings (private).

``types.MappingProxyType`` cannot be pickled, so a frozen dataclass holding
one (an FRF's ``metadata``, a recording's ``channels``) would fail in
``multiprocessing`` or ``pickle.dump``. :func:`reduce_through_init` rebuilds
such an object through its constructor from its init fields (mappings as
plain dicts), so the copy is validated and frozen like the original.
"""

from __future__ import annotations

from dataclasses import fields
from types import MappingProxyType
from typing import Any

__all__: list[str] = []


def _rebuild(cls: type, kwargs: dict[str, Any]) -> Any:
    return cls(**kwargs)


def reduce_through_init(obj: Any) -> tuple[Any, tuple[type, dict[str, Any]]]:
    """``__reduce__`` for frozen dataclasses: call the constructor again with the init fields."""
    kwargs = {}
    for f in fields(obj):
        if not f.init:
            continue
        value = getattr(obj, f.name)
        kwargs[f.name] = dict(value) if isinstance(value, MappingProxyType) else value
    return _rebuild, (type(obj), kwargs)
