"""Frozen, self-validating parameter sets: the vehicle and the controller gains.

``paper_vehicle()`` and ``paper_gains()`` return Table 2 of Macatangay et al.
(2023) exactly. Arrays are stored read-only; every field is checked in
``__post_init__`` and a bad value raises :class:`ParameterError` naming the
field, the value and what was expected.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..exceptions import ParameterError

__all__ = ["Vehicle", "Gains", "paper_vehicle", "paper_gains", "PAPER_M"]

#: Table 2 mass matrix (rigid body + added mass) [kg, kg m, kg m^2], row by row.
PAPER_M = (
    (132.6, 3.0, 4.0, 0.0, 0.0, 0.0),
    (3.0, 584.8, 1.0, 0.0, 0.0, 0.0),
    (4.0, 1.0, 494.0, 0.0, 0.0, 0.0),
    (0.0, 0.0, 0.0, 22.7, 6.0, 12.0),
    (0.0, 0.0, 0.0, 6.0, 233.4, 9.0),
    (0.0, 0.0, 0.0, 12.0, 9.0, 203.3),
)


def _array(obj, name: str, shape: tuple[int, ...]) -> NDArray[np.float64]:
    try:
        a = np.array(obj, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"{name} must be numeric with shape {shape}, got {obj!r}") from exc
    if a.shape != shape:
        raise ParameterError(f"{name} must have shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ParameterError(f"{name} must be finite, got {a.tolist()}")
    a.setflags(write=False)
    return a


def _scalar(value, name: str, *, positive: bool = False, nonneg: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"{name} must be a real number, got {value!r}") from exc
    if not np.isfinite(v):
        raise ParameterError(f"{name} must be finite, got {v}")
    if positive and v <= 0:
        raise ParameterError(f"{name} must be > 0, got {v}")
    if nonneg and v < 0:
        raise ParameterError(f"{name} must be >= 0, got {v}")
    return v


def _set(obj, name, value):
    object.__setattr__(obj, name, value)


@dataclass(frozen=True, eq=False)
class Vehicle:
    """Hull, hydrodynamics and actuators of the hybrid AUV (Table 2, Eqs. 1, 13, 36-39).

    Attributes
    ----------
    M : (6, 6) array
        Mass matrix incl. added mass [kg, kg m, kg m^2]; symmetric positive definite.
    D_lin, D_quad : (6,) array
        Linear [N s/m] and quadratic [N s^2/m^2] damping: D(nu) = diag(D_lin) +
        diag(D_quad * |nu|).
    L_f, L_a : float
        Distance of the front and aft vertical thrusters from the body origin [m].
    F_lim, M_lim : float
        Symmetric limits of each thruster [N] and of the control surface [N m] (Eq. 36).
    thruster_tf, surface_tf : (a1, a2)
        Second-order actuator lags 1 / (1 + a1 s + a2 s^2) (Eqs. 37-39) [s, s^2].
    W, B : float
        Weight and buoyancy [N], used only when restoring forces are switched on.
    r_bg, r_bb : (3,) array
        Centres of gravity and buoyancy [m], body frame.
    surface_ref_speed : float
        Surge speed [m/s] at which the control surface has its nominal authority,
        used only when surface authority is scaled with speed squared (flight).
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

    def __post_init__(self):
        M = _array(self.M, "Vehicle.M", (6, 6))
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
            a = _array(getattr(self, name), f"Vehicle.{name}", (6,))
            if np.any(a < 0):
                raise ParameterError(f"Vehicle.{name} must be >= 0 elementwise, got {a.tolist()}")
            _set(self, name, a)
        for name in ("L_f", "L_a", "F_lim", "M_lim", "surface_ref_speed"):
            _set(self, name, _scalar(getattr(self, name), f"Vehicle.{name}", positive=True))
        for name in ("W", "B"):
            _set(self, name, _scalar(getattr(self, name), f"Vehicle.{name}", nonneg=True))
        for name in ("thruster_tf", "surface_tf"):
            tf = getattr(self, name)
            try:
                n = len(tuple(tf)) if not isinstance(tf, str) else -1
            except TypeError:  # a scalar or None: not a pair
                n = -1
            if n != 2:
                raise ParameterError(f"Vehicle.{name} must be (a1, a2), got {tf!r}")
            a1, a2 = (_scalar(c, f"Vehicle.{name}", positive=True) for c in tf)
            _set(self, name, (a1, a2))
        for name in ("r_bg", "r_bb"):
            _set(self, name, _array(getattr(self, name), f"Vehicle.{name}", (3,)))

    @property
    def limits(self) -> NDArray[np.float64]:
        """Limits of [F_f, F_a, M_y] [N, N, N m]."""
        return np.array([self.F_lim, self.F_lim, self.M_lim])

    def damping(self, nu) -> NDArray[np.float64]:
        """D(nu) = diag(D_lin) + diag(D_quad * |nu|) (Table 2)."""
        return np.diag(self.D_lin + self.D_quad * np.abs(nu))

    def replace(self, **changes) -> Vehicle:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True, eq=False)
class Gains:
    """Gains of the model-based PID (Eq. 3-4) and of the saturation terms (Eq. 30).

    Attributes
    ----------
    Kp, Lambda, Kd : (6,) array
        Diagonals of the proportional [N/m, N m/rad], Lambda [1/s] and derivative
        [N s/m, N m s/rad] gain matrices; non-negative.
    gamma : float
        Disturbance-estimate adaptation gain of Eq. 4; >= 0.
    k_f, k_a, k_y : float
        Weights of the exponential saturation terms (Eq. 26); >= 0.
    lam : float
        Sensitivity lambda of the exponential terms [1/N^2]; > 0.
    eps : float
        Regularisation of s / (|s|^2 + eps) in Eq. 30 [(m/s)^2]; > 0.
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

    def __post_init__(self):
        for name in ("Kp", "Lambda", "Kd"):
            a = _array(getattr(self, name), f"Gains.{name}", (6,))
            if np.any(a < 0):
                raise ParameterError(f"Gains.{name} must be >= 0 elementwise, got {a.tolist()}")
            _set(self, name, a)
        for name in ("gamma", "k_f", "k_a", "k_y"):
            _set(self, name, _scalar(getattr(self, name), f"Gains.{name}", nonneg=True))
        for name in ("lam", "eps"):
            _set(self, name, _scalar(getattr(self, name), f"Gains.{name}", positive=True))

    @property
    def k(self) -> NDArray[np.float64]:
        """Saturation weights [k_f, k_a, k_y]."""
        return np.array([self.k_f, self.k_a, self.k_y])

    def replace(self, **changes) -> Gains:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)


def paper_vehicle() -> Vehicle:
    """The vehicle of Table 2: C = 0, g = 0, L_f = 1 m, L_a = 1.5 m, 50 N / 30 N m."""
    return Vehicle(
        M=PAPER_M,
        D_lin=(1.5, 7.5, 5.5, 1.0, 35.0, 40.0),
        D_quad=(33.0, 341.8, 285.5, 10.0, 352.0, 437.0),
        L_f=1.0,
        L_a=1.5,
        F_lim=50.0,
        M_lim=30.0,
    )


def paper_gains() -> Gains:
    """The gains of Table 2 (eps = 1e-6 is this toolkit's regularisation, not the paper's)."""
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
