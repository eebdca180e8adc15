"""Small argument checks shared by every layer.

Each check returns the value in its canonical form or raises :class:`ParameterError`
whose message names the argument, shows the value received and says what was expected.
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Collection
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .exceptions import ParameterError

__all__ = ["choice", "real", "real_array", "shown", "writable_folder"]


def shown(value: object, width: int = 80) -> str:
    """A one-line ``repr`` of a value, cut to a width.

    Parameters
    ----------
    value : object
        Anything; its ``repr`` is shown.
    width : int, optional
        Maximum number of characters (default 80); a longer repr ends in ``...``.

    Returns
    -------
    str
        The repr with runs of white space collapsed to one space.
    """
    text = " ".join(repr(value).split())
    return text if len(text) <= width else text[: width - 3] + "..."


def choice(value: Any, name: str, options: Collection[Any]) -> Any:
    """Check that a value is one of a few options.

    Parameters
    ----------
    value : object
        The value received.
    name : str
        The argument's name, used in the message.
    options : collection
        The accepted values.

    Returns
    -------
    object
        ``value`` itself.

    Raises
    ------
    ParameterError
        If ``value`` is not one of ``options``; the message lists them. An array,
        list, dict or set is never one of the options, even when it compares equal
        element by element.
    """
    if isinstance(value, (np.ndarray, list, dict, set)):
        ok = False
    else:
        try:
            ok = bool(value in options)
        except (TypeError, ValueError):  # unhashable value, or an ambiguous comparison
            ok = False
    if not ok:
        listed = ", ".join(repr(o) for o in options)
        raise ParameterError(f"{name} must be one of {listed}, got {shown(value)}")
    return value


def real(
    value: Any,
    name: str,
    *,
    lo: float | None = None,
    lo_open: bool = False,
    hi: float | None = None,
    finite: bool = True,
) -> float:
    """Check that a value is one finite real number, optionally within bounds.

    A Python or numpy bool, a string, an array (even of one element), a complex number
    or NaN/inf is refused.

    Parameters
    ----------
    value : object
        The value received.
    name : str
        The argument's name, used in the message (``"Vehicle.F_lim"``).
    lo : float, optional
        Lower bound; None (default) for none.
    lo_open : bool, optional
        If True, ``value`` must be strictly greater than ``lo`` (default: ``>= lo``).
    hi : float, optional
        Upper bound (inclusive); None (default) for none.
    finite : bool, optional
        If False, NaN and inf pass (and propagate through pure functions); default True.

    Returns
    -------
    float
        ``value`` as a Python float.

    Raises
    ------
    ParameterError
        Naming the argument, the value received and what was expected.
    """
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]
    if isinstance(
        value,
        (str, bytes, bool, np.bool_, complex, np.complexfloating, np.ndarray, list, tuple, dict),
    ):
        raise ParameterError(f"{name} must be a real number, got {shown(value)}")
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError) as exc:
        raise ParameterError(f"{name} must be a real number, got {shown(value)}") from exc
    if finite and not math.isfinite(v):
        raise ParameterError(f"{name} must be finite, got {v}")
    if lo is not None and (v <= lo if lo_open else v < lo):
        raise ParameterError(f"{name} must be {'>' if lo_open else '>='} {lo:g}, got {v}")
    if hi is not None and v > hi:
        raise ParameterError(f"{name} must be <= {hi:g}, got {v}")
    return v


def real_array(
    value: Any,
    name: str,
    shape: tuple[int, ...],
    *,
    lo: float | None = None,
    hi: float | None = None,
    finite: bool = True,
) -> NDArray[np.float64]:
    """Check that a value is an array of finite real numbers of a given shape.

    Arrays (or nested sequences) of bools, strings, complex numbers or Python objects
    are refused, as are NaN and inf.

    Parameters
    ----------
    value : array_like
        The value received.
    name : str
        The argument's name, used in the message (``"Vehicle.M"``).
    shape : tuple of int
        The required shape.
    lo, hi : float, optional
        Inclusive elementwise bounds; None (default) for none.
    finite : bool, optional
        If False, NaN and inf entries pass; default True.

    Returns
    -------
    ndarray of float64
        A new, read-only float64 array (never a view of ``value``).

    Raises
    ------
    ParameterError
        Naming the argument, the value received and what was expected.
    """
    expected = f"an array of {'finite ' if finite else ''}real numbers with shape {shape}"
    if isinstance(value, (str, bytes)):
        raise ParameterError(f"{name} must be {expected}, got {shown(value)}")
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged nesting
        raise ParameterError(f"{name} must be {expected}, got {shown(value)}") from exc
    if raw.dtype.kind not in "iuf":
        raise ParameterError(
            f"{name} must be {expected}, got dtype {raw.dtype} ({raw.dtype.kind!r}): {shown(value)}"
        )
    if raw.shape != shape:
        raise ParameterError(f"{name} must be {expected}, got shape {raw.shape}")
    a = np.array(raw, dtype=np.float64, copy=True)
    if finite and not np.all(np.isfinite(a)):
        raise ParameterError(f"{name} must be {expected}, got {a.tolist()}")
    if lo is not None and np.any(a < lo):
        raise ParameterError(f"{name} must be >= {lo:g} elementwise, got {a.tolist()}")
    if hi is not None and np.any(a > hi):
        raise ParameterError(f"{name} must be <= {hi:g} elementwise, got {a.tolist()}")
    a.setflags(write=False)
    return a


def writable_folder(path: Any, name: str = "out") -> Path:
    """Create a folder if it is missing and check that a file can be written in it.

    Commands call this before doing any work, so that a folder that cannot be
    written is reported at once rather than after the results are computed.

    Parameters
    ----------
    path : str or os.PathLike
        The folder.
    name : str, optional
        The argument's name, used in the message (default ``"out"``).

    Returns
    -------
    Path
        ``path`` as a :class:`~pathlib.Path`; the folder exists and is writable.

    Raises
    ------
    ParameterError
        If ``path`` is not a path, or the folder cannot be created or written
        (the operating system's reason is in the message).
    """
    if isinstance(path, bool) or not isinstance(path, (str, os.PathLike)) or not str(path):
        raise ParameterError(f"{name} must be a folder path, got {shown(path)}")
    folder = Path(path)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".auvblocks-write-check-"):
            pass
    except (OSError, ValueError) as exc:  # ValueError: an embedded NUL byte
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise ParameterError(
            f"{name} = {str(folder)!r}: cannot create or write the folder: {reason}"
        ) from None
    return folder
