"""A compiled Radau IIA (order 5) integrator with state events, and its drivers.

The stepper (:func:`radau5`) is numba code that calls, through a problem code, three
functions of an opaque tuple ``args`` that only they read::

    rhs(t, x, args, dx)        # write dx/dt into dx
    events(t, x, args, g)      # write the event functions into g
    on_event(k, t, x, args)    # event k happened: flip a mode (or reset x)

Two problems exist: ``PROBLEM_LOOP``, a :class:`~auvblocks.sim.compiled.CompiledLoop`
(:func:`~auvblocks.sim.compiled.loop_eval`, its actuator-limit events and mode flips),
and ``PROBLEM_AFFINE``, dx/dt = A x + b with linear events and resets (the test
problem with known solutions). They are dispatched by code, not passed as functions,
because numba cannot cache a function that takes functions as arguments: every process
would recompile the stepper (about a minute).

Method (Hairer & Wanner, *Solving ODEs II*, Sec. IV.8, the design of RADAU5; the code
here is written from the method, not from any implementation):

- the 3-stage Radau IIA collocation method (order 5, stiffly accurate, L-stable);
- the stage equations solved by a simplified Newton iteration, decoupled by the
  eigenvectors of the inverse of the Butcher matrix into one real and one complex
  n x n system; both matrices are LU-factored (partial pivoting) and reused while the
  step size is unchanged; the Jacobian is taken by finite differences of ``rhs``
  and recomputed only when the Newton iteration contracts slowly or fails;
- the embedded third-order error estimate, filtered by the real system (and refined
  once after a rejection), with a predictive step-size controller;
- the collocation polynomial as the dense output: the output grid and the event
  location cost no extra evaluations;
- events with a rising-only convention: event k fires when ``g[k]`` goes from < 0
  to >= 0 within an accepted step; its time is located on the dense output by the
  Illinois variant of regula falsi to ``1e-13 (1 + |t|)``, the integration stops on
  the far side of the crossing, calls ``on_event`` and restarts there (new Jacobian,
  no extrapolated Newton guess). The handler must leave the new mode's ``g[k] <= 0``
  at that point, so a restart on a switching surface does not re-trigger. A
  crossing and return within one step is not seen (the step size control keeps steps
  short where the state moves fast; ``max_step`` caps them where it does not).

Work arrays come from :func:`radau5_work` (allocated once per run, reused for every
segment); the work is bounded by ``max_steps`` and ``max_nfev``.

:func:`integrate_loop` drives :func:`radau5` on a :class:`~auvblocks.sim.compiled.CompiledLoop`
segment by segment (the sources are read at their left limit at a segment's end, as
:func:`auvblocks.simulate` does for scipy), with the actuator-limit modes of
:mod:`auvblocks.blocks.actuators` switched on: the events are the loop's
(:func:`~auvblocks.sim.compiled.mode_events`), the handler its mode flip.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from .._checks import real
from ..exceptions import ParameterError
from ..model import kernels as _k
from ..model.gnc import PITCH_SINGULARITY_TOL
from .compiled import (
    CompiledLoop,
    loop_eval,
    mode_events,
    mode_flip,
    set_modes_from_state,
)

__all__ = [
    "STATUS_DONE",
    "STATUS_TERMINAL",
    "STATUS_MAX_WORK",
    "STATUS_NONFINITE",
    "STATUS_UNDERFLOW",
    "STATUS_MESSAGES",
    "COUNTERS",
    "radau5",
    "radau5_work",
    "integrate_loop",
    "integrate_affine",
    "LoopRun",
    "PROBLEM_LOOP",
    "PROBLEM_AFFINE",
]

STATUS_DONE = 0  #: reached the end of the interval
STATUS_TERMINAL = 1  #: a terminal event (reserved: no problem has one yet)
STATUS_MAX_WORK = -1  #: more than ``max_steps`` steps or ``max_nfev`` evaluations
STATUS_NONFINITE = -2  #: non-finite derivatives even at the smallest step
STATUS_UNDERFLOW = -3  #: the step size fell below the time resolution

STATUS_MESSAGES = {
    STATUS_DONE: "done",
    STATUS_TERMINAL: "terminal event",
    STATUS_MAX_WORK: "work limit reached (max_steps or max_nfev)",
    STATUS_NONFINITE: "non-finite derivatives at the smallest step",
    STATUS_UNDERFLOW: "step size underflow",
}

#: The entries of the ``counters`` vector that :func:`radau5` accumulates.
COUNTERS = ("nfev", "njev", "nlu", "naccept", "nreject", "nevents")

# --------------------------------------------------------------------------- coefficients


def _coefficients():
    """Radau IIA(5): nodes, the transformation of A^-1, the error and dense-output weights.

    Everything is derived here from the collocation conditions (and checked against
    the closed forms), so no table is copied.
    """
    s6 = math.sqrt(6.0)
    c = np.array([(4.0 - s6) / 10.0, (4.0 + s6) / 10.0, 1.0])
    # A[i, j] = integral over [0, c_i] of the Lagrange basis l_j on the nodes
    basis = np.linalg.inv(np.vander(c, 3, increasing=True))
    integrals = np.array([[ci ** (k + 1) / (k + 1) for k in range(3)] for ci in c])
    a = integrals @ basis
    a_inv = np.linalg.inv(a)
    lam, vec = np.linalg.eig(a_inv)
    ir = int(np.argmin(np.abs(lam.imag)))
    ic = int(np.argmax(lam.imag))
    t_mat = np.column_stack([vec[:, ir].real, vec[:, ic].real, vec[:, ic].imag])
    t_inv = np.linalg.inv(t_mat)
    blk = t_inv @ a_inv @ t_mat  # [[gamma, 0, 0], [0, alpha, beta], [0, -beta, alpha]]
    gamma, alpha, beta = blk[0, 0], blk[1, 1], blk[1, 2]
    assert abs(blk[2, 1] + beta) < 1e-10 and abs(blk[2, 2] - alpha) < 1e-10
    # embedded order-3 method: b_hat_0 = 1/gamma, sum_{i=0..3} b_hat_i c_i^(k-1) = 1/k
    vm = np.array([[ci**k for ci in c] for k in range(3)])
    b_hat = np.linalg.solve(vm, np.array([1.0, 0.5, 1.0 / 3.0]) - np.array([1.0 / gamma, 0, 0]))
    e = gamma * ((b_hat - a[2]) @ a_inv)  # err = (gamma/h - J)^-1 (f0 + sum e_j Z_j / h)
    assert abs(e[0] + (13.0 + 7.0 * s6) / 3.0) < 1e-9 and abs(e[2] + 1.0 / 3.0) < 1e-12
    # dense output: Z(theta) = sum_k Q_k theta^(k+1) through Z(c_i) = Z_i
    p = np.linalg.inv(np.array([[ci ** (k + 1) for k in range(3)] for ci in c]))
    return c, t_mat, t_inv, gamma, complex(alpha, -beta), e, p


_C, _T, _TI, _GAMMA, _MU, _E, _P = _coefficients()
_C1, _C2 = float(_C[0]), float(_C[1])

_NEWTON_MAXITER = 6
#: a Newton contraction rate above which the Jacobian is recomputed after a step
_JAC_RATE = 0.1
_MIN_FACTOR, _MAX_FACTOR = 0.2, 10.0
_EPS = float(np.finfo(float).eps)

# rows of the float work array (n columns)
_Y, _YN, _F0, _SC, _TMP, _ERR, _XE, _FJ, _EY, _Z, _W, _FS, _Q = (
    0,
    1,
    2,
    3,
    4,
    5,
    6,
    7,
    8,
    9,
    12,
    15,
    18,
)
_NFW = 21


def radau5_work(n: int, nev: int) -> tuple:
    """Work arrays for :func:`radau5` on ``n`` states with ``nev`` event functions.

    Parameters
    ----------
    n : int
        Number of states.
    nev : int
        Number of event functions (0 for none).

    Returns
    -------
    tuple
        ``(fw, mw, cw, cv, iw, gw)``: float (21, n), float (2, n, n), complex (n, n),
        complex (1, n), int (2, n) and float (3, max(nev, 1)) arrays, to pass to
        :func:`radau5` as its ``work`` argument.
    """
    return (
        np.zeros((_NFW, n)),
        np.zeros((2, n, n)),
        np.zeros((n, n), dtype=np.complex128),
        np.zeros((1, n), dtype=np.complex128),
        np.zeros((2, n), dtype=np.int64),
        np.zeros((3, max(nev, 1))),
    )


# --------------------------------------------------------------------------- linear algebra


@_k.jit
def _lu_factor(a, piv):
    """In-place LU with partial pivoting (real or complex); False if singular."""
    n = a.shape[0]
    for k in range(n):
        p = k
        big = abs(a[k, k])
        for i in range(k + 1, n):
            v = abs(a[i, k])
            if v > big:
                big = v
                p = i
        piv[k] = p
        if big == 0.0 or not math.isfinite(big):
            return False
        if p != k:
            for j in range(n):
                tmp = a[k, j]
                a[k, j] = a[p, j]
                a[p, j] = tmp
        inv = 1.0 / a[k, k]
        for i in range(k + 1, n):
            m = a[i, k] * inv
            a[i, k] = m
            if m != 0.0:
                for j in range(k + 1, n):
                    a[i, j] -= m * a[k, j]
    return True


@_k.jit
def _lu_solve(a, piv, b):
    """Solve with the factors of :func:`_lu_factor`, in place in ``b``."""
    n = a.shape[0]
    for k in range(n):
        p = piv[k]
        if p != k:
            tmp = b[k]
            b[k] = b[p]
            b[p] = tmp
    for i in range(n):
        acc = b[i]
        for j in range(i):
            acc -= a[i, j] * b[j]
        b[i] = acc
    for i in range(n - 1, -1, -1):
        acc = b[i]
        for j in range(i + 1, n):
            acc -= a[i, j] * b[j]
        b[i] = acc / a[i, i]


@_k.jit
def _factor(jac, lur, luc, pr, pc, h):
    """LU of gamma/h I - J (real) and mu/h I - J (complex); False if either is singular."""
    n = jac.shape[0]
    fr = _GAMMA / h
    fc = _MU / h
    for i in range(n):
        for j in range(n):
            lur[i, j] = -jac[i, j]
            luc[i, j] = -jac[i, j]
        lur[i, i] += fr
        luc[i, i] += fc
    return _lu_factor(lur, pr) and _lu_factor(luc, pc)


@_k.jit
def _jacobian(problem, t, y, f0, args, jac, fj):
    """Forward-difference Jacobian of the field at (t, y), f0 = f(t, y); n evaluations."""
    n = y.shape[0]
    for j in range(n):
        yj = y[j]
        d = math.sqrt(_EPS * max(1e-5, abs(yj)))
        y[j] = yj + d
        d = y[j] - yj
        _rhs(problem, t, y, args, fj)
        y[j] = yj
        for i in range(n):
            jac[i, j] = (fj[i] - f0[i]) / d
    return n


@_k.jit
def _rms(v, sc):
    n = v.shape[0]
    acc = 0.0
    for i in range(n):
        r = v[i] / sc[i]
        acc += r * r
    return math.sqrt(acc / n)


@_k.jit
def _dense(theta, y, q, out):
    """The collocation polynomial at t + theta h: y + sum_k Q_k theta^(k+1)."""
    n = y.shape[0]
    for i in range(n):
        out[i] = y[i] + theta * (q[0, i] + theta * (q[1, i] + theta * q[2, i]))


@_k.jit
def _locate(problem, k, t, h, y, q, ga, tb, gb, args, xe, gt):
    """Illinois regula falsi for g[k] on the dense output in [t, tb]; returns (t, g) past it."""
    ta = t
    side = 0
    tol = 1e-13 * (1.0 + abs(tb))
    for _it in range(200):
        if abs(tb - ta) <= tol:
            break
        tm = (ta * gb - tb * ga) / (gb - ga)
        if not (min(ta, tb) < tm < max(ta, tb)):
            tm = 0.5 * (ta + tb)
        _dense((tm - t) / h, y, q, xe)
        _events(problem, tm, xe, args, gt)
        gm = gt[k]
        if gm >= 0.0:
            tb, gb = tm, gm
            if side == 1:
                ga *= 0.5
            side = 1
        else:
            ta, ga = tm, gm
            if side == -1:
                gb *= 0.5
            side = -1
    return tb, gb


# --------------------------------------------------------------------------- problems
# The stepper calls the field, the event functions and the event handler through these
# three dispatchers on a problem code (as the compiled loop dispatches on block kinds):
# functions passed as arguments would make numba recompile the stepper in every process.
# Every problem reads the same tuple
#   args = (prog, fdata, wk, scr, seg, acts, ext, no_y)
# (int64, float, float, float, float, int64 (k, 3), float, float arrays).

PROBLEM_LOOP = 0  #: a compiled loop (:func:`auvblocks.sim.compiled.loop_eval`) with modes
PROBLEM_AFFINE = 1  #: dx/dt = A x + b, events c_k x - d_k, resets x <- R_k x


@_k.jit
def _loop_rhs(t, x, args, dx):
    # seg = [end of segment - 1 ulp, end of segment, index of plant_theta or -1]
    prog, fdata, wk, scr, seg, acts, ext, no_y = args
    if seg[2] >= 0.0 and abs(math.cos(x[int(seg[2])])) < PITCH_SINGULARITY_TOL:
        for i in range(dx.shape[0]):  # the Euler kinematics are singular: flag it
            dx[i] = np.nan
        return
    # the sources at their left limit at the segment's end
    loop_eval(t if t < seg[1] else seg[0], x, ext, prog, fdata, wk, scr, dx, no_y)


@_k.jit
def _affine_rhs(t, x, args, dx):
    # prog = [n, nev]; fdata = [A (n n) | b (n) | C (nev n) | d (nev) | R (nev n n)]
    prog, fdata, wk, scr, seg, acts, ext, no_y = args
    n = prog[0]
    for i in range(n):
        acc = fdata[n * n + i]
        for j in range(n):
            acc += fdata[i * n + j] * x[j]
        dx[i] = acc


@_k.jit
def _affine_events(t, x, args, g):
    prog, fdata, wk, scr, seg, acts, ext, no_y = args
    n, nev = prog[0], prog[1]
    c0 = n * n + n
    d0 = c0 + nev * n
    for k in range(nev):
        acc = -fdata[d0 + k]
        for j in range(n):
            acc += fdata[c0 + k * n + j] * x[j]
        g[k] = acc


@_k.jit
def _affine_reset(k, x, args):
    prog, fdata, wk, scr, seg, acts, ext, no_y = args
    n, nev = prog[0], prog[1]
    r0 = n * n + n + nev * n + nev + k * n * n
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += fdata[r0 + i * n + j] * x[j]
        wk[i] = acc
    for i in range(n):
        x[i] = wk[i]


@_k.jit
def _rhs(problem, t, x, args, dx):
    if problem == PROBLEM_LOOP:
        _loop_rhs(t, x, args, dx)
    else:
        _affine_rhs(t, x, args, dx)


@_k.jit
def _events(problem, t, x, args, g):
    if problem == PROBLEM_LOOP:
        mode_events(x, args[3], args[1], args[5], g)
    else:
        _affine_events(t, x, args, g)


@_k.jit
def _on_event(problem, k, t, x, args):
    if problem == PROBLEM_LOOP:
        mode_flip(k, args[3], args[5])
    else:
        _affine_reset(k, x, args)
    return 0


# --------------------------------------------------------------------------- the stepper


@_k.jit
def _newton(problem, t, h, y, sc, args, fw, luc, cv, lur, pr, pc, tol, faccon):
    """Simplified Newton on the stage equations.

    ``faccon`` is the last step's contraction factor rate / (1 - rate): with it the first
    iterate can already be accepted (Hairer & Wanner's test). Returns (converged,
    iterations, rate, finite, nfev, contraction factor).
    """
    n = y.shape[0]
    z = fw[_Z : _Z + 3]
    w = fw[_W : _W + 3]
    fs = fw[_FS : _FS + 3]
    tmp = fw[_TMP]
    cz = cv[0]
    fr = _GAMMA / h
    fc = _MU / h
    for i in range(n):
        for r in range(3):
            w[r, i] = _TI[r, 0] * z[0, i] + _TI[r, 1] * z[1, i] + _TI[r, 2] * z[2, i]
    dn_old = -1.0
    rate = 1.0
    nfev = 0
    fac = max(faccon, _EPS) ** 0.8
    for it in range(_NEWTON_MAXITER):
        for s in range(3):
            for i in range(n):
                tmp[i] = y[i] + z[s, i]
            _rhs(problem, t + _C[s] * h, tmp, args, fs[s])
        nfev += 3
        for s in range(3):
            for i in range(n):
                if not math.isfinite(fs[s, i]):
                    return False, it + 1, rate, False, nfev, fac
        for i in range(n):
            g0 = _TI[0, 0] * fs[0, i] + _TI[0, 1] * fs[1, i] + _TI[0, 2] * fs[2, i]
            g1 = _TI[1, 0] * fs[0, i] + _TI[1, 1] * fs[1, i] + _TI[1, 2] * fs[2, i]
            g2 = _TI[2, 0] * fs[0, i] + _TI[2, 1] * fs[1, i] + _TI[2, 2] * fs[2, i]
            tmp[i] = g0 - fr * w[0, i]
            cz[i] = complex(g1, g2) - fc * complex(w[1, i], w[2, i])
        _lu_solve(lur, pr, tmp)
        _lu_solve(luc, pc, cz)
        acc = 0.0
        for i in range(n):
            d0, d1, d2 = tmp[i], cz[i].real, cz[i].imag
            acc += (d0 * d0 + d1 * d1 + d2 * d2) / (sc[i] * sc[i])
            w[0, i] += d0
            w[1, i] += d1
            w[2, i] += d2
        dn = math.sqrt(acc / (3 * n))
        for i in range(n):
            for r in range(3):
                z[r, i] = _T[r, 0] * w[0, i] + _T[r, 1] * w[1, i] + _T[r, 2] * w[2, i]
        if not math.isfinite(dn):
            return False, it + 1, rate, False, nfev, fac
        if dn_old > 0.0:
            rate = dn / dn_old
            if rate >= 0.99 or rate ** (_NEWTON_MAXITER - it) / (1.0 - rate) * dn > tol:
                return False, it + 1, rate, True, nfev, fac
            fac = rate / (1.0 - rate)
        if dn == 0.0 or fac * dn <= tol:
            return True, it + 1, rate, True, nfev, fac
        dn_old = dn
    return False, _NEWTON_MAXITER, rate, True, nfev, fac


@_k.jit
def _error(problem, t, h, y, args, fw, lur, pr, rtol, atol, refine):
    """Scaled norm of the filtered embedded error estimate; (norm, nfev)."""
    n = y.shape[0]
    z = fw[_Z : _Z + 3]
    ey = fw[_EY]
    err = fw[_ERR]
    f0 = fw[_F0]
    yn = fw[_YN]
    sc = fw[_SC]
    for i in range(n):
        ey[i] = (_E[0] * z[0, i] + _E[1] * z[1, i] + _E[2] * z[2, i]) / h
        err[i] = f0[i] + ey[i]
        sc[i] = atol + max(abs(y[i]), abs(yn[i])) * rtol
    _lu_solve(lur, pr, err)
    en = _rms(err, sc)
    nfev = 0
    if refine and en >= 1.0:
        tmp = fw[_TMP]
        fj = fw[_FJ]
        for i in range(n):
            tmp[i] = y[i] + err[i]
        _rhs(problem, t, tmp, args, fj)
        nfev = 1
        for i in range(n):
            err[i] = fj[i] + ey[i]
        _lu_solve(lur, pr, err)
        en = _rms(err, sc)
    if not math.isfinite(en):
        en = 1e10
    return en, nfev


@_k.jit
def _initial_step(problem, t, y, f0, args, span, rtol, atol, tmp, f1):
    """A first step from the local behaviour of the solution (order 3 estimate); 1 evaluation."""
    n = y.shape[0]
    d0 = 0.0
    d1 = 0.0
    for i in range(n):
        sc = atol + abs(y[i]) * rtol
        d0 += (y[i] / sc) ** 2
        d1 += (f0[i] / sc) ** 2
    d0 = math.sqrt(d0 / n)
    d1 = math.sqrt(d1 / n)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, span)
    for i in range(n):
        tmp[i] = y[i] + h0 * f0[i]
    _rhs(problem, t + h0, tmp, args, f1)
    d2 = 0.0
    for i in range(n):
        sc = atol + abs(y[i]) * rtol
        d2 += ((f1[i] - f0[i]) / sc) ** 2
    d2 = math.sqrt(d2 / n) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** 0.25
    return min(100.0 * h0, h1, span)


@_k.jit
def radau5(
    problem: int,
    nev: int,
    args: tuple,
    t0: float,
    t1: float,
    x: NDArray[np.float64],
    rtol: float,
    atol: float,
    h0: float,
    max_step: float,
    max_steps: int,
    max_nfev: int,
    t_out: NDArray[np.float64],
    X_out: NDArray[np.float64],
    ev_t: NDArray[np.float64],
    ev_k: NDArray[np.int64],
    work: tuple,
    counters: NDArray[np.int64],
) -> tuple[int, float, float]:
    """Integrate problem ``problem`` (a ``PROBLEM_*`` code) on [t0, t1] (t1 > t0) by Radau IIA(5).

    Parameters
    ----------
    problem : int
        A ``PROBLEM_*`` code (the loop, or the affine test problem).
    nev : int
        Number of event functions.
    args : tuple
        The problem's arrays (for the loop: program, data, work, scratch, ...).
    t0, t1 : float
        Interval [s].
    x : (n,) array
        Initial state, overwritten with the final one.
    rtol, atol : float
        Tolerances.
    h0 : float
        First step [s]; <= 0 chooses it.
    max_step : float
        Largest step [s].
    max_steps, max_nfev : int
        Bounds on the steps and the evaluations of this call.
    t_out : (m,) array
        Output times, sorted; ``X_out[:, j]`` is filled for every ``t_out[j]`` in
        [t0, t_end].
    X_out : (n, m) array
        Output states.
    ev_t, ev_k : arrays
        Event log (times, event numbers), filled up to their length.
    work : tuple
        :func:`radau5_work`'s arrays.
    counters : (len(COUNTERS),) int64 array
        Work counters, accumulated.

    Returns
    -------
    tuple
        ``(status, t_end, h_next)``.
    """
    fw, mw, cw, cv, iw, gw = work
    n = x.shape[0]
    y = fw[_Y]
    yn = fw[_YN]
    f0 = fw[_F0]
    sc = fw[_SC]
    xe = fw[_XE]
    fj = fw[_FJ]
    z = fw[_Z : _Z + 3]
    q = fw[_Q : _Q + 3]
    jac = mw[0]
    lur = mw[1]
    pr = iw[0]
    pc = iw[1]
    g_old = gw[0]
    g_new = gw[1]
    g_tmp = gw[2]
    nfev = 0
    steps = 0
    for i in range(n):
        y[i] = x[i]
    t = t0
    span = t1 - t0
    _rhs(problem, t, y, args, f0)
    nfev += 1
    if nev > 0:
        _events(problem, t, y, args, g_old)
    j_out = 0
    nt = t_out.shape[0]
    while j_out < nt and t_out[j_out] < t0:
        j_out += 1
    while j_out < nt and t_out[j_out] == t0:
        for i in range(n):
            X_out[i, j_out] = y[i]
        j_out += 1
    if h0 > 0.0:
        h = min(h0, span)
    else:
        h = _initial_step(problem, t, y, f0, args, span, rtol, atol, fw[_TMP], fj)
        nfev += 1
    tol = max(10.0 * _EPS / rtol, min(0.03, math.sqrt(rtol)))
    nfev += _jacobian(problem, t, y, f0, args, jac, fj)
    counters[1] += 1
    jac_current = True
    lu_h = 0.0
    have_poly = False
    h_poly = 0.0
    h_old = 0.0
    err_old = 0.0
    first = True
    rejected = False
    faccon = 1.0
    status = 0
    while t < t1:
        if steps >= max_steps or nfev >= max_nfev:
            status = -1
            break
        hmin = 10.0 * (np.nextafter(t, np.inf) - t)
        h = min(h, max_step)
        if h < hmin:
            status = -3
            break
        t_new = t + h
        if t_new >= t1 or t1 - t_new < hmin:
            t_new = t1
            h = t1 - t
        steps += 1
        if h != lu_h:
            counters[2] += 1
            if _factor(jac, lur, cw, pr, pc, h):
                lu_h = h
            else:
                lu_h = 0.0
                h *= 0.5
                counters[4] += 1
                continue
        for i in range(n):
            sc[i] = atol + abs(y[i]) * rtol
        if have_poly:  # extrapolate the last collocation polynomial
            for s in range(3):
                th = 1.0 + _C[s] * h / h_poly
                for i in range(n):
                    z[s, i] = th * (q[0, i] + th * (q[1, i] + th * q[2, i])) - (
                        q[0, i] + q[1, i] + q[2, i]
                    )
        else:
            for s in range(3):
                for i in range(n):
                    z[s, i] = 0.0
        ok, n_iter, rate, finite, nf, fac = _newton(
            problem, t, h, y, sc, args, fw, cw, cv, lur, pr, pc, tol, faccon
        )
        faccon = fac
        nfev += nf
        if not ok:
            counters[4] += 1
            if finite and not jac_current:
                nfev += _jacobian(problem, t, y, f0, args, jac, fj)
                counters[1] += 1
                jac_current = True
                lu_h = 0.0
            else:
                if h * 0.5 < hmin:
                    status = -3 if finite else -2
                    break
                h *= 0.5
            rejected = True
            continue
        for i in range(n):
            yn[i] = y[i] + z[2, i]
        en, nf = _error(problem, t, h, y, args, fw, lur, pr, rtol, atol, first or rejected)
        nfev += nf
        safety = 0.9 * (2 * _NEWTON_MAXITER + 1) / (2 * _NEWTON_MAXITER + n_iter)
        if en >= 1.0:
            h *= max(_MIN_FACTOR, safety * en**-0.25)
            rejected = True
            counters[4] += 1
            continue
        # ---- accepted
        counters[3] += 1
        for i in range(n):
            for k in range(3):
                q[k, i] = _P[k, 0] * z[0, i] + _P[k, 1] * z[1, i] + _P[k, 2] * z[2, i]
        have_poly = True
        h_poly = h
        _rhs(problem, t_new, yn, args, fj)  # f at the new point (f0 of the next step)
        nfev += 1
        t_stop = t_new
        k_hit = -1
        if nev > 0:
            _events(problem, t_new, yn, args, g_new)
            for k in range(nev):
                if g_old[k] < 0.0 and g_new[k] >= 0.0:
                    tb = t_stop
                    if tb == t_new:
                        gb = g_new[k]
                    else:
                        _dense((tb - t) / h, y, q, xe)
                        _events(problem, tb, xe, args, g_tmp)
                        gb = g_tmp[k]
                    if gb < 0.0:
                        continue  # crosses after an earlier event of this step
                    t_stop, gb = _locate(problem, k, t, h, y, q, g_old[k], tb, gb, args, xe, g_tmp)
                    k_hit = k
        while j_out < nt and t_out[j_out] <= t_stop:
            if t_out[j_out] == t_new and k_hit < 0:
                for i in range(n):
                    X_out[i, j_out] = yn[i]
            else:
                _dense((t_out[j_out] - t) / h, y, q, xe)
                for i in range(n):
                    X_out[i, j_out] = xe[i]
            j_out += 1
        if k_hit >= 0:
            _dense((t_stop - t) / h, y, q, xe)
            for i in range(n):
                y[i] = xe[i]
            t = t_stop
            if counters[5] < ev_t.shape[0]:
                ev_t[counters[5]] = t
                ev_k[counters[5]] = k_hit
            counters[5] += 1
            stop = _on_event(problem, k_hit, t, y, args)
            _rhs(problem, t, y, args, f0)
            nfev += 1
            if nev > 0:
                _events(problem, t, y, args, g_old)
            if stop != 0:
                status = 1
                break
            if t < t1:  # the field changed: new Jacobian, no extrapolated guess
                nfev += _jacobian(problem, t, y, f0, args, jac, fj)
                counters[1] += 1
                jac_current = True
                lu_h = 0.0
            have_poly = False
            first = True
            rejected = False
            faccon = 1.0
            continue
        t = t_new
        for i in range(n):
            y[i] = yn[i]
            f0[i] = fj[i]
        for k in range(nev):
            g_old[k] = g_new[k]
        if en == 0.0:
            factor = _MAX_FACTOR
        else:
            factor = safety * en**-0.25
            if h_old > 0.0 and err_old > 0.0:  # predictive (Gustafsson) controller
                factor *= min(1.0, h / h_old * (err_old / en) ** 0.25)
            factor = min(_MAX_FACTOR, max(_MIN_FACTOR, factor))
        if rejected:
            factor = min(1.0, factor)
        h_old = h
        err_old = max(en, 1e-2)
        recompute = n_iter > 2 and rate > _JAC_RATE
        if not recompute and 1.0 <= factor <= 1.2:
            factor = 1.0  # keep h and the factorisations
        h *= factor
        jac_current = False
        if recompute and t < t1:
            nfev += _jacobian(problem, t, y, f0, args, jac, fj)
            counters[1] += 1
            jac_current = True
            lu_h = 0.0
        first = False
        rejected = False
    for i in range(n):
        x[i] = y[i]
    counters[0] += nfev
    return status, t, h


# --------------------------------------------------------------------------- drivers


@_k.jit
def _segments(
    problem,
    nev,
    args,
    bounds,
    x,
    rtol,
    atol,
    max_step,
    max_steps,
    max_nfev,
    t_out,
    seg_ptr,
    X_out,
    ev_t,
    ev_k,
    work,
    counters,
):
    """All segments of a run in compiled code; (status, t_end, segment index)."""
    fdata, scr, seg, acts = args[1], args[3], args[4], args[5]
    h = 0.0
    for s in range(bounds.shape[0] - 1):
        a, b = bounds[s], bounds[s + 1]
        seg[0] = np.nextafter(b, -np.inf)
        seg[1] = b
        if problem == PROBLEM_LOOP:
            set_modes_from_state(x, scr, fdata, acts)
        status, t, h = radau5(
            problem,
            nev,
            args,
            a,
            b,
            x,
            rtol,
            atol,
            h,
            max_step,
            max_steps - counters[3] - counters[4],
            max_nfev - counters[0],
            t_out[seg_ptr[s] : seg_ptr[s + 1]],
            X_out[:, seg_ptr[s] : seg_ptr[s + 1]],
            ev_t,
            ev_k,
            work,
            counters,
        )
        if status != 0:
            return status, t, s
    return 0, bounds[-1], bounds.shape[0] - 2


class LoopRun:
    """What :func:`integrate_loop` and :func:`integrate_affine` return.

    Attributes
    ----------
    status : int
        One of the ``STATUS_*`` codes (0: done).
    t_end : float
        Where the integration stopped [s].
    segment : int
        Index of the segment it stopped in.
    X : (nstates, n) array
        States at the output times (NaN past ``t_end``).
    counters : dict
        ``nfev`` (Jacobian evaluations included), ``njev``, ``nlu``, ``naccept``,
        ``nreject``, ``nevents``.
    event_times, event_index : arrays
        The located events (time, event number), up to the log's capacity; for a
        loop, event ``2 i`` is actuator row ``i`` at its upper switch, ``2 i + 1``
        at its lower one.
    """

    def __init__(
        self,
        status: int,
        t_end: float,
        segment: int,
        X: NDArray[np.float64],
        counters: NDArray[np.int64],
        ev_t: NDArray[np.float64],
        ev_k: NDArray[np.int64],
    ) -> None:
        """Collect a run's results.

        Parameters
        ----------
        status : int
            ``STATUS_*`` code.
        t_end : float
            Where the run stopped [s].
        segment : int
            The segment it stopped in.
        X : (nstates, n) array
            States at the output times.
        counters : (len(COUNTERS),) int array
            The work counters, in :data:`COUNTERS` order.
        ev_t, ev_k : arrays
            The event log (times, event numbers).
        """
        self.status = int(status)
        self.t_end = float(t_end)
        self.segment = int(segment)
        self.X = X
        self.counters = dict(zip(COUNTERS, (int(c) for c in counters), strict=True))
        m = min(self.counters["nevents"], ev_t.size)
        self.event_times = ev_t[:m].copy()
        self.event_index = ev_k[:m].copy()

    @property
    def message(self) -> str:
        """The status in words."""
        return STATUS_MESSAGES.get(self.status, f"status {self.status}")


def _run(problem, nev, args, x0, bounds, grids, rtol, atol, max_step, max_steps, max_nfev, n_log):
    bounds = np.ascontiguousarray(bounds, dtype=float)
    if bounds.ndim != 1 or bounds.size < 2 or np.any(np.diff(bounds) <= 0):
        raise ParameterError("bounds must be an increasing vector of at least two times")
    if len(grids) != bounds.size - 1:
        raise ParameterError(f"need {bounds.size - 1} output grids, got {len(grids)}")
    real(rtol, "rtol", lo=0.0, lo_open=True, hi=0.1)
    real(atol, "atol", lo=0.0, lo_open=True)
    t_out = np.ascontiguousarray(np.concatenate([np.asarray(g, dtype=float) for g in grids]))
    seg_ptr = np.r_[0, np.cumsum([len(g) for g in grids])].astype(np.int64)
    x = np.array(x0, dtype=float).reshape(-1)
    X = np.full((x.size, t_out.size), np.nan)
    work = radau5_work(x.size, nev)
    counters = np.zeros(len(COUNTERS), dtype=np.int64)
    ev_t = np.zeros(max(int(n_log), 1))
    ev_k = np.zeros(ev_t.size, dtype=np.int64)
    status, t_end, seg = _segments(
        problem,
        nev,
        args,
        bounds,
        x,
        float(rtol),
        float(atol),
        float(max_step),
        int(max_steps),
        int(max_nfev),
        t_out,
        seg_ptr,
        X,
        ev_t,
        ev_k,
        work,
        counters,
    )
    return LoopRun(status, t_end, seg, X, counters, ev_t, ev_k)


def integrate_loop(
    loop: CompiledLoop,
    x0: NDArray[np.float64],
    bounds: NDArray[np.float64],
    grids: list[NDArray[np.float64]],
    *,
    rtol: float = 1e-6,
    atol: float = 1e-8,
    modes: bool = True,
    max_step: float = np.inf,
    max_steps: int = 2_000_000,
    max_nfev: int = 50_000_000,
    max_events_logged: int = 10_000,
) -> LoopRun:
    """Integrate a compiled loop by :func:`radau5`, segment by segment, in compiled code.

    Parameters
    ----------
    loop : CompiledLoop
        The loop (no Python-evaluated sources; its external inputs are held at zero).
    x0 : (nstates,) array
        Initial state.
    bounds : (k + 1,) array
        Segment boundaries (the scenario's event times), increasing.
    grids : list of k arrays
        Output times of each segment (both ends included).
    rtol, atol : float
        Tolerances (a scaled RMS norm, as scipy's ``solve_ivp``).
    modes : bool
        Run the actuator-limit modes (events where a filter state reaches its limit
        or comes back inside); False integrates the pointwise saturation, no events.
    max_step : float
        Largest step [s].
    max_steps, max_nfev : int
        Work bounds for the whole run; past either the status is ``STATUS_MAX_WORK``.
    max_events_logged : int
        Capacity of the event log.

    Returns
    -------
    LoopRun
    """
    if loop.has_python_sources:
        raise ParameterError(
            "the compiled integrator cannot evaluate Python sources "
            f"({[blk.name for blk, _, _ in loop._python_sources]}); use a scipy method"
        )
    acts = loop.mode_table if modes else np.zeros((0, 3), dtype=np.int64)
    args = (
        loop.program,
        loop.data,
        loop.work.copy(),
        loop.scratch.copy(),  # the run's own scratch: the modes live there
        np.array([0.0, 0.0, -1.0 if loop.theta_index is None else float(loop.theta_index)]),
        np.ascontiguousarray(acts, dtype=np.int64),
        np.zeros(len(loop.input_labels)),
        np.empty(0),
    )
    return _run(
        PROBLEM_LOOP,
        2 * acts.shape[0],
        args,
        x0,
        bounds,
        grids,
        rtol,
        atol,
        max_step,
        max_steps,
        max_nfev,
        max_events_logged,
    )


def integrate_affine(
    A: NDArray[np.float64],
    b: NDArray[np.float64],
    x0: NDArray[np.float64],
    t_eval: NDArray[np.float64],
    *,
    events: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None,
    resets: NDArray[np.float64] | None = None,
    rtol: float = 1e-6,
    atol: float = 1e-8,
    max_step: float = np.inf,
    max_steps: int = 1_000_000,
    max_nfev: int = 50_000_000,
    max_events_logged: int = 10_000,
) -> LoopRun:
    """Integrate dx/dt = A x + b by :func:`radau5`, with linear events and resets.

    The stepper's test problem with known solutions (linear systems, threshold
    crossings, a bouncing ball).

    Parameters
    ----------
    A : (n, n) array
        System matrix.
    b : (n,) array
        Constant input.
    x0 : (n,) array
        Initial state at ``t_eval[0]``.
    t_eval : (m,) array
        Increasing output times; the integration runs from the first to the last.
    events : (C, d), optional
        Event k fires when ``C[k] @ x - d[k]`` rises through 0.
    resets : (nev, n, n) array, optional
        At event k the state becomes ``resets[k] @ x``; default the identity.
    rtol, atol : float
        Tolerances.
    max_step : float
        Largest step.
    max_steps, max_nfev : int
        Work bounds; past either the status is ``STATUS_MAX_WORK``.
    max_events_logged : int
        Capacity of the event log.

    Returns
    -------
    LoopRun
    """
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    if A.shape != (n, n):
        raise ParameterError(f"A must be square, got shape {A.shape}")
    C, d = (np.zeros((0, n)), np.zeros(0)) if events is None else events
    C = np.asarray(C, dtype=float).reshape(-1, n)
    nev = C.shape[0]
    d = np.asarray(d, dtype=float).reshape(nev)
    R = np.broadcast_to(np.eye(n), (nev, n, n)) if resets is None else np.asarray(resets, float)
    parts = [A.ravel(), np.asarray(b, dtype=float).reshape(n), C.ravel(), d, R.ravel()]
    t_eval = np.asarray(t_eval, dtype=float)
    prog = np.array([n, nev], dtype=np.int64)
    fdata = np.concatenate(parts)
    for a in (prog, fdata):  # read-only, as a loop's: one compiled stepper serves both
        a.setflags(write=False)
    args = (
        prog,
        fdata,
        np.zeros(n),
        np.zeros(0),
        np.array([np.inf, np.inf, -1.0]),
        np.zeros((0, 3), dtype=np.int64),
        np.zeros(0),
        np.empty(0),
    )
    return _run(
        PROBLEM_AFFINE,
        nev,
        args,
        x0,
        t_eval[[0, -1]],
        [t_eval],
        rtol,
        atol,
        max_step,
        max_steps,
        max_nfev,
        max_events_logged,
    )
