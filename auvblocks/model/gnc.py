"""Fossen's kinematics and rigid-body helpers, as pure functions on arrays.

Names follow Fossen (2021), *Handbook of Marine Craft Hydrodynamics and Motion
Control*, 2nd ed.; book equation numbers are given in each docstring. Angles in
[rad], lengths in [m], forces in [N], moments in [N m]. Nothing here imports
python-control, and no function mutates its arguments.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import ParameterError, SingularityError
from ..model import kernels as _k

__all__ = [
    "Smtrx",
    "Rzyx",
    "Tzyx",
    "Tzyx_inv",
    "J",
    "J_inv",
    "J_dot",
    "J_inv_dot",
    "m2c",
    "gvect",
    "PITCH_SINGULARITY_TOL",
]

#: |cos(theta)| below this is treated as the zyx singularity (|theta| = 90 deg).
PITCH_SINGULARITY_TOL = 1e-9


def _vec(a: ArrayLike, n: int, name: str) -> NDArray[np.float64]:
    v = np.asarray(a, dtype=float)
    if v.shape != (n,):
        raise ParameterError(f"{name} must have shape ({n},), got {v.shape}")
    return v


def _check_pitch(theta: float) -> float:
    cth = np.cos(theta)
    if abs(cth) < PITCH_SINGULARITY_TOL:
        raise SingularityError(
            f"zyx Euler kinematics are singular at theta = {np.degrees(theta):.6g} deg "
            "(|theta| = 90 deg); T(phi, theta) has no finite value there"
        )
    return cth


def Smtrx(a: ArrayLike) -> NDArray[np.float64]:
    """Skew-symmetric matrix S(a) with S(a) b = a x b (Fossen Eq. 2.10)."""
    return _k.Smtrx(_vec(a, 3, "a"))


def Rzyx(phi: float, theta: float, psi: float) -> NDArray[np.float64]:
    """Rotation body -> NED for zyx Euler angles [rad] (Fossen Eq. 2.18)."""
    return _k.Rzyx(float(phi), float(theta), float(psi))


def Tzyx(phi: float, theta: float) -> NDArray[np.float64]:
    """Euler-rate transform: [phi, theta, psi]_dot = T(phi, theta) [p, q, r] (Eq. 2.29).

    Raises
    ------
    SingularityError
        If |theta| = 90 deg.
    """
    _check_pitch(theta)
    return _k.Tzyx(float(phi), float(theta))


def Tzyx_inv(phi: float, theta: float) -> NDArray[np.float64]:
    """Inverse of :func:`Tzyx`; finite for every angle (Fossen Eq. 2.28)."""
    return _k.Tzyx_inv(float(phi), float(theta))


def J(eta: ArrayLike) -> NDArray[np.float64]:
    """6-DOF kinematic transform, eta_dot = J(eta) nu (Fossen Eq. 2.40).

    J = blkdiag(Rzyx(phi, theta, psi), Tzyx(phi, theta)).
    """
    eta = _vec(eta, 6, "eta")
    _check_pitch(eta[4])
    return _k.J(eta)


def J_inv(eta: ArrayLike) -> NDArray[np.float64]:
    """Inverse of :func:`J`: blkdiag(Rzyx^T, Tzyx^-1).

    Raises :class:`SingularityError` at |theta| = 90 deg, where J itself does
    not exist, although the formula would still be finite.
    """
    eta = _vec(eta, 6, "eta")
    _check_pitch(eta[4])
    return _k.J_inv(eta)


def J_dot(eta: ArrayLike, nu: ArrayLike) -> NDArray[np.float64]:
    """Time derivative of J(eta) along eta_dot = J(eta) nu.

    d/dt R = R S(omega) (Fossen Eq. 2.56); d/dt T by the chain rule in phi, theta.
    """
    eta = _vec(eta, 6, "eta")
    nu = _vec(nu, 6, "nu")
    _check_pitch(eta[4])
    return _k.J_dot(eta, nu)


def J_inv_dot(eta: ArrayLike, nu: ArrayLike) -> NDArray[np.float64]:
    """Time derivative of J(eta)^-1 along eta_dot = J(eta) nu.

    d/dt R^T = -S(omega) R^T; d/dt T^-1 by the chain rule in phi, theta.
    Equal to -J^-1 (d/dt J) J^-1 (tested).
    """
    eta = _vec(eta, 6, "eta")
    nu = _vec(nu, 6, "nu")
    _check_pitch(eta[4])
    return _k.J_inv_dot(eta, nu)


def m2c(M: ArrayLike, nu: ArrayLike) -> NDArray[np.float64]:
    """Coriolis-centripetal matrix C(nu) from a 6x6 mass matrix (Fossen Eq. 3.46).

    Uses the symmetric part of M; C(nu) is skew-symmetric, so nu^T C(nu) nu = 0.
    """
    M = np.asarray(M, dtype=float)
    if M.shape != (6, 6):
        raise ParameterError(f"M must have shape (6, 6), got {M.shape}")
    nu = _vec(nu, 6, "nu")
    return _k.m2c(np.ascontiguousarray(M), nu)


def gvect(W: float, B: float, theta: float, phi: float, r_bg: ArrayLike, r_bb: ArrayLike):
    """Restoring forces and moments g(eta) of a submerged body (Fossen Eq. 4.6).

    Parameters
    ----------
    W, B : float
        Weight and buoyancy [N].
    theta, phi : float
        Pitch and roll [rad].
    r_bg, r_bb : array_like, shape (3,)
        Centres of gravity and buoyancy in the body frame [m].
    """
    r_bg = _vec(r_bg, 3, "r_bg")
    r_bb = _vec(r_bb, 3, "r_bb")
    return _k.gvect(float(W), float(B), float(theta), float(phi), r_bg, r_bb)
