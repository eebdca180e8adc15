"""Actuator map (Eq. 13) and control allocation (Eqs. 14, 18)."""

from __future__ import annotations

import math

import control as ct
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._checks import choice
from ..exceptions import ParameterError
from ..model import kernels as _k
from ..model.allocation import bounded_allocate_kernel
from ..model.params import Vehicle
from ..model.signals import (
    COMMANDS,
    DELTA_SIGNAL,
    FAULT_STATES,
    K_HAT,
    MAIN_THRUST,
    OUTPUTS,
    TAU,
    fault_index,
)
from ._kernel import BlockKernel, Kind, kernel_system

__all__ = [
    "FAULT_STATES",
    "SURFACE_AUTHORITY_OPTIONS",
    "surface_authority_gain",
    "actuator_forces",
    "configuration_matrix",
    "allocation_matrix",
    "pseudo_inverse_matrix",
    "fault_state",
    "actuator_map",
    "fault_tolerant_allocation",
    "nominal_allocation",
    "pseudo_inverse_allocation",
    "ALLOCATION_MATRICES",
    "LOOP_METHODS",
    "allocation_block",
]

#: How the control surface's moment scales with surge speed (see :func:`actuator_map`).
SURFACE_AUTHORITY_OPTIONS = ("constant", "speed_squared")


def actuator_forces(F: ArrayLike, L_f: float, L_a: float) -> NDArray[np.float64]:
    """tau = [0, 0, F_f + F_a, 0, M_y + L_a F_a - L_f F_f, 0] (Eq. 13).

    Heave is positive down and pitch positive nose-up, so the aft thruster
    (behind the origin) pitches the nose up.

    Parameters
    ----------
    F : array_like, shape (3,)
        Actuator outputs [F_f, F_a, M_y] [N, N, N m].
    L_f, L_a : float
        Lever arms of the front and aft thrusters [m].

    Returns
    -------
    (6,) array
        Generalised force tau [N, N, N, N m, N m, N m].
    """
    F_f, F_a, M_y = (float(f) for f in F)
    return _k.actuator_forces(F_f, F_a, M_y, float(L_f), float(L_a))


def configuration_matrix(L_f: float, L_a: float) -> NDArray[np.float64]:
    """T with [tau_Z, tau_M] = T [F_f, F_a, M_y] (the non-zero rows of Eq. 13).

    Parameters
    ----------
    L_f, L_a : float
        Lever arms of the front and aft thrusters [m].

    Returns
    -------
    (2, 3) array
    """
    return np.array([[1.0, 1.0, 0.0], [-L_f, L_a, 1.0]])


def fault_state(delta: float) -> int:
    """Validate a fault state: 0 (none), 1 (aft), 2 (surface) or 3 (front failed).

    Parameters
    ----------
    delta : int
        The fault state (:data:`auvblocks.model.signals.FAULT_STATES`).

    Returns
    -------
    int
    """
    states = ", ".join(f"{k} ({v[0]})" for k, v in FAULT_STATES.items())
    if isinstance(delta, (bool, np.bool_, str, bytes)):
        raise ParameterError(f"delta must be one of {states}, got {delta!r}")
    try:
        d = float(delta)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"delta must be one of {states}, got {delta!r}") from exc
    k = int(round(d)) if math.isfinite(d) else -1
    if k not in FAULT_STATES or abs(d - k) > 1e-9:
        raise ParameterError(
            f"delta must be one of {states}, got {delta!r}; there is no allocation for any "
            "other fault state"
        )
    return k


def allocation_matrix(delta: float, L_f: float, L_a: float) -> NDArray[np.float64]:
    """B_bar(delta), with [u_f, u_a, u_y] = B_bar [tau_c_Z, tau_c_M] (Eqs. 14, 18).

    delta = 0: thrust split so that the thrusters make no moment, surface makes
    the moment; delta = 1: the front thruster makes all heave and the surface
    cancels its moment; delta = 2: the thrusters make heave and moment; delta = 3
    (front thruster failed, not in the paper): the aft thruster makes all heave
    and the surface cancels its moment, u_y = tau_M - L_a tau_Z.

    Parameters
    ----------
    delta : int
        Fault state.
    L_f, L_a : float
        Lever arms of the front and aft thrusters [m].

    Returns
    -------
    (3, 2) array
    """
    k = fault_state(delta)
    L = L_f + L_a
    if k == 0:
        return np.array([[L_a / L, 0.0], [L_f / L, 0.0], [0.0, 1.0]])
    if k == 1:
        return np.array([[1.0, 0.0], [0.0, 0.0], [L_f, 1.0]])
    if k == 3:
        return np.array([[0.0, 0.0], [1.0, 0.0], [-L_a, 1.0]])
    return np.array([[L_a, -1.0], [L_f, 1.0], [0.0, 0.0]]) / L


def pseudo_inverse_matrix(delta: float, L_f: float, L_a: float) -> NDArray[np.float64]:
    """Moore-Penrose allocation pinv(T W(delta)) with the failed actuator's column removed.

    Parameters
    ----------
    delta : int
        Fault state.
    L_f, L_a : float
        Lever arms of the front and aft thrusters [m].

    Returns
    -------
    (3, 2) array
    """
    k = fault_state(delta)
    T = configuration_matrix(L_f, L_a)
    failed = fault_index(FAULT_STATES[k][1])
    if failed is not None:
        T = T.copy()
        T[:, failed] = 0.0
    return np.linalg.pinv(T)


def surface_authority_gain(
    u: float, ref_speed: float, surface_authority: str = "constant"
) -> float:
    """Factor on the control surface's moment: 1, or (u / ref_speed)^2.

    Parameters
    ----------
    u : float
        Surge speed [m/s].
    ref_speed : float
        Speed at which the surface has its nominal authority [m/s]
        (``Vehicle.surface_ref_speed``).
    surface_authority : {"constant", "speed_squared"}
        ``"constant"`` is the paper's model (the surface makes M_y at any speed);
        ``"speed_squared"`` makes it a lifting surface: no moment at hover.

    Returns
    -------
    float
    """
    if surface_authority == "constant":
        return 1.0
    return (u / ref_speed) ** 2


def actuator_map(
    vehicle: Vehicle,
    *,
    main_thruster: bool = False,
    surface_authority: str = "constant",
    name: str = "actuator_map",
) -> ct.NonlinearIOSystem:
    """Static block F_f, F_a, M_y -> tau_X .. tau_N (Eq. 13).

    Parameters
    ----------
    vehicle : Vehicle
        Supplies L_f, L_a and ``surface_ref_speed``.
    main_thruster : bool
        If True the block has an extra input ``X_main`` [N], the surge force of
        the main thruster (Figure 3), and tau_X = X_main. Default False: the
        paper's Eq. 13, tau_X = 0.
    surface_authority : {"constant", "speed_squared"}
        If ``"speed_squared"`` the block has an extra input ``u`` [m/s] and the
        surface's moment is (u / surface_ref_speed)^2 M_y. Default: constant, as
        in the paper.
    name : str
        Block name.

    Returns
    -------
    ct.NonlinearIOSystem

    Notes
    -----
    Inputs ``F_f F_a M_y`` [N, N, N m] (+ ``X_main``, ``u``); outputs ``tau_X .. tau_N``.
    With the defaults the block is exactly Eq. 13.
    """
    choice(surface_authority, "surface_authority", SURFACE_AUTHORITY_OPTIONS)
    inputs = list(OUTPUTS)
    i_x = i_u = -1
    if main_thruster:
        i_x = len(inputs)
        inputs.append(MAIN_THRUST)
    if surface_authority != "constant":
        i_u = len(inputs)
        inputs.append("u")
    params = [vehicle.L_f, vehicle.L_a, vehicle.surface_ref_speed, i_x, i_u]
    kernel = BlockKernel(Kind.ACTUATOR_MAP, params, actuator_map_output)
    return kernel_system(kernel, inputs=inputs, outputs=TAU, name=name)


@_k.jit
def actuator_map_output(t, x, u, p, w, y):
    """Eq. 13; p = [L_f, L_a, surface reference speed, index of X_main, index of u]."""
    i_x, i_u = int(p[3]), int(p[4])
    M_y = u[2]
    if i_u >= 0:
        ratio = u[i_u] / p[2]
        M_y = M_y * ratio**2
    tau = _k.actuator_forces(u[0], u[1], M_y, p[0], p[1])
    for i in range(6):
        y[i] = tau[i]
    if i_x >= 0:
        y[0] = u[i_x]


#: The allocation methods the loop runs (and their kernel code): the switched matrices
#: of Eqs. 14/18 and the pseudo-inverse (by the detected fault state delta), and the
#: effectiveness-aware and bounded methods of :mod:`auvblocks.allocation` (by the
#: detected effectiveness k_hat), all compiled.
LOOP_METHODS = {
    "nominal": 0,
    "fault_tolerant": 1,
    "pseudo_inverse": 2,
    "weighted_pseudo_inverse": 3,
    "redistributed": 4,
    "daisy_chain": 5,
    "bounded_least_squares": 6,
    "qp": 6,
}

# parameter layout: [code, L_f, L_a, lim_f, lim_a, lim_y, B_bar(0..3) (4 x 6)]
_B0 = 6


@_k.jit
def _effective(p, u):
    """T diag(k_hat) from the lever arms in p and the k_hat inputs u[3:6]."""
    Tk = np.empty((2, 3))
    Tk[0, 0], Tk[0, 1], Tk[0, 2] = u[3], u[4], 0.0
    Tk[1, 0], Tk[1, 1], Tk[1, 2] = -p[1] * u[3], p[2] * u[4], u[5]
    return Tk


@_k.jit
def _pinv_columns(Tk, use):
    """pinv of Tk with the columns not in ``use`` set to zero (their rows come out zero)."""
    A = Tk.copy()
    for j in range(3):
        if not use[j]:
            A[0, j] = 0.0
            A[1, j] = 0.0
    return np.linalg.pinv(A)


@_k.jit
def _redistributed(Tk, k, lim, tau, y):
    free = k > 0.0
    for j in range(3):
        y[j] = 0.0
    for _ in range(4):
        if not free.any():
            break
        rest = tau.copy()
        for j in range(3):
            if not free[j]:
                rest[0] -= Tk[0, j] * y[j]
                rest[1] -= Tk[1, j] * y[j]
        P = _pinv_columns(Tk, free)
        for j in range(3):
            if free[j]:
                y[j] = P[j, 0] * rest[0] + P[j, 1] * rest[1]
        over = False
        for j in range(3):
            if free[j] and abs(y[j]) > lim[j]:
                y[j] = np.copysign(lim[j], y[j])
                free[j] = False
                over = True
        if not over:
            break


@_k.jit
def _daisy_chain(Tk, k, lim, tau, y):
    y[2] = min(max(tau[1] / k[2], -lim[2]), lim[2]) if k[2] > 0.0 else 0.0
    rest0 = tau[0] - Tk[0, 2] * y[2]
    rest1 = tau[1] - Tk[1, 2] * y[2]
    use = np.array([k[0] > 0.0, k[1] > 0.0, False])
    P = _pinv_columns(Tk, use)
    for j in range(2):
        v = P[j, 0] * rest0 + P[j, 1] * rest1
        y[j] = min(max(v, -lim[j]), lim[j])


@_k.jit
def allocation_output(t, x, u, p, w, y):
    """u_cmd from [tauc_Z, tauc_M, delta, k_hat_f, k_hat_a, k_hat_y] by the method p[0].

    Methods 0-2 switch a matrix B_bar(delta) (a delta other than 0-3 gives NaN: there
    is no allocation for it); 3 is the effectiveness-weighted pseudo-inverse; 4 the
    redistributed pseudo-inverse; 5 the daisy chain; 6 the exact bounded least squares.
    """
    code = int(p[0])
    if code <= 2:
        d = u[2]
        if not (d == 0.0 or d == 1.0 or d == 2.0 or d == 3.0):
            for i in range(3):
                y[i] = np.nan
            return
        k = int(d)
        B = _k.sub(p, _B0 + 6 * k, _B0 + 6 * k + 6).reshape((3, 2))
        for i in range(3):
            y[i] = B[i, 0] * u[0] + B[i, 1] * u[1]
        return
    Tk = _effective(p, u)
    tau = np.array([u[0], u[1]])
    kh = _k.sub(u, 3, 6)
    lim = _k.sub(p, 3, 6)
    if code == 3:
        P = _pinv_columns(Tk, kh > 0.0)
        for i in range(3):
            y[i] = P[i, 0] * tau[0] + P[i, 1] * tau[1]
    elif code == 4:
        _redistributed(Tk, kh.copy(), lim, tau, y)
    elif code == 5:
        _daisy_chain(Tk, kh, lim, tau, y)
    else:
        bounded_allocate_kernel(Tk, tau, -lim, lim, y)


#: allocation name -> B_bar(delta) for delta = 0, 1, 2, 3 (the switched methods)
ALLOCATION_MATRICES = {
    "nominal": lambda delta, L_f, L_a: allocation_matrix(0, L_f, L_a),
    "fault_tolerant": allocation_matrix,
    "pseudo_inverse": pseudo_inverse_matrix,
}


def allocation_block(
    vehicle: Vehicle, method: str = "fault_tolerant", *, name: str = "allocation"
) -> ct.NonlinearIOSystem:
    """The allocation block of any loop method (:data:`LOOP_METHODS`).

    Parameters
    ----------
    vehicle : Vehicle
        The controller's model: lever arms L_f, L_a and the actuator limits.
    method : str
        A key of :data:`LOOP_METHODS`.
    name : str
        Block name.

    Returns
    -------
    ct.NonlinearIOSystem
        Inputs ``tauc_Z`` [N], ``tauc_M`` [N m], ``delta`` and ``k_hat_f``,
        ``k_hat_a``, ``k_hat_y`` (the detected state); outputs ``u_f``, ``u_a`` [N],
        ``u_y`` [N m].
    """
    choice(method, "allocation", tuple(LOOP_METHODS))
    switched = ALLOCATION_MATRICES.get(method, allocation_matrix)
    mats = [switched(k, vehicle.L_f, vehicle.L_a) for k in sorted(FAULT_STATES)]
    params = np.concatenate(
        [[LOOP_METHODS[method], vehicle.L_f, vehicle.L_a], vehicle.limits]
        + [m.ravel() for m in mats]
    )
    kernel = BlockKernel(Kind.ALLOCATION, params, allocation_output)
    return kernel_system(
        kernel, inputs=["tauc_Z", "tauc_M", DELTA_SIGNAL, *K_HAT], outputs=COMMANDS, name=name
    )


def _switched_allocation(method: str, vehicle: Vehicle, name: str) -> ct.NonlinearIOSystem:
    return allocation_block(vehicle, method, name=name)


def fault_tolerant_allocation(
    vehicle: Vehicle, *, name: str = "allocation"
) -> ct.NonlinearIOSystem:
    """u = B_bar(delta) [tauc_Z, tauc_M], switched by the ``delta`` input (Eq. 18).

    Parameters
    ----------
    vehicle : Vehicle
        Supplies L_f and L_a.
    name : str
        Block name.

    Returns
    -------
    ct.NonlinearIOSystem

    Notes
    -----
    inputs ``tauc_Z`` [N], ``tauc_M`` [N m], ``delta`` [-]; outputs ``u_f``,
    ``u_a`` [N], ``u_y`` [N m]. A ``delta`` other than 0, 1, 2 or 3 (the detector
    makes only those) gives NaN commands: there is no allocation for it.
    """
    return _switched_allocation("fault_tolerant", vehicle, name)


def pseudo_inverse_allocation(
    vehicle: Vehicle, *, name: str = "allocation"
) -> ct.NonlinearIOSystem:
    """u = pinv(T W(delta)) [tauc_Z, tauc_M]: the least-norm alternative to Eq. 18.

    Parameters
    ----------
    vehicle : Vehicle
        Supplies L_f and L_a.
    name : str
        Block name.

    Returns
    -------
    ct.NonlinearIOSystem
    """
    return _switched_allocation("pseudo_inverse", vehicle, name)


def nominal_allocation(vehicle: Vehicle, *, name: str = "allocation") -> ct.NonlinearIOSystem:
    """The fixed faultless allocation B_bar(0) of Eq. 14 (the baseline's).

    It has a ``delta`` input, like the switched allocations, and ignores it.

    Parameters
    ----------
    vehicle : Vehicle
        Supplies L_f and L_a.
    name : str
        Block name.

    Returns
    -------
    ct.NonlinearIOSystem
    """
    return _switched_allocation("nominal", vehicle, name)
