"""Actuator map (Eq. 13) and control allocation (Eqs. 14, 18)."""

from __future__ import annotations

import math

import control as ct
import numpy as np
from numpy.typing import NDArray

from .._checks import choice
from ..exceptions import ParameterError
from ..model import kernels as _k
from ..model.params import Vehicle
from ..model.signals import COMMANDS, DELTA_SIGNAL, MAIN_THRUST, OUTPUTS, TAU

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
]

#: How the control surface's moment scales with surge speed (see :func:`actuator_map`).
SURFACE_AUTHORITY_OPTIONS = ("constant", "speed_squared")

#: delta -> (meaning, index of the failed actuator in [F_f, F_a, M_y] or None)
FAULT_STATES = {
    0: ("faultless", None),
    1: ("aft thruster failed", 1),
    2: ("control surface failed", 2),
}


def actuator_forces(F, L_f: float, L_a: float) -> NDArray[np.float64]:
    """tau = [0, 0, F_f + F_a, 0, M_y + L_a F_a - L_f F_f, 0] (Eq. 13).

    ``F`` is [F_f, F_a, M_y] [N, N, N m]. Heave is positive down and pitch
    positive nose-up, so the aft thruster (behind the origin) pitches the nose up.
    """
    F_f, F_a, M_y = (float(f) for f in F)
    return _k.actuator_forces(F_f, F_a, M_y, float(L_f), float(L_a))


def configuration_matrix(L_f: float, L_a: float) -> NDArray[np.float64]:
    """T with [tau_Z, tau_M] = T [F_f, F_a, M_y] (the non-zero rows of Eq. 13)."""
    return np.array([[1.0, 1.0, 0.0], [-L_f, L_a, 1.0]])


def fault_state(delta) -> int:
    """Validate a fault state: 0 (none), 1 (aft failed) or 2 (surface failed)."""
    try:
        d = float(delta)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"delta must be 0, 1 or 2, got {delta!r}") from exc
    k = int(round(d)) if math.isfinite(d) else -1
    if k not in FAULT_STATES or abs(d - k) > 1e-9:
        raise ParameterError(
            f"delta must be 0 (faultless), 1 (aft failed) or 2 (surface failed), got {delta!r};"
            " there is no allocation for any other fault state"
        )
    return k


def allocation_matrix(delta, L_f: float, L_a: float) -> NDArray[np.float64]:
    """B_bar(delta), with [u_f, u_a, u_y] = B_bar [tau_c_Z, tau_c_M] (Eqs. 14, 18).

    delta = 0: thrust split so that the thrusters make no moment, surface makes
    the moment; delta = 1: the front thruster makes all heave and the surface
    cancels its moment; delta = 2: the thrusters make heave and moment.
    """
    k = fault_state(delta)
    L = L_f + L_a
    if k == 0:
        return np.array([[L_a / L, 0.0], [L_f / L, 0.0], [0.0, 1.0]])
    if k == 1:
        return np.array([[1.0, 0.0], [0.0, 0.0], [L_f, 1.0]])
    return np.array([[L_a, -1.0], [L_f, 1.0], [0.0, 0.0]]) / L


def pseudo_inverse_matrix(delta, L_f: float, L_a: float) -> NDArray[np.float64]:
    """Moore-Penrose allocation pinv(T W(delta)) with the failed actuator's column removed."""
    k = fault_state(delta)
    T = configuration_matrix(L_f, L_a)
    failed = FAULT_STATES[k][1]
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

    Notes
    -----
    Inputs ``F_f F_a M_y`` [N, N, N m] (+ ``X_main``, ``u``); outputs ``tau_X .. tau_N``.
    With the defaults the block is exactly Eq. 13.
    """
    choice(surface_authority, "surface_authority", SURFACE_AUTHORITY_OPTIONS)
    L_f, L_a, ref = vehicle.L_f, vehicle.L_a, vehicle.surface_ref_speed
    inputs = list(OUTPUTS)
    if main_thruster:
        inputs.append(MAIN_THRUST)
    i_u = None
    if surface_authority != "constant":
        i_u = len(inputs)
        inputs.append("u")
    i_x = 3 if main_thruster else None

    def outfcn(t, x, u, params):
        F = u[:3]
        if i_u is not None:
            F = np.array(
                [F[0], F[1], F[2] * surface_authority_gain(u[i_u], ref, surface_authority)]
            )
        tau = actuator_forces(F, L_f, L_a)
        if i_x is not None:
            tau[0] = u[i_x]
        return tau

    return ct.nlsys(None, outfcn, inputs=inputs, outputs=list(TAU), name=name)


def _switched_allocation(matrix_of, vehicle, name):
    L_f, L_a = vehicle.L_f, vehicle.L_a
    mats = {k: matrix_of(k, L_f, L_a) for k in FAULT_STATES}

    def outfcn(t, x, u, params):
        return _k.allocate(mats[fault_state(u[2])], float(u[0]), float(u[1]))

    return ct.nlsys(
        None, outfcn, inputs=["tauc_Z", "tauc_M", DELTA_SIGNAL], outputs=list(COMMANDS), name=name
    )


def fault_tolerant_allocation(vehicle: Vehicle, *, name: str = "allocation"):
    """u = B_bar(delta) [tauc_Z, tauc_M], switched by the ``delta`` input (Eq. 18).

    Notes
    -----
    inputs ``tauc_Z`` [N], ``tauc_M`` [N m], ``delta`` [-]; outputs ``u_f``,
    ``u_a`` [N], ``u_y`` [N m]. A delta other than 0, 1, 2 raises ParameterError.
    """
    return _switched_allocation(allocation_matrix, vehicle, name)


def pseudo_inverse_allocation(vehicle: Vehicle, *, name: str = "allocation"):
    """u = pinv(T W(delta)) [tauc_Z, tauc_M]: the least-norm alternative to Eq. 18."""
    return _switched_allocation(pseudo_inverse_matrix, vehicle, name)


def nominal_allocation(vehicle: Vehicle, *, name: str = "allocation"):
    """The fixed faultless allocation B_bar(0) of Eq. 14 (the baseline's).

    It has a ``delta`` input, like the switched allocations, and ignores it.
    """
    B0 = allocation_matrix(0, vehicle.L_f, vehicle.L_a)

    def outfcn(t, x, u, params):
        return _k.allocate(B0, float(u[0]), float(u[1]))

    return ct.nlsys(
        None, outfcn, inputs=["tauc_Z", "tauc_M", DELTA_SIGNAL], outputs=list(COMMANDS), name=name
    )
