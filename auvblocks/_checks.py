"""Small argument checks shared by the block factories."""

from __future__ import annotations

import math

from .exceptions import ParameterError


def choice(value, name: str, options):
    """Return ``value`` if it is one of ``options``, else raise naming them."""
    if value not in options:
        listed = ", ".join(repr(o) for o in options)
        raise ParameterError(f"{name} must be one of {listed}, got {value!r}")
    return value


def real(
    value, name: str, *, lo: float | None = None, lo_open: bool = False, hi: float | None = None
) -> float:
    """A finite float, optionally bounded below (>= lo, or > lo) and above (<= hi)."""
    if isinstance(value, (str, bytes, bool)):
        raise ParameterError(f"{name} must be a real number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"{name} must be a real number, got {value!r}") from exc
    if not math.isfinite(v):
        raise ParameterError(f"{name} must be finite, got {v}")
    if lo is not None and (v <= lo if lo_open else v < lo):
        raise ParameterError(f"{name} must be {'>' if lo_open else '>='} {lo}, got {v}")
    if hi is not None and v > hi:
        raise ParameterError(f"{name} must be <= {hi}, got {v}")
    return v
