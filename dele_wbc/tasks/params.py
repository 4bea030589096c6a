"""Task parameters with documented ranges: the fields of a task's config dataclass.

A task's config (``DoorConfig``, ...) is a frozen dataclass whose fields are
declared with :func:`param`: each carries its default, its closed range and its
unit in the field's metadata. :func:`sample_config` draws every field uniformly
in its range,

    x_i ~ U[low_i, high_i]   (componentwise for tuple fields such as RGB colours),

from ``numpy.random.default_rng(seed)``, every field in declaration order even
when it is overridden, so overriding one field never changes the draws of the
others. :func:`check_fields` (called from the config's ``__post_init__``; it is
:mod:`dele_wbc._fields`'s, the checks every config of the project shares)
coerces each field to float (or a tuple of floats) and raises
:class:`~dele_wbc.errors.ConfigError` naming ``Class.field`` and its range.

A config that is not drawn (a monitor's thresholds) declares its fields the
same way and is overridden with :func:`override_config`: the same checks, the
same errors.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import fields, replace
from types import MappingProxyType
from typing import Any, TypeVar

import numpy as np

from .._fields import ParamRange, check_fields, check_non_negative, checked
from ..errors import ConfigError

__all__ = [
    "ParamRange",
    "check_fields",
    "check_non_negative",
    "override_config",
    "param",
    "ranges_of",
    "sample_config",
]

C = TypeVar("C")


def param(default: Any, low: Any, high: Any, unit: str, also: tuple[float, ...] = ()) -> Any:
    """A dataclass field with its default, range ``[low, high]`` and unit."""
    return checked(ParamRange(low, high, unit, also), default)


def ranges_of(cls: type) -> Mapping[str, ParamRange]:
    """Range of every :func:`param` field of ``cls``, in declaration order (read-only)."""
    return MappingProxyType(
        {f.name: f.metadata["check"] for f in fields(cls) if isinstance(f.metadata.get("check"), ParamRange)}
    )


def sample_config(cls: type[C], seed: int | None, **overrides: Any) -> C:
    """Draw every field of ``cls`` uniformly in its range; ``overrides`` replace draws.

    ``seed=None`` draws fresh entropy; a seed gives the same config on every machine.

    Raises:
        ConfigError: an override names an unknown field or lies outside its range.
    """
    ranges = ranges_of(cls)
    check_known(cls, overrides, ranges)
    for name, value in overrides.items():
        ranges[name].coerce(f"{cls.__name__}.{name}", value)
    rng = np.random.default_rng(seed)
    drawn = {name: r.sample(rng) for name, r in ranges.items()}
    drawn.update(overrides)
    return cls(**drawn)


def override_config(config: C, **overrides: Any) -> C:
    """``config`` with ``overrides`` replacing fields, checked as at construction.

    ``config`` is a frozen dataclass whose ``__post_init__`` checks its fields
    (:func:`check_fields`); the result is ``dataclasses.replace(config, **overrides)``.

    Raises:
        ConfigError: an override names an unknown field, or the config's checks
            reject a value (naming ``Class.field`` and its range).
    """
    check_known(type(config), overrides, {f.name for f in fields(config) if f.init})
    return replace(config, **overrides)


def check_known(cls: type, names: Mapping[str, Any], known: Mapping[str, Any] | set[str]) -> None:
    """Raise ConfigError naming the first of ``names`` that is not a field in ``known``."""
    for name in names:
        if name not in known:
            raise ConfigError(f"unknown {cls.__name__} field {name!r}; known fields: {sorted(known)}")
