"""Checks of settings where they enter: type and range, NaN and infinity included, naming the setting.

Each check returns the value in its canonical type (a Python ``int``, ``float``,
``bool`` or ``tuple``) or raises :class:`~fetch_tidy.errors.ConfigError` saying
what was given and what is allowed. A string is never taken for a sequence.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from typing import Any

from fetch_tidy.errors import ConfigError


def integer(label: str, value: Any, lo: int | None = None, hi: int | None = None) -> int:
    """A whole number (``bool`` excluded) within ``[lo, hi]``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ConfigError(f"{label}={value!r}; must be a whole number{_range(lo, hi)}")
    v = int(value)
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        raise ConfigError(f"{label}={v}; allowed: a whole number{_range(lo, hi)}")
    return v


def real(label: str, value: Any, lo: float | None = None, hi: float | None = None, positive: bool = False) -> float:
    """A finite real number within ``[lo, hi]`` (and > 0 when ``positive``)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ConfigError(f"{label}={value!r}; must be a number{_range(lo, hi, positive)}")
    v = float(value)
    bad = not math.isfinite(v) or (positive and v <= 0) or (lo is not None and v < lo) or (hi is not None and v > hi)
    if bad:
        raise ConfigError(f"{label}={v}; allowed: a finite number{_range(lo, hi, positive)}")
    return v


def boolean(label: str, value: Any) -> bool:
    """``True`` or ``False`` (NumPy booleans too), nothing else."""
    if isinstance(value, bool) or type(value).__name__ == "bool_":
        return bool(value)
    raise ConfigError(f"{label}={value!r}; must be True or False")


def sequence(label: str, value: Any, example: str) -> tuple[Any, ...]:
    """A list or tuple as a tuple; a string (which Python would read letter by letter) is refused."""
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
        raise ConfigError(f"{label}={value!r}; must be a list or tuple, e.g. {label}={example}")
    return tuple(value)


def choice(label: str, value: Any, allowed: Sequence[str]) -> str:
    """One of ``allowed``."""
    if not isinstance(value, str) or value not in allowed:
        raise ConfigError(f"{label}={value!r}; allowed: {', '.join(allowed)}")
    return value


def size(label: str, value: Any, most: tuple[int, int] | None = None) -> tuple[int, int]:
    """A (width, height) pair of whole numbers >= 1 (at most ``most``)."""
    pair = sequence(label, value, "(128, 96)")
    if len(pair) != 2:
        raise ConfigError(f"{label}={value!r}; must be (width, height)")
    w = integer(f"{label} width", pair[0], 1, None if most is None else most[0])
    h = integer(f"{label} height", pair[1], 1, None if most is None else most[1])
    return w, h


def _range(lo: float | None, hi: float | None, positive: bool = False) -> str:
    parts = []
    if positive:
        parts.append("> 0")
    if lo is not None:
        parts.append(f">= {lo}")
    if hi is not None:
        parts.append(f"<= {hi}")
    return (" " + " and ".join(parts)) if parts else ""
