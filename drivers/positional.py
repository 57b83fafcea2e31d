"""Positional constructors of frozen, slotted dataclasses, for the hot paths (one or more per tick).

A call site passes every field by position, so it depends on the dataclass's field order:
tests/drivers/test_positional_order.py holds the order each call site builds against
``dataclasses.fields`` of every class a maker was made for (``MADE``), where a module-level
``assert`` would vanish under ``python -O``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any, TypeVar

T = TypeVar("T")

MADE: list[type] = []  # every class a maker was made for, in order (the field-order test reads it)


def positional_maker(cls: type[T]) -> Callable[..., T]:
    """A constructor of the frozen, slotted dataclass ``cls`` taking every field, in order, by
    position: the same object as ``cls(*fields)`` (no conversion, no __post_init__ to run)
    made with each slot's own setter. A frozen dataclass's __init__ sets each field through
    ``object.__setattr__``, which made it several times dearer; hot paths that build one or
    more per tick (the driver's Measurement and Health, the estimator's state, the loop's
    results) use this."""
    if not (dataclasses.is_dataclass(cls) and hasattr(cls, "__slots__")) or hasattr(cls, "__post_init__"):
        raise TypeError(f"{cls.__name__}: expected a slotted dataclass without __post_init__")
    names = [f.name for f in dataclasses.fields(cls) if f.init]
    if len(names) != len(dataclasses.fields(cls)):
        raise TypeError(f"{cls.__name__}: every field must be an __init__ field")
    namespace: dict[str, Any] = {"_new": object.__new__, "_cls": cls}
    lines = [f"def make_{cls.__name__}({', '.join(names)}):", "    obj = _new(_cls)"]
    for i, name in enumerate(names):
        namespace[f"_set{i}"] = cls.__dict__[name].__set__
        lines.append(f"    _set{i}(obj, {name})")
    lines.append("    return obj")
    exec("\n".join(lines), namespace)  # noqa: S102 - source built from the dataclass's own field names
    MADE.append(cls)
    return namespace[f"make_{cls.__name__}"]  # type: ignore[no-any-return]
