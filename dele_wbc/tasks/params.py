"""Task parameters with documented ranges: the fields of a task's config dataclass.

A task's config (``DoorConfig``, ...) is a frozen dataclass whose fields are
declared with :func:`param`: each carries its default, its closed range and its
unit in the field's metadata. :func:`sample_config` draws every field uniformly
in its range,

    x_i ~ U[low_i, high_i]   (componentwise for tuple fields such as RGB colours),

from ``numpy.random.default_rng(seed)``, every field in declaration order even
when it is overridden, so overriding one field never changes the draws of the
others. :func:`check_fields` (called from the config's ``__post_init__``)
coerces each field to float (or a tuple of floats) and raises
:class:`~dele_wbc.errors.ConfigError` naming ``Class.field`` and its range.

A config that is not drawn (a monitor's thresholds) declares its fields the
same way and is overridden with :func:`override_config`: the same checks, the
same errors.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from types import MappingProxyType
from typing import Any, TypeVar

import numpy as np

from ..errors import ConfigError

__all__ = ["ParamRange", "check_fields", "override_config", "param", "ranges_of", "sample_config"]

C = TypeVar("C")


@dataclass(frozen=True)
class ParamRange:
    """The closed range ``[low, high]`` of one config field.

    For a tuple field (a colour), ``low`` and ``high`` are tuples and the range
    holds componentwise. ``also`` lists values accepted outside the range but
    never drawn (the door without a closer: ``closer_torque = closer_rate = 0``).
    """

    low: float | tuple[float, ...]
    high: float | tuple[float, ...]
    unit: str
    also: tuple[float, ...] = ()

    def contains(self, value: float | tuple[float, ...]) -> bool:
        lo, hi, v = np.atleast_1d(self.low), np.atleast_1d(self.high), np.atleast_1d(value)
        if v.shape != lo.shape or not np.all(np.isfinite(v)):
            return False
        if v.size == 1 and float(v[0]) in self.also:
            return True
        return bool(np.all((lo <= v) & (v <= hi)))

    def sample(self, rng: np.random.Generator) -> float | tuple[float, ...]:
        if isinstance(self.low, tuple):
            return tuple(float(x) for x in rng.uniform(self.low, self.high))
        return float(rng.uniform(self.low, self.high))

    def __str__(self) -> str:
        extra = "".join(f" or {v}" for v in self.also)
        return f"[{self.low}, {self.high}]{extra} {self.unit}"


def param(default: Any, low: Any, high: Any, unit: str, also: tuple[float, ...] = ()) -> Any:
    """A dataclass field with its default, range ``[low, high]`` and unit."""
    return field(default=default, metadata={"range": ParamRange(low, high, unit, also)})


def ranges_of(cls: type) -> Mapping[str, ParamRange]:
    """Range of every :func:`param` field of ``cls``, in declaration order (read-only)."""
    return MappingProxyType({f.name: f.metadata["range"] for f in fields(cls) if "range" in f.metadata})


def coerce(cls_name: str, name: str, r: ParamRange, value: Any) -> float | tuple[float, ...]:
    """``value`` as a float (or a tuple of floats for a tuple range), else ConfigError."""
    try:
        if isinstance(r.low, tuple):
            return tuple(float(x) for x in value)
        if isinstance(value, (bool, np.bool_)):
            raise TypeError("bool is not a number")
        return float(value)
    except (TypeError, ValueError) as exc:
        kind = f"{len(r.low)} numbers" if isinstance(r.low, tuple) else "a number"
        raise ConfigError(f"{cls_name}.{name} = {value!r} is not {kind}") from exc


def check(cls_name: str, name: str, r: ParamRange, value: float | tuple[float, ...]) -> None:
    """Raise ConfigError unless ``value`` lies in ``r``."""
    if not r.contains(value):
        raise ConfigError(f"{cls_name}.{name} = {value} is outside its range {r}")


def check_fields(obj: Any) -> None:
    """Coerce and range-check every :func:`param` field of the frozen dataclass ``obj``
    (call it from ``__post_init__``)."""
    cls_name = type(obj).__name__
    for name, r in ranges_of(type(obj)).items():
        value = coerce(cls_name, name, r, getattr(obj, name))
        check(cls_name, name, r, value)
        object.__setattr__(obj, name, value)


def check_non_negative(obj: Any) -> None:
    """Raise ConfigError unless every field of the frozen dataclass ``obj`` is a finite
    number >= 0 (not a bool); store each as a float (call it from ``__post_init__``)."""
    for f in fields(obj):
        value = getattr(obj, f.name)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value) or value < 0:
            raise ConfigError(f"{type(obj).__name__}.{f.name} = {value!r} must be a finite number >= 0")
        object.__setattr__(obj, f.name, float(value))


def sample_config(cls: type[C], seed: int | None, **overrides: Any) -> C:
    """Draw every field of ``cls`` uniformly in its range; ``overrides`` replace draws.

    ``seed=None`` draws fresh entropy; a seed gives the same config on every machine.

    Raises:
        ConfigError: an override names an unknown field or lies outside its range.
    """
    ranges = ranges_of(cls)
    check_known(cls, overrides, ranges)
    for name, value in overrides.items():
        check(cls.__name__, name, ranges[name], coerce(cls.__name__, name, ranges[name], value))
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
