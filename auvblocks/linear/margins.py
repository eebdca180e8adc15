"""Stability margins of a loop transfer: gain, phase, delay and disk margins, peak sensitivity.

:func:`loop_margins` takes a loop L(s) in the negative-feedback convention of
:func:`~auvblocks.linear.loop_transfer` (the intact loop is L closed by negative
unity feedback) and evaluates it on a frequency grid with
:func:`frequency_response`.

Poles on the grid
-----------------
Where jw is a pole of L, jw I - A is singular and L(jw) is infinite:
:func:`frequency_response` gives NaN there. :func:`loop_margins` drops those
frequencies from the grid (its ``note`` says how many), and looks for no
crossover between two grid frequencies that enclose a pole of L on the
imaginary axis (|L| is infinite there, not 1, and the phase jumps by 180 deg).
"""

from __future__ import annotations

from dataclasses import dataclass

import control as ct
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq

from ..exceptions import ParameterError
from . import _args

__all__ = [
    "MAX_GRID_POINTS",
    "default_omega",
    "frequency_response",
    "LoopMargins",
    "loop_margins",
]

#: most frequencies :func:`loop_margins` evaluates a loop at
MAX_GRID_POINTS = 1_000_000
#: complex entries of (jw I - A) solved at once by :func:`frequency_response` (64 MiB)
_CHUNK_ENTRIES = 1 << 22
#: |Re p| <= this times max(1, |p|): the pole p is on the imaginary axis
_AXIS_TOL = 1e-9


def default_omega() -> NDArray[np.float64]:
    """Frequency grid of the margin computations.

    Returns
    -------
    array
        1e-4 .. 1e3 rad/s, 3000 logarithmically spaced points.
    """
    return np.logspace(-4, 3, 3000)


def _real_grid(omega, name: str = "omega") -> NDArray[np.float64]:
    """``omega`` as a 1-D float array of finite values (a scalar is one frequency)."""
    arr = np.atleast_1d(_args.real_array(omega, name, "real frequencies [rad/s]"))
    if arr.ndim != 1:
        raise ParameterError(f"{name} must be a 1-D grid of frequencies, got shape {arr.shape}")
    return arr


def _margin_grid(omega) -> NDArray[np.float64]:
    """The grid of :func:`loop_margins`: positive, sorted, no duplicates, 2 .. MAX points."""
    if omega is None:
        return default_omega()
    w = _real_grid(omega)
    if w.size and np.min(w) <= 0:
        raise ParameterError(f"omega must be > 0 rad/s, got min(omega) = {np.min(w):g}")
    w = np.unique(w) if w.size <= MAX_GRID_POINTS else w
    if not 2 <= w.size <= MAX_GRID_POINTS:
        raise ParameterError(
            f"omega must hold 2 to {MAX_GRID_POINTS} distinct frequencies, got {w.size}"
        )
    return w


def _matrices(L: ct.StateSpace):
    return tuple(np.asarray(m, float) for m in (L.A, L.B, L.C, L.D))


def _solve_each(M: NDArray, B: NDArray) -> NDArray:
    """X[k] = M[k]^-1 B, NaN where M[k] is singular."""
    X = np.full(M.shape[:2] + B.shape[1:], np.nan, dtype=complex)
    for k in range(M.shape[0]):
        try:
            X[k] = np.linalg.solve(M[k], B)
        except np.linalg.LinAlgError:
            pass
    return X


def frequency_response(L: ct.StateSpace, omega: ArrayLike) -> NDArray[np.complex128]:
    """L(jw) of a state-space system on a grid, shape (p, m, len(omega)).

    Batched linear solves, (jw I - A) X = B for many w at once (in chunks of
    bounded memory); the same numbers as ``L(1j * omega)`` and much faster for a
    few thousand frequencies.

    Parameters
    ----------
    L : ct.StateSpace
        A continuous-time system with p outputs and m inputs.
    omega : array_like
        Frequencies [rad/s], a scalar or a 1-D array of finite reals.

    Returns
    -------
    array of complex, shape (p, m, len(omega))
        NaN where jw I - A is singular (jw is a pole of L).
    """
    _args.state_space(L, "L")
    omega = _real_grid(omega)
    A, B, C, D = _matrices(L)
    if A.size == 0:
        return np.repeat(D[:, :, None], omega.size, axis=2).astype(complex)
    n = A.shape[0]
    step = max(1, _CHUNK_ENTRIES // (n * n))
    X = np.empty((omega.size, n, B.shape[1]), dtype=complex)
    for i in range(0, omega.size, step):
        w = omega[i : i + step]
        M = 1j * w[:, None, None] * np.eye(n)[None] - A[None]
        try:
            X[i : i + step] = np.linalg.solve(M, np.broadcast_to(B, (w.size,) + B.shape))
        except np.linalg.LinAlgError:
            X[i : i + step] = _solve_each(M, B)
    return np.moveaxis(C[None] @ X, 0, 2) + D[:, :, None]


@dataclass(frozen=True)
class LoopMargins:
    """Stability margins of one loop (None where a margin does not exist).

    Parameters
    ----------
    gain_margin_db : float or None
        Gain margin [dB] at the phase crossover closest to instability; None if
        the phase never crosses -180 deg (infinite margin).
    phase_margin_deg : float or None
        Phase margin [deg]; None if |L| never crosses 1.
    gain_crossover_rad_s : float or None
        Frequency [rad/s] of the phase margin (where |L| = 1).
    phase_crossover_rad_s : float or None
        Frequency [rad/s] of the gain margin (where the phase is -180 deg).
    delay_margin_s : float or None
        Smallest added loop delay that destabilises [s]: min over gain crossovers
        of PM / w; None without a gain crossover.
    disk_margin : float or None
        Balanced (skew 0) disk margin alpha; for the MIMO loop it needs slycot.
    disk_gain_margin_db : float or None
        The gain variation the disk margin guarantees [dB].
    disk_phase_margin_deg : float or None
        The phase variation the disk margin guarantees [deg].
    peak_sensitivity : float or None
        max over w of |S(jw)| (max singular value for MIMO); None if 1 + L(jw)
        is singular on the grid.
    stable : bool
        Whether the intact closed loop (L closed by negative unity feedback) is
        stable; margins of an unstable loop are not margins.
    note : str
        E.g. why a margin is missing.
    """

    gain_margin_db: float | None
    phase_margin_deg: float | None
    gain_crossover_rad_s: float | None
    phase_crossover_rad_s: float | None
    delay_margin_s: float | None
    disk_margin: float | None
    disk_gain_margin_db: float | None
    disk_phase_margin_deg: float | None
    peak_sensitivity: float | None
    stable: bool
    note: str = ""


def _finite(v) -> float | None:
    if v is None:
        return None
    v = float(v)
    return v if np.isfinite(v) else None


def _check_loop(L) -> ct.StateSpace:
    _args.state_space(L, "L")
    if L.ninputs != L.noutputs or L.ninputs == 0:
        raise ParameterError(
            f"L must be a square loop transfer (as many inputs as outputs, at least one), "
            f"got {L.noutputs} outputs x {L.ninputs} inputs"
        )
    return L


def _closed_loop_stable(L: ct.StateSpace) -> bool:
    n = L.ninputs
    A, B, C, D = (np.asarray(m) for m in (L.A, L.B, L.C, L.D))
    if A.size == 0:
        return True
    try:
        K = np.linalg.solve(np.eye(n) + D, np.eye(n))  # u = -(I + D)^-1 C x
    except np.linalg.LinAlgError as exc:
        raise ParameterError(
            "L is ill-posed in negative unity feedback: I + D is singular"
        ) from exc
    Acl = A - B @ K @ C
    return bool(np.all(np.linalg.eigvals(Acl).real < -1e-9))


def _response_off_poles(L: ct.StateSpace, omega: NDArray, notes: list[str]):
    """L(jw) on the grid with the frequencies at poles of L dropped (noted in ``notes``)."""
    resp = frequency_response(L, omega)
    ok = np.all(np.isfinite(resp), axis=(0, 1))
    if not np.all(ok):
        k = np.count_nonzero(~ok)
        notes.append(f"{k} grid frequenc{'y' if k == 1 else 'ies'} at poles of L dropped")
        omega, resp = omega[ok], resp[:, :, ok]
        if omega.size < 2:
            raise ParameterError(
                f"omega leaves {omega.size} frequencies off the poles of L; need at least 2"
            )
    return omega, resp


def _axis_pole_brackets(L: ct.StateSpace, omega: NDArray) -> set[int]:
    """Indices k such that [omega[k], omega[k + 1]] encloses a pole of L on the jw axis."""
    A = np.asarray(L.A, float)
    if A.size == 0:
        return set()
    p = np.linalg.eigvals(A)
    on_axis = np.abs(p.real) <= _AXIS_TOL * np.maximum(1.0, np.abs(p))
    wp = np.abs(p.imag[on_axis])
    wp = wp[wp > 0]
    # a pole at a grid frequency blocks the brackets on both sides of it
    first = np.searchsorted(omega, wp, side="left") - 1
    last = np.searchsorted(omega, wp, side="right") - 1
    return {k for a, b in zip(first, last, strict=True) for k in range(max(a, 0), b + 1)}


#: brentq's iteration cap: enough for bisection across any bracket of doubles (a grid
#: may span 1e-300 .. 1e300 rad/s; scipy's default of 100 failed on [1, 5.7e27])
_ROOT_MAXITER = 2200


def _root(f, a: float, b: float) -> float:
    """The root of f in [a, b] (a sign change), to 1e-12 rad/s or double precision."""
    return brentq(f, a, b, xtol=1e-12, maxiter=_ROOT_MAXITER)


def _siso_crossings(L: ct.StateSpace, omega: NDArray, resp: NDArray):
    """Refined gain and phase crossover frequencies of a SISO loop."""
    A, B, C, D = _matrices(L)
    eye = np.eye(A.shape[0])
    blocked = _axis_pole_brackets(L, omega)

    def Ljw(w):
        if A.size == 0:
            return complex(D[0, 0])
        try:
            return complex((C @ np.linalg.solve(1j * w * eye - A, B))[0, 0] + D[0, 0])
        except np.linalg.LinAlgError as exc:
            raise ParameterError(f"L has a pole at jw = {w:g}j on the imaginary axis") from exc

    mag = np.abs(resp)
    wg = []
    for k in np.nonzero(np.diff(np.sign(mag - 1.0)))[0]:
        if k not in blocked:
            wg.append(_root(lambda w: abs(Ljw(w)) - 1.0, omega[k], omega[k + 1]))
    wp = []
    im = resp.imag
    for k in np.nonzero(np.diff(np.sign(im)))[0]:
        if k not in blocked and (resp[k].real < 0 or resp[k + 1].real < 0):
            w = _root(lambda w: Ljw(w).imag, omega[k], omega[k + 1])
            if Ljw(w).real < 0:
                wp.append(w)
    return wg, wp, Ljw


def _disk_margin_siso(resp: NDArray) -> tuple[float, float | None, float | None]:
    """Balanced (skew 0) disk margin from L(jw): alpha = min_w 1 / |S - 1/2|.

    The guaranteed gain range is [(2 - a)/(2 + a), (2 + a)/(2 - a)] and phase
    +-2 atan(a/2); the same numbers as ``ct.disk_margins(L, omega, skew=0)``
    (tested), without evaluating L again.
    """
    with np.errstate(divide="ignore", invalid="ignore"):  # 1 + L = 0 or S = 1/2 on the grid
        S = 1.0 / (1.0 + resp)
        alpha = float(np.min(1.0 / np.abs(S - 0.5)))
    dgm = (2 + alpha) / (2 - alpha) if alpha < 2 else np.inf
    dpm = float(np.degrees(2 * np.arctan(alpha / 2)))
    return alpha, (float(20 * np.log10(dgm)) if np.isfinite(dgm) else None), dpm


def _peak_sensitivity_siso(resp: NDArray, notes: list[str]) -> float | None:
    with np.errstate(divide="ignore"):
        ms = float(np.max(np.abs(1.0 / (1.0 + resp))))
    if not np.isfinite(ms):
        notes.append("1 + L(jw) = 0 on the grid")
    return _finite(ms)


def _mimo_margins(L, omega, resp, stable: bool, notes: list[str]) -> LoopMargins:
    """Peak sensitivity and (with slycot) the disk margin of a MIMO loop."""
    n = L.ninputs
    try:
        S = np.linalg.inv(np.eye(n)[None] + np.moveaxis(resp, 2, 0))  # (k, n, n)
        ms = float(np.max(np.linalg.svd(S, compute_uv=False)[:, 0]))
    except np.linalg.LinAlgError:
        ms = None
        notes.append("I + L(jw) is singular on the grid")
    try:
        dm, dgm, dpm = ct.disk_margins(L, omega, skew=0.0)
        dm, dgm, dpm = _finite(dm), _finite(dgm), _finite(dpm)  # DGM is in dB already
    except ct.ControlMIMONotImplemented:
        dm = dgm = dpm = None
        notes.append("MIMO disk margin needs slycot: pip install 'auvblocks[mimo]'")
    return LoopMargins(None, None, None, None, None, dm, dgm, dpm, ms, stable, "; ".join(notes))


def _siso_margins(L, omega, resp, stable: bool, notes: list[str]) -> LoopMargins:
    """Classical margins, delay margin, peak sensitivity and disk margin of a SISO loop."""
    wg, wp, Ljw = _siso_crossings(L, omega, resp)
    pm = wgc = dmargin = None
    if wg:
        pms = [
            (float((np.degrees(np.angle(Ljw(w))) + 180.0 + 180.0) % 360.0 - 180.0), w) for w in wg
        ]
        pm, wgc = min(pms, key=lambda p: abs(p[0]))
        dmargin = min((np.radians(p) if p > 0 else 0.0) / w for p, w in pms)
    else:
        notes.append("|L| never crosses 1")
    gm_db = wpc = None
    if wp:
        gms = [(float(-20 * np.log10(abs(Ljw(w)))), w) for w in wp]
        gm_db, wpc = min(gms, key=lambda g: abs(g[0]))
    else:
        notes.append("phase never crosses -180 deg")
    ms = _peak_sensitivity_siso(resp, notes)
    dm, dgm, dpm = _disk_margin_siso(resp)
    if not stable:
        notes.append("closed loop unstable")
    return LoopMargins(
        gm_db,
        pm,
        _finite(wgc),
        _finite(wpc),
        _finite(dmargin),
        dm,
        dgm,
        dpm,
        ms,
        stable,
        "; ".join(notes),
    )


def loop_margins(L: ct.StateSpace, omega: ArrayLike | None = None) -> LoopMargins:
    """Classical and disk margins of a loop from :func:`~auvblocks.linear.loop_transfer`.

    SISO: gain and phase margins with their crossovers (refined by root finding
    on the exact frequency response, checked against ``ct.stability_margins``
    in the tests), delay margin, peak sensitivity and the balanced disk margin of
    ``ct.disk_margins``. MIMO: peak sensitivity and, with slycot installed, the
    MIMO disk margin; the classical margins are None.

    Frequencies at which L has a pole are dropped from the grid, and no
    crossover is sought across a pole of L on the imaginary axis (see the module
    docstring); ``note`` says how many frequencies were dropped.

    Parameters
    ----------
    L : ct.StateSpace
        Loop transfer, negative-feedback convention; continuous time, square.
    omega : array_like, optional
        Frequency grid [rad/s]: a 1-D array of finite frequencies > 0, sorted and
        de-duplicated here, 2 to :data:`MAX_GRID_POINTS` of them; default
        :func:`default_omega`.

    Returns
    -------
    LoopMargins
        The margins, None where one does not exist (``note`` says why).

    Raises
    ------
    ParameterError
        For an ``L`` that is not a finite, square, continuous-time ct.StateSpace
        or is ill-posed in feedback, or a bad ``omega`` (the message names it),
        including one that leaves fewer than 2 frequencies off the poles of L.
    """
    _check_loop(L)
    omega = _margin_grid(omega)
    stable = _closed_loop_stable(L)
    notes: list[str] = []
    omega, resp = _response_off_poles(L, omega, notes)
    if not L.issiso():
        return _mimo_margins(L, omega, resp, stable, notes)
    return _siso_margins(L, omega, resp[0, 0], stable, notes)
