"""Frozen, self-validating parameter sets: the vehicle and the controller gains.

``paper_vehicle()`` and ``paper_gains()`` return Table 2 of Macatangay et al.
(2023) exactly. Arrays are stored read-only; every field is checked in
``__post_init__`` and a bad value raises :class:`ParameterError` naming the
field, the value and what was expected.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._checks import real, real_array, shown
from ..exceptions import ParameterError

__all__ = [
    "Vehicle",
    "Gains",
    "paper_vehicle",
    "paper_gains",
    "PAPER_M",
    "MAX_FORCE",
    "MAX_MASS",
    "MAX_LENGTH",
    "MAX_SPEED",
    "LAG_BOUNDS",
    "MAX_LAG_POLE",
    "MAX_GAIN",
]

#: Table 2 mass matrix (rigid body + added mass) [kg, kg m, kg m^2], row by row.
PAPER_M = (
    (132.6, 3.0, 4.0, 0.0, 0.0, 0.0),
    (3.0, 584.8, 1.0, 0.0, 0.0, 0.0),
    (4.0, 1.0, 494.0, 0.0, 0.0, 0.0),
    (0.0, 0.0, 0.0, 22.7, 6.0, 12.0),
    (0.0, 0.0, 0.0, 6.0, 233.4, 9.0),
    (0.0, 0.0, 0.0, 12.0, 9.0, 203.3),
)


#: Largest thruster or surface limit, weight or buoyancy, and damping coefficient accepted
#: [N, N m, N s/m, N s^2/m^2]: beyond it a run is no longer physical, only stiff.
MAX_FORCE = 1e9

#: Largest magnitude of a mass-matrix entry accepted [kg, kg m, kg m^2].
MAX_MASS = 1e9

#: Largest thruster lever arm and centre-of-gravity/buoyancy coordinate accepted [m].
MAX_LENGTH = 1e3

#: Largest surface reference speed accepted [m/s].
MAX_SPEED = 1e2

#: Bounds of each coefficient of an actuator lag 1 / (1 + a1 s + a2 s^2) [s, s^2].
LAG_BOUNDS = (1e-6, 1e3)

#: Largest magnitude of a pole of an actuator lag accepted [rad/s]: a faster lag makes the
#: closed loop so stiff that a run does not finish (``thruster_tf=(1e-9, 1e-12)`` hung).
MAX_LAG_POLE = 1e3

#: Largest gain accepted (every entry of Kp, Lambda, Kd and every scalar gain): above it a
#: run is stiff beyond any integrator's reach (``Kd=1e300`` hung).
MAX_GAIN = 1e9


def _set(obj: object, name: str, value: object) -> None:
    object.__setattr__(obj, name, value)


def _lag(value: object, name: str) -> tuple[float, float]:
    """A pair (a1, a2) of bounded, positive lag coefficients with poles below MAX_LAG_POLE."""
    if not isinstance(value, (tuple, list, np.ndarray)) or np.ndim(value) != 1 or len(value) != 2:
        raise ParameterError(f"{name} must be a pair (a1 [s], a2 [s^2]), got {shown(value)}")
    lo, hi = LAG_BOUNDS
    a1 = real(value[0], f"{name}[0] (a1 [s])", lo=lo, hi=hi)
    a2 = real(value[1], f"{name}[1] (a2 [s^2])", lo=lo, hi=hi)
    fastest = float(np.abs(np.roots([a2, a1, 1.0])).max())
    if fastest > MAX_LAG_POLE:
        raise ParameterError(
            f"{name} = ({a1:g}, {a2:g}) has a pole at {fastest:.3g} rad/s; the fastest pole of "
            f"1 / (1 + a1 s + a2 s^2) must be <= {MAX_LAG_POLE:g} rad/s"
        )
    return a1, a2


@dataclass(frozen=True, eq=False)
class Vehicle:
    """Hull, hydrodynamics and actuators of the hybrid AUV (Table 2, Eqs. 1, 13, 36-39).

    Every field is checked when the vehicle is built (and again by :meth:`replace`): a
    wrong type (a bool or a str where a number is meant, a bool, str or object array), a
    wrong shape, NaN or inf, or a value outside the bounds below raises
    :class:`~auvblocks.exceptions.ParameterError` naming the field, the value received and
    what was expected. Arrays are copied and stored read-only.

    Attributes
    ----------
    M : (6, 6) ndarray
        Mass matrix incl. added mass [kg, kg m, kg m^2]; symmetric positive definite,
        entries at most :data:`MAX_MASS` in magnitude.
    D_lin, D_quad : (6,) ndarray
        Linear [N s/m] and quadratic [N s^2/m^2] damping: D(nu) = diag(D_lin) +
        diag(D_quad * |nu|); each entry in [0, :data:`MAX_FORCE`].
    L_f, L_a : float
        Distance of the front and aft vertical thrusters from the body origin [m];
        in (0, :data:`MAX_LENGTH`].
    F_lim, M_lim : float
        Symmetric limits of each thruster [N] and of the control surface [N m] (Eq. 36);
        in (0, :data:`MAX_FORCE`].
    thruster_tf, surface_tf : tuple of float
        Second-order actuator lags 1 / (1 + a1 s + a2 s^2) (Eqs. 37-39) as (a1 [s],
        a2 [s^2]); each coefficient in :data:`LAG_BOUNDS` = [1e-6, 1e3] and the fastest
        pole at most :data:`MAX_LAG_POLE` [rad/s].
    W, B : float
        Weight and buoyancy [N], used only when restoring forces are switched on;
        in [0, :data:`MAX_FORCE`].
    r_bg, r_bb : (3,) ndarray
        Centres of gravity and buoyancy [m], body frame; each coordinate at most
        :data:`MAX_LENGTH` in magnitude.
    surface_ref_speed : float
        Surge speed [m/s] at which the control surface has its nominal authority,
        used only when surface authority is scaled with speed squared (flight);
        in (0, :data:`MAX_SPEED`].
    limits : (3,) ndarray
        Limits of [F_f, F_a, M_y] [N, N, N m] (a property).
    """

    M: NDArray[np.float64]
    D_lin: NDArray[np.float64]
    D_quad: NDArray[np.float64]
    L_f: float = 1.0
    L_a: float = 1.5
    F_lim: float = 50.0
    M_lim: float = 30.0
    thruster_tf: tuple[float, float] = (0.3, 0.0125)
    surface_tf: tuple[float, float] = (0.6, 0.05)
    W: float = 0.0
    B: float = 0.0
    r_bg: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    r_bb: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    surface_ref_speed: float = 1.0

    def __post_init__(self) -> None:
        M = real_array(self.M, "Vehicle.M", (6, 6), lo=-MAX_MASS, hi=MAX_MASS)
        if not np.allclose(M, M.T, rtol=0, atol=1e-9 * max(1.0, np.abs(M).max())):
            raise ParameterError(
                f"Vehicle.M must be symmetric, got M - M^T max {np.abs(M - M.T).max():.3g}"
            )
        eig = np.linalg.eigvalsh(M)
        if eig.min() <= 0:
            raise ParameterError(
                f"Vehicle.M must be positive definite, got smallest eigenvalue {eig.min():.6g}"
            )
        _set(self, "M", M)
        for name in ("D_lin", "D_quad"):
            a = real_array(getattr(self, name), f"Vehicle.{name}", (6,), lo=0.0, hi=MAX_FORCE)
            _set(self, name, a)
        bounds = {
            "L_f": MAX_LENGTH,
            "L_a": MAX_LENGTH,
            "F_lim": MAX_FORCE,
            "M_lim": MAX_FORCE,
            "surface_ref_speed": MAX_SPEED,
        }
        for name, hi in bounds.items():
            value = real(getattr(self, name), f"Vehicle.{name}", lo=0.0, lo_open=True, hi=hi)
            _set(self, name, value)
        for name in ("W", "B"):
            _set(self, name, real(getattr(self, name), f"Vehicle.{name}", lo=0.0, hi=MAX_FORCE))
        for name in ("thruster_tf", "surface_tf"):
            _set(self, name, _lag(getattr(self, name), f"Vehicle.{name}"))
        for name in ("r_bg", "r_bb"):
            a = real_array(getattr(self, name), f"Vehicle.{name}", (3,), lo=-MAX_LENGTH)
            if np.any(a > MAX_LENGTH):
                raise ParameterError(
                    f"Vehicle.{name} must be <= {MAX_LENGTH:g} elementwise, got {a.tolist()}"
                )
            _set(self, name, a)

    @property
    def limits(self) -> NDArray[np.float64]:
        """(3,) ndarray: limits of [F_f, F_a, M_y] [N, N, N m]."""
        return np.array([self.F_lim, self.F_lim, self.M_lim])

    def damping(self, nu: ArrayLike) -> NDArray[np.float64]:
        """Damping matrix D(nu) = diag(D_lin) + diag(D_quad * |nu|) (Table 2).

        Parameters
        ----------
        nu : array_like, shape (6,)
            Body velocity [u, v, w, p, q, r] [m/s, rad/s].

        Returns
        -------
        (6, 6) ndarray
            D(nu) [N s/m, N m s/rad].
        """
        nu = real_array(nu, "nu", (6,))
        return np.diag(self.D_lin + self.D_quad * np.abs(nu))

    def replace(self, **changes: Any) -> Vehicle:
        """A copy with some fields changed, validated again.

        Parameters
        ----------
        **changes
            New values of fields, by name (``F_lim=40.0``).

        Returns
        -------
        Vehicle
            The new vehicle; ``self`` is unchanged.

        Raises
        ------
        ParameterError
            If a new value is invalid, or a name is not a field of Vehicle.
        """
        return _replace(self, changes)


def _replace(obj: Vehicle | Gains, changes: dict[str, Any]) -> Any:
    names = {f.name for f in dataclasses.fields(obj)}
    if unknown := sorted(set(changes) - names):
        raise ParameterError(
            f"{type(obj).__name__} has no field(s) {unknown}; its fields are {sorted(names)}"
        )
    return dataclasses.replace(obj, **changes)


@dataclass(frozen=True, eq=False)
class Gains:
    """Gains of the model-based PID (Eq. 3-4) and of the saturation terms (Eq. 30).

    Every field is checked when the gains are built (and again by :meth:`replace`): a
    wrong type, a wrong shape, NaN or inf, a negative value, or one above
    :data:`MAX_GAIN` = 1e9 raises :class:`~auvblocks.exceptions.ParameterError` naming
    the field, the value received and what was expected. Arrays are copied and stored
    read-only.

    Attributes
    ----------
    Kp, Lambda, Kd : (6,) ndarray
        Diagonals of the proportional [N/m, N m/rad], Lambda [1/s] and derivative
        [N s/m, N m s/rad] gain matrices; each entry in [0, :data:`MAX_GAIN`].
    gamma : float
        Disturbance-estimate adaptation gain of Eq. 4; in [0, :data:`MAX_GAIN`].
    k_f, k_a, k_y : float
        Weights of the exponential saturation terms (Eq. 26); in [0, :data:`MAX_GAIN`].
    lam : float
        Sensitivity lambda of the exponential terms [1/N^2]; in (0, :data:`MAX_GAIN`].
    eps : float
        Regularisation of s / (|s|^2 + eps) in Eq. 30 [(m/s)^2]; in
        (0, :data:`MAX_GAIN`].
    k : (3,) ndarray
        Saturation weights [k_f, k_a, k_y] (a property).
    """

    Kp: NDArray[np.float64]
    Lambda: NDArray[np.float64]
    Kd: NDArray[np.float64]
    gamma: float = 0.0
    k_f: float = 15.0
    k_a: float = 15.0
    k_y: float = 25.0
    lam: float = 0.1
    eps: float = 1e-6

    def __post_init__(self) -> None:
        for name in ("Kp", "Lambda", "Kd"):
            a = real_array(getattr(self, name), f"Gains.{name}", (6,), lo=0.0, hi=MAX_GAIN)
            _set(self, name, a)
        for name in ("gamma", "k_f", "k_a", "k_y"):
            _set(self, name, real(getattr(self, name), f"Gains.{name}", lo=0.0, hi=MAX_GAIN))
        for name in ("lam", "eps"):
            value = real(getattr(self, name), f"Gains.{name}", lo=0.0, lo_open=True, hi=MAX_GAIN)
            _set(self, name, value)

    @property
    def k(self) -> NDArray[np.float64]:
        """(3,) ndarray: saturation weights [k_f, k_a, k_y]."""
        return np.array([self.k_f, self.k_a, self.k_y])

    def replace(self, **changes: Any) -> Gains:
        """A copy with some fields changed, validated again.

        Parameters
        ----------
        **changes
            New values of fields, by name (``gamma=0.5``).

        Returns
        -------
        Gains
            The new gains; ``self`` is unchanged.

        Raises
        ------
        ParameterError
            If a new value is invalid, or a name is not a field of Gains.
        """
        return _replace(self, changes)


@functools.cache
def paper_vehicle() -> Vehicle:
    """The vehicle of Table 2 of Macatangay et al. (2023).

    C = 0 and g = 0 (W = B = 0), L_f = 1 m, L_a = 1.5 m, limits 50 N and 30 N m, and
    the actuator lags of Eqs. 37-39.

    Returns
    -------
    Vehicle
        One instance, made once (it is immutable: ``replace`` gives changed copies).
    """
    return Vehicle(
        M=PAPER_M,
        D_lin=(1.5, 7.5, 5.5, 1.0, 35.0, 40.0),
        D_quad=(33.0, 341.8, 285.5, 10.0, 352.0, 437.0),
        L_f=1.0,
        L_a=1.5,
        F_lim=50.0,
        M_lim=30.0,
    )


@functools.cache
def paper_gains() -> Gains:
    """The controller gains of Table 2 of Macatangay et al. (2023).

    ``eps = 1e-6`` is this toolkit's regularisation, not the paper's.

    Returns
    -------
    Gains
        One instance, made once (it is immutable: ``replace`` gives changed copies).
    """
    return Gains(
        Kp=(0.0, 0.0, 1.0, 0.0, 10.0, 0.0),
        Lambda=(0.0, 0.0, 0.01, 0.0, 1.0, 0.0),
        Kd=(0.0, 0.0, 5.0, 0.0, 50.0, 0.0),
        gamma=0.0,
        k_f=15.0,
        k_a=15.0,
        k_y=25.0,
        lam=0.1,
        eps=1e-6,
    )
