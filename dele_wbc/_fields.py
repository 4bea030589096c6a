"""Checked fields: the one way the project's configs validate their values.

A config is a frozen dataclass whose fields carry a *rule* in their metadata
(:func:`checked`; a task's sampled parameters use :func:`dele_wbc.tasks.params.param`,
whose :class:`ParamRange` is a rule too) and whose ``__post_init__`` calls
:func:`check_fields`. A rule turns a value into its canonical type (float, int,
bool, tuple, dict, an enum member) or raises :class:`~dele_wbc.errors.ConfigError`
naming the field, the value and what is allowed::

    Class.field = value is not <kind>
    Class.field = value is outside its range <range>
    Class.field = value is not one of <choices>

Numbers: Python and NumPy integers and floats are numbers, a bool is not. A
:class:`Real` is stored as a float (an int given to a float field keeps its
value); NaN lies in no range, and an infinite value only in a range that allows
it (``allow_inf``). An :class:`Integer` is stored as an int; a float is not one.

Arguments that are not dataclass fields (a constructor's keywords) are checked
the same way with :func:`check_value`. Checks between fields (``low < high``)
stay in the config's ``__post_init__`` and raise with :func:`fail`.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Mapping
from dataclasses import MISSING, dataclass, field, fields
from enum import Enum
from typing import Any, Protocol

import numpy as np

from .errors import ConfigError

__all__ = [
    "Choice",
    "Flag",
    "InstanceOf",
    "Integer",
    "MappingOf",
    "OrNone",
    "ParamRange",
    "Real",
    "Rule",
    "Text",
    "TupleOf",
    "check_fields",
    "check_non_negative",
    "check_value",
    "checked",
    "fail",
]


class Rule(Protocol):
    """What a field allows: ``coerce(where, value)`` returns the canonical value or raises ConfigError."""

    def coerce(self, where: str, value: Any) -> Any: ...


def fail(where: str, value: Any, problem: str, error: type[ConfigError] = ConfigError) -> ConfigError:
    """The error ``"<where> = <value!r> <problem>"`` (``where`` is ``Class.field``), to raise."""
    return error(f"{where} = {value!r} {problem}")


def _what(rule: Rule) -> str:
    """What a rule allows, in words: ``Real``'s and ``Integer``'s say they are numbers."""
    return getattr(rule, "what", None) or str(rule)


def _is_number(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def _is_int(value: Any) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


@dataclass(frozen=True)
class Real:
    """A real number in the interval from ``low`` to ``high``, stored as a float.

    ``open_low``/``open_high`` exclude the bound; ``allow_inf`` admits an infinite
    bound itself (``Real(0, inf, open_low=True, allow_inf=True)`` is ``(0, inf]``).
    """

    low: float = -math.inf
    high: float = math.inf
    open_low: bool = False
    open_high: bool = False
    allow_inf: bool = False
    unit: str = ""

    def contains(self, x: float) -> bool:
        if math.isnan(x) or (math.isinf(x) and not self.allow_inf):
            return False
        above = x > self.low if self.open_low else x >= self.low
        below = x < self.high if self.open_high else x <= self.high
        return above and below

    def coerce(self, where: str, value: Any) -> float:
        if not _is_number(value):
            raise fail(where, value, "is not a number")
        try:
            x = float(value)
        except OverflowError:  # an int beyond float's range
            x = math.inf if value > 0 else -math.inf
        if not self.contains(x):
            raise fail(where, value, f"is outside its range {self}")
        return x

    @property
    def what(self) -> str:
        return f"a number in {self}"

    def __str__(self) -> str:
        lo = "(" if self.open_low or (math.isinf(self.low) and not self.allow_inf) else "["
        hi = ")" if self.open_high or (math.isinf(self.high) and not self.allow_inf) else "]"
        return f"{lo}{self.low}, {self.high}{hi}" + (f" {self.unit}" if self.unit else "")


@dataclass(frozen=True)
class Integer:
    """An int (Python or NumPy, not a bool) in ``[low, high]``, stored as an int; None: unbounded."""

    low: int | None = None
    high: int | None = None

    def coerce(self, where: str, value: Any) -> int:
        if not _is_int(value):
            raise fail(where, value, "is not an int")
        n = int(value)
        if (self.low is not None and n < self.low) or (self.high is not None and n > self.high):
            raise fail(where, value, f"is outside its range {self}")
        return n

    @property
    def what(self) -> str:
        return f"an int in {self}"

    def __str__(self) -> str:
        lo = "(-inf" if self.low is None else f"[{self.low}"
        hi = "inf)" if self.high is None else f"{self.high}]"
        return f"{lo}, {hi}"


@dataclass(frozen=True)
class Flag:
    """A bool (Python or NumPy), stored as a bool."""

    def coerce(self, where: str, value: Any) -> bool:
        if not isinstance(value, (bool, np.bool_)):
            raise fail(where, value, "is not a bool")
        return bool(value)

    def __str__(self) -> str:
        return "a bool"


@dataclass(frozen=True)
class Choice:
    """One of ``options`` (a tuple of values, or an Enum type whose members or values are accepted)."""

    options: tuple | type[Enum]

    def coerce(self, where: str, value: Any) -> Any:
        if isinstance(self.options, type) and issubclass(self.options, Enum):
            try:
                return self.options(value)
            except (ValueError, TypeError):
                pass
        else:
            for option in self.options:
                same_kind = isinstance(value, type(option)) and isinstance(value, bool) == isinstance(option, bool)
                if same_kind and value == option:
                    return option
        raise fail(where, value, f"is not one of {self}")

    @property
    def what(self) -> str:
        return f"one of {self}"

    def __str__(self) -> str:
        if isinstance(self.options, type) and issubclass(self.options, Enum):
            return str(tuple(m.value for m in self.options))
        return str(tuple(self.options))


@dataclass(frozen=True)
class Text:
    """A non-empty string."""

    def coerce(self, where: str, value: Any) -> str:
        if not isinstance(value, str) or not value:
            raise fail(where, value, "is not a non-empty string")
        return value

    def __str__(self) -> str:
        return "a non-empty string"


@dataclass(frozen=True)
class InstanceOf:
    """An instance of ``kind`` (a type, or ``collections.abc.Callable`` for anything callable), kept as is."""

    kind: type

    def coerce(self, where: str, value: Any) -> Any:
        if not isinstance(value, self.kind):
            raise fail(where, value, f"is not {self}")
        return value

    def __str__(self) -> str:
        if self.kind is Callable:
            return "callable"
        name = self.kind.__name__
        return f"{'an' if name[0] in 'AEIOUaeiou' else 'a'} {name}"


@dataclass(frozen=True)
class OrNone:
    """None, or what ``rule`` allows."""

    rule: Rule

    def coerce(self, where: str, value: Any) -> Any:
        return None if value is None else self.rule.coerce(where, value)

    def __str__(self) -> str:
        return f"None or {_what(self.rule)}"


@dataclass(frozen=True)
class TupleOf:
    """A tuple or list of items that ``item`` allows, stored as a tuple; its length
    ``length`` exactly (None: any), at least ``min_length``, distinct items if ``distinct``.
    An item's error names it ``Class.field[i]``."""

    item: Rule
    length: int | None = None
    min_length: int = 0
    distinct: bool = False

    def coerce(self, where: str, value: Any) -> tuple:
        if not isinstance(value, (tuple, list)):
            raise fail(where, value, f"is not {self}")
        n = len(value)
        if (self.length is not None and n != self.length) or n < self.min_length:
            raise fail(where, value, f"is not {self}")
        items = tuple(self.item.coerce(f"{where}[{i}]", v) for i, v in enumerate(value))
        if self.distinct and len(set(items)) != n:
            raise fail(where, value, f"is not {self}")
        return items

    def __str__(self) -> str:
        if self.length is not None:
            size = f"{self.length} "
        elif self.min_length:
            size = f"{self.min_length} or more "
        else:
            size = ""
        distinct = "distinct " if self.distinct else ""
        return f"a tuple of {size}{distinct}items, each {_what(self.item)}"


@dataclass(frozen=True)
class MappingOf:
    """A mapping from keys among ``keys`` to values that ``value`` allows, stored as a dict
    in the given order. A value's error names it ``Class.field['key']``."""

    keys: tuple[str, ...]
    value: Rule

    def coerce(self, where: str, value: Any) -> dict:
        if not isinstance(value, Mapping):
            raise fail(where, value, f"is not {self}")
        unknown = [k for k in value if not (isinstance(k, str) and k in self.keys)]
        if unknown:
            raise fail(where, value, f"has keys {unknown} that are not among {self.keys}")
        return {k: self.value.coerce(f"{where}[{k!r}]", v) for k, v in value.items()}

    def __str__(self) -> str:
        return f"a mapping from {self.keys} to {_what(self.value)}"


@dataclass(frozen=True)
class ParamRange:
    """The closed range ``[low, high]`` of one sampled config field (``tasks.params.param``).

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

    def coerce(self, where: str, value: Any) -> float | tuple[float, ...]:
        """``value`` as a float (a tuple of floats for a tuple range) inside the range."""
        tuple_range = isinstance(self.low, tuple)
        try:
            if tuple_range:
                x = tuple(float(v) for v in value)
            elif isinstance(value, (bool, np.bool_)):
                raise TypeError("bool is not a number")
            else:
                x = float(value)
        except (TypeError, ValueError, OverflowError) as exc:
            kind = f"{len(self.low)} numbers" if tuple_range else "a number"
            raise fail(where, value, f"is not {kind}") from exc
        if not self.contains(x):
            raise ConfigError(f"{where} = {x} is outside its range {self}")
        return x

    def __str__(self) -> str:
        extra = "".join(f" or {v}" for v in self.also)
        return f"[{self.low}, {self.high}]{extra} {self.unit}"


def checked(rule: Rule, default: Any = MISSING, *, default_factory: Any = MISSING) -> Any:
    """A dataclass field whose value ``rule`` checks (in :func:`check_fields`)."""
    return field(default=default, default_factory=default_factory, metadata={"check": rule})


def check_value(where: str, value: Any, rule: Rule, error: type[ConfigError] = ConfigError) -> Any:
    """``value`` as ``rule`` stores it; ``where`` names it (``"ChunkPipeline.horizon"``).

    Raises:
        error: (a ConfigError) the value is not what the rule allows.
    """
    try:
        return rule.coerce(where, value)
    except ConfigError as exc:
        if error is ConfigError:
            raise
        raise error(str(exc)) from exc.__cause__


def check_fields(obj: Any, error: type[ConfigError] = ConfigError) -> None:
    """Check and store every ruled field of the frozen dataclass ``obj``, in declaration
    order (call it from ``__post_init__``); ``error`` is a ConfigError subclass to raise."""
    owner = type(obj).__name__
    for f in fields(obj):
        rule = f.metadata.get("check")
        if rule is not None:
            value = check_value(f"{owner}.{f.name}", getattr(obj, f.name), rule, error)
            object.__setattr__(obj, f.name, value)


NON_NEGATIVE = Real(0.0)


def check_non_negative(obj: Any) -> None:
    """Check that every field of the frozen dataclass ``obj`` is a finite number >= 0 and
    store each as a float (call it from ``__post_init__``)."""
    for f in fields(obj):
        object.__setattr__(obj, f.name, NON_NEGATIVE.coerce(f"{type(obj).__name__}.{f.name}", getattr(obj, f.name)))
