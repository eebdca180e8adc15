"""Fossen's kinematics and rigid-body helpers, as pure functions on arrays.

Names follow Fossen (2021), *Handbook of Marine Craft Hydrodynamics and Motion
Control*, 2nd ed.; book equation numbers are given in each docstring. Angles in
[rad], lengths in [m], forces in [N], moments in [N m]. Nothing here imports
python-control, and no function mutates its arguments. Arguments of the wrong type or
shape raise :class:`~auvblocks.exceptions.ParameterError`; NaN and inf propagate to the
result, as in numpy (a diverging simulation is reported by the simulator).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._checks import real, real_array
from ..exceptions import SingularityError
from . import kernels as _k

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
    """``a`` as a writable float64 vector of shape (n,); NaN propagates."""
    return np.array(real_array(a, name, (n,), finite=False))


def _num(value: float, name: str) -> float:
    """``value`` as a float (not a bool, str or array); NaN propagates."""
    return real(value, name, finite=False)


def _check_pitch(theta: float) -> float:
    cth = np.cos(theta)
    if abs(cth) < PITCH_SINGULARITY_TOL:
        raise SingularityError(
            f"zyx Euler kinematics are singular at theta = {np.degrees(theta):.6g} deg "
            "(|theta| = 90 deg); T(phi, theta) has no finite value there"
        )
    return cth


def Smtrx(a: ArrayLike) -> NDArray[np.float64]:
    """Skew-symmetric matrix S(a) with S(a) b = a x b (Fossen Eq. 2.10).

    Parameters
    ----------
    a : array_like, shape (3,)
        The vector a.

    Returns
    -------
    (3, 3) ndarray
        S(a) = -S(a)^T.
    """
    return _k.Smtrx(_vec(a, 3, "a"))


def Rzyx(phi: float, theta: float, psi: float) -> NDArray[np.float64]:
    """Rotation body -> NED for zyx Euler angles (Fossen Eq. 2.18).

    Parameters
    ----------
    phi, theta, psi : float
        Roll, pitch and yaw [rad].

    Returns
    -------
    (3, 3) ndarray
        R(phi, theta, psi), orthogonal with determinant 1.
    """
    return _k.Rzyx(_num(phi, "phi"), _num(theta, "theta"), _num(psi, "psi"))


def Tzyx(phi: float, theta: float) -> NDArray[np.float64]:
    """Euler-rate transform T(phi, theta) (Fossen Eq. 2.29).

    Parameters
    ----------
    phi, theta : float
        Roll and pitch [rad].

    Returns
    -------
    (3, 3) ndarray
        T with [phi, theta, psi]_dot = T(phi, theta) [p, q, r].

    Raises
    ------
    SingularityError
        If |theta| = 90 deg.
    """
    phi, theta = _num(phi, "phi"), _num(theta, "theta")
    _check_pitch(theta)
    return _k.Tzyx(phi, theta)


def Tzyx_inv(phi: float, theta: float) -> NDArray[np.float64]:
    """Inverse of :func:`Tzyx`; finite for every angle (Fossen Eq. 2.28).

    Parameters
    ----------
    phi, theta : float
        Roll and pitch [rad].

    Returns
    -------
    (3, 3) ndarray
        T^-1 with [p, q, r] = T^-1 [phi, theta, psi]_dot.
    """
    return _k.Tzyx_inv(_num(phi, "phi"), _num(theta, "theta"))


def J(eta: ArrayLike) -> NDArray[np.float64]:
    """6-DOF kinematic transform, eta_dot = J(eta) nu (Fossen Eq. 2.40).

    J = blkdiag(Rzyx(phi, theta, psi), Tzyx(phi, theta)).

    Parameters
    ----------
    eta : array_like, shape (6,)
        Position and attitude [x, y, z, phi, theta, psi] [m, rad].

    Returns
    -------
    (6, 6) ndarray
        J(eta).

    Raises
    ------
    SingularityError
        If |theta| = 90 deg.
    """
    eta = _vec(eta, 6, "eta")
    _check_pitch(eta[4])
    return _k.J(eta)


def J_inv(eta: ArrayLike) -> NDArray[np.float64]:
    """Inverse of :func:`J`: blkdiag(Rzyx^T, Tzyx^-1).

    Parameters
    ----------
    eta : array_like, shape (6,)
        Position and attitude [m, rad].

    Returns
    -------
    (6, 6) ndarray
        J(eta)^-1.

    Raises
    ------
    SingularityError
        At |theta| = 90 deg, where J itself does not exist, although the formula would
        still be finite.
    """
    eta = _vec(eta, 6, "eta")
    _check_pitch(eta[4])
    return _k.J_inv(eta)


def J_dot(eta: ArrayLike, nu: ArrayLike) -> NDArray[np.float64]:
    """Time derivative of J(eta) along eta_dot = J(eta) nu.

    d/dt R = R S(omega) (Fossen Eq. 2.56); d/dt T by the chain rule in phi, theta.

    Parameters
    ----------
    eta : array_like, shape (6,)
        Position and attitude [m, rad].
    nu : array_like, shape (6,)
        Body velocity [u, v, w, p, q, r] [m/s, rad/s].

    Returns
    -------
    (6, 6) ndarray
        d/dt J(eta) [1/s].

    Raises
    ------
    SingularityError
        If |theta| = 90 deg.
    """
    eta = _vec(eta, 6, "eta")
    nu = _vec(nu, 6, "nu")
    _check_pitch(eta[4])
    return _k.J_dot(eta, nu)


def J_inv_dot(eta: ArrayLike, nu: ArrayLike) -> NDArray[np.float64]:
    """Time derivative of J(eta)^-1 along eta_dot = J(eta) nu.

    d/dt R^T = -S(omega) R^T; d/dt T^-1 by the chain rule in phi, theta.
    Equal to -J^-1 (d/dt J) J^-1 (tested).

    Parameters
    ----------
    eta : array_like, shape (6,)
        Position and attitude [m, rad].
    nu : array_like, shape (6,)
        Body velocity [m/s, rad/s].

    Returns
    -------
    (6, 6) ndarray
        d/dt J(eta)^-1 [1/s].

    Raises
    ------
    SingularityError
        If |theta| = 90 deg.
    """
    eta = _vec(eta, 6, "eta")
    nu = _vec(nu, 6, "nu")
    _check_pitch(eta[4])
    return _k.J_inv_dot(eta, nu)


def m2c(M: ArrayLike, nu: ArrayLike) -> NDArray[np.float64]:
    """Coriolis-centripetal matrix C(nu) from a 6x6 mass matrix (Fossen Eq. 3.46).

    Uses the symmetric part of M; C(nu) is skew-symmetric, so nu^T C(nu) nu = 0.

    Parameters
    ----------
    M : array_like, shape (6, 6)
        Mass matrix [kg, kg m, kg m^2].
    nu : array_like, shape (6,)
        Body velocity [m/s, rad/s].

    Returns
    -------
    (6, 6) ndarray
        C(nu) [kg/s, kg m/s, kg m^2/s].
    """
    M = np.array(real_array(M, "M", (6, 6), finite=False))
    nu = _vec(nu, 6, "nu")
    return _k.m2c(M, nu)


def gvect(
    W: float, B: float, theta: float, phi: float, r_bg: ArrayLike, r_bb: ArrayLike
) -> NDArray[np.float64]:
    """Restoring forces and moments g(eta) of a submerged body (Fossen Eq. 4.6).

    Parameters
    ----------
    W, B : float
        Weight and buoyancy [N].
    theta, phi : float
        Pitch and roll [rad].
    r_bg, r_bb : array_like, shape (3,)
        Centres of gravity and buoyancy in the body frame [m].

    Returns
    -------
    (6,) ndarray
        g(eta) [N, N, N, N m, N m, N m].
    """
    r_bg = _vec(r_bg, 3, "r_bg")
    r_bb = _vec(r_bb, 3, "r_bb")
    return _k.gvect(_num(W, "W"), _num(B, "B"), _num(theta, "theta"), _num(phi, "phi"), r_bg, r_bb)
