"""Fossen's kinematics and rigid-body helpers, as pure functions on arrays.

Names follow Fossen (2021), *Handbook of Marine Craft Hydrodynamics and Motion
Control*, 2nd ed.; book equation numbers are given in each docstring. Angles in
[rad], lengths in [m], forces in [N], moments in [N m]. Nothing here imports
python-control, and no function mutates its arguments.
"""

# ruff: noqa: N802, N803, N806  (Fossen's matrix names are upper case)

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .exceptions import ParameterError, SingularityError

__all__ = [
    "Smtrx", "Rzyx", "Tzyx", "Tzyx_inv", "J", "J_inv", "J_dot", "J_inv_dot",
    "m2c", "gvect", "PITCH_SINGULARITY_TOL",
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
    a1, a2, a3 = _vec(a, 3, "a")
    return np.array([[0.0, -a3, a2], [a3, 0.0, -a1], [-a2, a1, 0.0]])


def Rzyx(phi: float, theta: float, psi: float) -> NDArray[np.float64]:
    """Rotation body -> NED for zyx Euler angles [rad] (Fossen Eq. 2.18)."""
    cphi, sphi = np.cos(phi), np.sin(phi)
    cth, sth = np.cos(theta), np.sin(theta)
    cpsi, spsi = np.cos(psi), np.sin(psi)
    return np.array(
        [
            [cpsi * cth, -spsi * cphi + cpsi * sth * sphi, spsi * sphi + cpsi * cphi * sth],
            [spsi * cth, cpsi * cphi + sphi * sth * spsi, -cpsi * sphi + sth * spsi * cphi],
            [-sth, cth * sphi, cth * cphi],
        ]
    )


def Tzyx(phi: float, theta: float) -> NDArray[np.float64]:
    """Euler-rate transform: [phi, theta, psi]_dot = T(phi, theta) [p, q, r] (Eq. 2.29).

    Raises
    ------
    SingularityError
        If |theta| = 90 deg.
    """
    cth = _check_pitch(theta)
    cphi, sphi = np.cos(phi), np.sin(phi)
    tth = np.sin(theta) / cth
    return np.array(
        [[1.0, sphi * tth, cphi * tth], [0.0, cphi, -sphi], [0.0, sphi / cth, cphi / cth]]
    )


def Tzyx_inv(phi: float, theta: float) -> NDArray[np.float64]:
    """Inverse of :func:`Tzyx`; finite for every angle (Fossen Eq. 2.28)."""
    cphi, sphi = np.cos(phi), np.sin(phi)
    cth, sth = np.cos(theta), np.sin(theta)
    return np.array([[1.0, 0.0, -sth], [0.0, cphi, cth * sphi], [0.0, -sphi, cth * cphi]])


def J(eta: ArrayLike) -> NDArray[np.float64]:
    """6-DOF kinematic transform, eta_dot = J(eta) nu (Fossen Eq. 2.40).

    J = blkdiag(Rzyx(phi, theta, psi), Tzyx(phi, theta)).
    """
    _, _, _, phi, theta, psi = _vec(eta, 6, "eta")
    out = np.zeros((6, 6))
    out[:3, :3] = Rzyx(phi, theta, psi)
    out[3:, 3:] = Tzyx(phi, theta)
    return out


def J_inv(eta: ArrayLike) -> NDArray[np.float64]:
    """Inverse of :func:`J`: blkdiag(Rzyx^T, Tzyx^-1).

    Raises :class:`SingularityError` at |theta| = 90 deg, where J itself does
    not exist, although the formula would still be finite.
    """
    _, _, _, phi, theta, psi = _vec(eta, 6, "eta")
    _check_pitch(theta)
    out = np.zeros((6, 6))
    out[:3, :3] = Rzyx(phi, theta, psi).T
    out[3:, 3:] = Tzyx_inv(phi, theta)
    return out


def J_dot(eta: ArrayLike, nu: ArrayLike) -> NDArray[np.float64]:
    """Time derivative of J(eta) along eta_dot = J(eta) nu.

    d/dt R = R S(omega) (Fossen Eq. 2.56); d/dt T by the chain rule in phi, theta.
    """
    eta = _vec(eta, 6, "eta")
    nu = _vec(nu, 6, "nu")
    phi, theta, psi = eta[3:]
    omega = nu[3:]
    cth = _check_pitch(theta)
    phid, thd, _ = Tzyx(phi, theta) @ omega
    cphi, sphi = np.cos(phi), np.sin(phi)
    sth = np.sin(theta)
    tth = sth / cth
    c2 = cth * cth
    dT = np.array(
        [
            [0.0, cphi * tth * phid + sphi * thd / c2, -sphi * tth * phid + cphi * thd / c2],
            [0.0, -sphi * phid, -cphi * phid],
            [
                0.0,
                (cphi * phid * cth + sphi * sth * thd) / c2,
                (-sphi * phid * cth + cphi * sth * thd) / c2,
            ],
        ]
    )
    out = np.zeros((6, 6))
    out[:3, :3] = Rzyx(phi, theta, psi) @ Smtrx(omega)
    out[3:, 3:] = dT
    return out


def J_inv_dot(eta: ArrayLike, nu: ArrayLike) -> NDArray[np.float64]:
    """Time derivative of J(eta)^-1 along eta_dot = J(eta) nu.

    d/dt R^T = -S(omega) R^T; d/dt T^-1 by the chain rule in phi, theta.
    Equal to -J^-1 (d/dt J) J^-1 (tested).
    """
    eta = _vec(eta, 6, "eta")
    nu = _vec(nu, 6, "nu")
    phi, theta, psi = eta[3:]
    omega = nu[3:]
    phid, thd, _ = Tzyx(phi, theta) @ omega
    cphi, sphi = np.cos(phi), np.sin(phi)
    cth, sth = np.cos(theta), np.sin(theta)
    dTi = np.array(
        [
            [0.0, 0.0, -cth * thd],
            [0.0, -sphi * phid, -sth * sphi * thd + cth * cphi * phid],
            [0.0, -cphi * phid, -sth * cphi * thd - cth * sphi * phid],
        ]
    )
    out = np.zeros((6, 6))
    out[:3, :3] = -Smtrx(omega) @ Rzyx(phi, theta, psi).T
    out[3:, 3:] = dTi
    return out


def m2c(M: ArrayLike, nu: ArrayLike) -> NDArray[np.float64]:
    """Coriolis-centripetal matrix C(nu) from a 6x6 mass matrix (Fossen Eq. 3.46).

    Uses the symmetric part of M; C(nu) is skew-symmetric, so nu^T C(nu) nu = 0.
    """
    M = np.asarray(M, dtype=float)
    if M.shape != (6, 6):
        raise ParameterError(f"M must have shape (6, 6), got {M.shape}")
    nu = _vec(nu, 6, "nu")
    Ms = 0.5 * (M + M.T)
    a = Ms[:3, :3] @ nu[:3] + Ms[:3, 3:] @ nu[3:]
    b = Ms[3:, :3] @ nu[:3] + Ms[3:, 3:] @ nu[3:]
    C = np.zeros((6, 6))
    Sa = Smtrx(a)
    C[:3, 3:] = -Sa
    C[3:, :3] = -Sa
    C[3:, 3:] = -Smtrx(b)
    return C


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
    xg, yg, zg = _vec(r_bg, 3, "r_bg")
    xb, yb, zb = _vec(r_bb, 3, "r_bb")
    cth, sth = np.cos(theta), np.sin(theta)
    cphi, sphi = np.cos(phi), np.sin(phi)
    return np.array(
        [
            (W - B) * sth,
            -(W - B) * cth * sphi,
            -(W - B) * cth * cphi,
            -(yg * W - yb * B) * cth * cphi + (zg * W - zb * B) * cth * sphi,
            (zg * W - zb * B) * sth + (xg * W - xb * B) * cth * cphi,
            -(xg * W - xb * B) * cth * sphi - (yg * W - yb * B) * sth,
        ]
    )
