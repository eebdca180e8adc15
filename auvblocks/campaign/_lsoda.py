"""Plug scipy's LSODA reference leak in campaign workers (measured with scipy 1.17.1).

Every call of the compiled ``scipy.integrate._odepack.lsoda`` that returns normally
(any ``istate``, success or not) keeps one extra reference to the ``rwork`` and
``iwork`` arrays it is given; a call that raises (an exception in the right-hand
side) keeps none. ``solve_ivp(method="LSODA")`` makes new work arrays for every call,
so each call leaks them for good: 22 + 9 n + n^2 doubles, about 6.6 kB for the 24
states of the closed loop, and about 33 kB for a 5-segment campaign case -- which
is the whole per-case memory growth of a campaign worker (tracemalloc: 97 % of the
growth traced, all allocated at ``scipy/integrate/_ode.py`` ``lsoda.reset``).

:func:`plug_lsoda_leak` measures the leak on a 3-state problem first; only if
it finds exactly that pattern does it wrap the step function to drop the extra
references after each normal return, and it checks the wrapped function leaks
nothing before keeping it. With a scipy that does not leak, nothing is changed.
"""

from __future__ import annotations

import ctypes
import sys
import threading
import warnings
from collections.abc import Callable

import numpy as np

__all__ = ["plug_lsoda_leak"]

_LOCK = threading.Lock()
_STATE: dict[str, bool] = {}
#: positions of rwork and iwork in the arguments of scipy's lsoda step function
_RWORK, _IWORK = 8, 9


def _leak_per_call(runner: Callable) -> tuple[tuple[int, int], tuple[int, int]] | None:
    """Extra references (rwork, iwork) kept by one normal and by one raising call."""
    from scipy.integrate import ode

    def rhs(t, y):
        return -y

    def bad(t, y):
        raise ArithmeticError("probe")

    result = []
    for f in (rhs, bad):
        solver = ode(f).set_integrator("lsoda")
        solver.set_initial_value(np.ones(3), 0.0)
        integ = solver._integrator
        if integ.runner is not runner or len(integ.call_args) != 7:
            return None
        arrays = (integ.rwork, integ.iwork)
        before = [sys.getrefcount(a) for a in arrays]
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                solver.integrate(0.5)
        except ArithmeticError:
            pass
        after = [sys.getrefcount(a) for a in arrays]
        result.append((after[0] - before[0], after[1] - before[1]))
    return result[0], result[1]


def _wrap(original: Callable) -> Callable:
    decref = ctypes.pythonapi.Py_DecRef
    decref.argtypes = [ctypes.py_object]
    decref.restype = None

    def lsoda_step(*args):
        out = original(*args)  # raises without keeping references
        decref(args[_RWORK])
        decref(args[_IWORK])
        return out

    lsoda_step.__wrapped__ = original
    return lsoda_step


def plug_lsoda_leak() -> bool:
    """Stop scipy's LSODA from keeping its work arrays alive, if this scipy does.

    Safe to call many times and from any thread; the first call decides.

    Returns
    -------
    bool
        True if the leak was found and is now plugged (in this process), False if
        this scipy does not leak (or looks different from the one measured), in
        which case nothing was changed.
    """
    with _LOCK:
        if "plugged" in _STATE:
            return _STATE["plugged"]
        _STATE["plugged"] = False
        try:
            from scipy.integrate import _ode
        except ImportError:  # pragma: no cover - scipy is a dependency
            return False
        original = _ode.lsoda.runner
        if _leak_per_call(original) != ((1, 1), (0, 0)):
            return False
        _ode.lsoda.runner = staticmethod(_wrap(original))
        if _leak_per_call(_ode.lsoda.runner) != ((0, 0), (0, 0)):  # pragma: no cover
            _ode.lsoda.runner = staticmethod(original)
            return False
        _STATE["plugged"] = True
        return True
