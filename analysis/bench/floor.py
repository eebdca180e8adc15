"""The benchmark floor: the compiled loop called straight from scipy's solver.

Nothing but scipy's solver and one numba call per evaluation: the compiled
evaluator (``auvblocks.sim.compiled.loop_eval``) is wrapped in a numba function
that scipy calls directly, with no Python closure, disturbance or source
evaluation in between. It supports loops whose blocks all have kernels (the five
paper scenarios) and no disturbance.
"""

from __future__ import annotations

import time

import numba
import numpy as np
import scipy.integrate

from auvblocks.sim.compiled import loop_eval
from auvblocks.sim.simulate import Scenario, event_times, segment_grid


@numba.njit  # not cached: numba's cache of a caller keeps a stale copy of the
# package's kernels it inlined (it is keyed on this file only)
def floor_rhs(t, x, b_minus, prog, data, work, scratch, ext):
    """dx/dt of the compiled loop, the sources read at their left limit at the segment end."""
    dx = np.empty(x.shape[0])
    loop_eval(min(t, b_minus), x, ext, prog, data, work, scratch, dx, np.empty(0))
    return dx


def simulate_floor(scenario: Scenario):
    """Integrate ``scenario`` piecewise at its events on the floor right-hand side.

    Returns
    -------
    t, X, Y, nfev, wall : arrays, int, float
    """
    start = time.perf_counter()
    loop = scenario.system("compiled").compiled
    if loop.has_python_sources:
        raise TypeError("the floor needs a loop whose blocks all have compiled kernels")
    opts = scenario.solver
    events = event_times(scenario)
    x = np.zeros(loop.nstates)
    ext = np.zeros(len(loop.input_labels))
    ts, xs, nfev = [], [], 0
    for a, b in zip(events[:-1], events[1:], strict=True):
        b_minus = float(np.nextafter(b, -np.inf))
        sol = scipy.integrate.solve_ivp(
            floor_rhs,
            (a, b),
            x,
            method=opts.method,
            t_eval=segment_grid(a, b, scenario.dt),
            rtol=opts.rtol,
            atol=opts.atol,
            max_step=opts.max_step,
            args=(b_minus, loop.program, loop.data, loop.work, loop.scratch, ext),
        )
        if sol.status != 0:
            raise RuntimeError(f"floor: {opts.method} failed in [{a}, {b}] s: {sol.message}")
        nfev += sol.nfev
        ts.append(sol.t)
        xs.append(sol.y)
        x = sol.y[:, -1].copy()
    t = np.concatenate(ts)
    X = np.ascontiguousarray(np.concatenate(xs, axis=1))
    first = np.cumsum([len(s) for s in ts])[:-1]
    t_sig = t.copy()
    t_sig[first] = np.nextafter(t[first], np.inf)
    t_sig[first - 1] = np.nextafter(t[first - 1], -np.inf)
    Y = loop.outputs(t_sig, X, np.zeros((ext.size, t.size)))
    return t, X, Y, nfev, time.perf_counter() - start
