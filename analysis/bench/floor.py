"""The benchmark floor: the library's kernels as ONE compiled right-hand side.

Nothing but scipy's solver and a single numba call per evaluation: the paper's
ramp reference and the fault's health/delta are computed inside the compiled
function, which then calls the same wired kernel that the fused system uses
(``auvblocks.sim.compiled._loop_eval``, itself built on ``auvblocks.model.kernels``). The
floor only supports what the five paper scenarios need (the ramp reference
with corner pulses, no disturbance).
"""

from __future__ import annotations

import time

import numpy as np
import scipy.integrate

from auvblocks.blocks.reference import RampReference
from auvblocks.model import kernels
from auvblocks.sim.compiled import _loop_eval, _loop_outputs
from auvblocks.sim.simulate import Scenario, _segment_grid, event_times


@kernels.jit
def _ramp(t, depth, ramp_time, pulse_width, pulse):
    """The ramp of :class:`auvblocks.blocks.reference.RampReference`, compiled."""
    ref = np.zeros(18)
    rate = depth / ramp_time
    if t < 0.0:
        return ref
    if t < ramp_time:
        ref[2], ref[8] = rate * t, rate
    else:
        ref[2] = depth
    if pulse:
        if t < pulse_width:
            ref[14] = rate / pulse_width
        elif ramp_time <= t < ramp_time + pulse_width:
            ref[14] = -rate / pulse_width
    return ref


@kernels.jit
def floor_rhs(t, x, b_minus, depth, ramp_time, pulse_width, pulse, health, delta, P, Bm):
    """dx/dt with the reference, faults and closed loop in one compiled call."""
    tt = t if t < b_minus else b_minus
    xdot = np.empty(24)
    _loop_eval(
        x,
        _ramp(tt, depth, ramp_time, pulse_width, pulse),
        health,
        delta,
        np.zeros(6),
        P,
        Bm,
        xdot,
        np.empty(0),
    )
    return xdot


@kernels.jit
def _ramp_many(ts, depth, ramp_time, pulse_width, pulse):
    out = np.empty((18, ts.shape[0]))
    for k in range(ts.shape[0]):
        out[:, k] = _ramp(ts[k], depth, ramp_time, pulse_width, pulse)
    return out


def simulate_floor(scenario: Scenario):
    """Integrate ``scenario`` piecewise at its events on the compiled floor RHS.

    Returns
    -------
    t, X, Y, nfev, wall : arrays, int, float
    """
    traj = scenario.trajectory
    if not isinstance(traj, RampReference):
        raise TypeError(f"the floor supports the ramp reference only, got {type(traj).__name__}")
    start = time.perf_counter()
    loop = scenario.system("fused").fused
    P, Bm = loop.params, loop.allocations
    opts = scenario.solver
    pulse = traj.corner == "pulse"
    args = (traj.depth, traj.ramp_time, traj.pulse_width, pulse)
    events = event_times(scenario)
    x = np.zeros(24)
    ts, xs, nfev = [], [], 0
    for a, b in zip(events[:-1], events[1:], strict=False):
        health, delta = loop.signals(0.5 * (a + b))
        b_minus = float(np.nextafter(b, -np.inf))
        sol = scipy.integrate.solve_ivp(
            floor_rhs,
            (a, b),
            x,
            method=opts.method,
            t_eval=_segment_grid(a, b, scenario.dt),
            rtol=opts.rtol,
            atol=opts.atol,
            max_step=opts.max_step,
            args=(b_minus, *args, health, delta, P, Bm),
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
    health = np.empty((3, t.size))
    deltas = np.empty(t.size, dtype=np.int64)
    for k, tk in enumerate(t_sig):
        health[:, k], deltas[k] = loop.signals(float(tk))
    Y = _loop_outputs(X, _ramp_many(t_sig, *args), health, deltas, np.zeros((6, t.size)), P, Bm)
    return t, X, Y, nfev, time.perf_counter() - start
