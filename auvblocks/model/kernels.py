"""Compiled kernels: the physics of every block, in one numba-compatible module.

This is where the equations live. The public functions of :mod:`auvblocks.gnc`,
:mod:`auvblocks.plant`, :mod:`auvblocks.actuators` and
:mod:`auvblocks.controllers` validate their arguments and call these kernels;
the block factories call them through those functions, and the fused closed
loop (:mod:`auvblocks.fused`) calls them directly. So the granular diagram and
the fused system run the same arithmetic.

The kernels take plain float64 arrays and scalars (no dataclasses, no strings,
no argument checks) and never mutate their inputs. They are compiled with
``numba.njit(cache=True)``. Set the environment variable ``NUMBA_DISABLE_JIT=1``
to debug them as Python.

Units and symbols as in :mod:`auvblocks.gnc`; equation numbers are the paper's
(Macatangay et al. 2023) unless marked Fossen.
"""

from __future__ import annotations

import numba
import numpy as np


def jit(func):
    """Compile ``func`` in nopython mode, caching the machine code on disk.

    Parameters
    ----------
    func : callable
        A function of arrays and scalars that numba can compile.

    Returns
    -------
    numba dispatcher
    """
    return numba.njit(cache=True)(func)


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
    "damping_force",
    "fossen_rhs",
    "pid_law",
    "saturation_sum",
    "saturation_compensation",
    "saturation_aware_law",
    "actuator_rhs",
    "actuator_output",
    "actuator_mode_output",
    "actuator_forces",
    "allocate",
]


@jit
def _mv(A, x):
    """A @ x for a small dense matrix (a loop: faster than BLAS at 6 x 6)."""
    n, m = A.shape
    out = np.zeros(n)
    for i in range(n):
        acc = 0.0
        for j in range(m):
            acc += A[i, j] * x[j]
        out[i] = acc
    return out


@jit
def _mtv(A, x):
    """A.T @ x for a small dense matrix."""
    n, m = A.shape
    out = np.zeros(m)
    for j in range(m):
        acc = 0.0
        for i in range(n):
            acc += A[i, j] * x[i]
        out[j] = acc
    return out


@jit
def _mm(A, B):
    """A @ B for small dense matrices."""
    n, k = A.shape
    m = B.shape[1]
    out = np.zeros((n, m))
    for i in range(n):
        for j in range(m):
            acc = 0.0
            for r in range(k):
                acc += A[i, r] * B[r, j]
            out[i, j] = acc
    return out


@jit
def Smtrx(a):
    """S(a) with S(a) b = a x b (Fossen Eq. 2.10)."""
    S = np.zeros((3, 3))
    S[0, 1], S[0, 2] = -a[2], a[1]
    S[1, 0], S[1, 2] = a[2], -a[0]
    S[2, 0], S[2, 1] = -a[1], a[0]
    return S


@jit
def Rzyx(phi, theta, psi):
    """Rotation body -> NED for zyx Euler angles (Fossen Eq. 2.18)."""
    cphi, sphi = np.cos(phi), np.sin(phi)
    cth, sth = np.cos(theta), np.sin(theta)
    cpsi, spsi = np.cos(psi), np.sin(psi)
    R = np.empty((3, 3))
    R[0, 0] = cpsi * cth
    R[0, 1] = -spsi * cphi + cpsi * sth * sphi
    R[0, 2] = spsi * sphi + cpsi * cphi * sth
    R[1, 0] = spsi * cth
    R[1, 1] = cpsi * cphi + sphi * sth * spsi
    R[1, 2] = -cpsi * sphi + sth * spsi * cphi
    R[2, 0] = -sth
    R[2, 1] = cth * sphi
    R[2, 2] = cth * cphi
    return R


@jit
def Tzyx(phi, theta):
    """Euler-rate transform T(phi, theta) (Fossen Eq. 2.29); no singularity check."""
    cphi, sphi = np.cos(phi), np.sin(phi)
    cth = np.cos(theta)
    tth = np.sin(theta) / cth
    T = np.zeros((3, 3))
    T[0, 0], T[0, 1], T[0, 2] = 1.0, sphi * tth, cphi * tth
    T[1, 1], T[1, 2] = cphi, -sphi
    T[2, 1], T[2, 2] = sphi / cth, cphi / cth
    return T


@jit
def Tzyx_inv(phi, theta):
    """Inverse of T(phi, theta) (Fossen Eq. 2.28)."""
    cphi, sphi = np.cos(phi), np.sin(phi)
    cth, sth = np.cos(theta), np.sin(theta)
    T = np.zeros((3, 3))
    T[0, 0], T[0, 2] = 1.0, -sth
    T[1, 1], T[1, 2] = cphi, cth * sphi
    T[2, 1], T[2, 2] = -sphi, cth * cphi
    return T


@jit
def J(eta):
    """J(eta) = blkdiag(Rzyx, Tzyx) (Fossen Eq. 2.40); no singularity check."""
    out = np.zeros((6, 6))
    out[:3, :3] = Rzyx(eta[3], eta[4], eta[5])
    out[3:, 3:] = Tzyx(eta[3], eta[4])
    return out


@jit
def J_inv(eta):
    """J(eta)^-1 = blkdiag(Rzyx^T, Tzyx^-1)."""
    out = np.zeros((6, 6))
    out[:3, :3] = Rzyx(eta[3], eta[4], eta[5]).T
    out[3:, 3:] = Tzyx_inv(eta[3], eta[4])
    return out


@jit
def J_dot(eta, nu):
    """d/dt J(eta) along eta_dot = J nu: R S(omega) (Fossen Eq. 2.56) and d/dt T."""
    phi, theta, psi = eta[3], eta[4], eta[5]
    omega = nu[3:].copy()
    rates = _mv(Tzyx(phi, theta), omega)
    phid, thd = rates[0], rates[1]
    cphi, sphi = np.cos(phi), np.sin(phi)
    cth, sth = np.cos(theta), np.sin(theta)
    tth = sth / cth
    c2 = cth * cth
    out = np.zeros((6, 6))
    out[:3, :3] = _mm(Rzyx(phi, theta, psi), Smtrx(omega))
    out[3, 4] = cphi * tth * phid + sphi * thd / c2
    out[3, 5] = -sphi * tth * phid + cphi * thd / c2
    out[4, 4] = -sphi * phid
    out[4, 5] = -cphi * phid
    out[5, 4] = (cphi * phid * cth + sphi * sth * thd) / c2
    out[5, 5] = (-sphi * phid * cth + cphi * sth * thd) / c2
    return out


@jit
def J_inv_dot(eta, nu):
    """d/dt J(eta)^-1 along eta_dot = J nu: -S(omega) R^T and d/dt T^-1."""
    phi, theta, psi = eta[3], eta[4], eta[5]
    omega = nu[3:].copy()
    rates = _mv(Tzyx(phi, theta), omega)
    phid, thd = rates[0], rates[1]
    cphi, sphi = np.cos(phi), np.sin(phi)
    cth, sth = np.cos(theta), np.sin(theta)
    out = np.zeros((6, 6))
    out[:3, :3] = -_mm(Smtrx(omega), Rzyx(phi, theta, psi).T)
    out[3, 5] = -cth * thd
    out[4, 4] = -sphi * phid
    out[4, 5] = -sth * sphi * thd + cth * cphi * phid
    out[5, 4] = -cphi * phid
    out[5, 5] = -sth * cphi * thd - cth * sphi * phid
    return out


@jit
def m2c(M, nu):
    """Coriolis-centripetal matrix C(nu) from the symmetric part of M (Fossen Eq. 3.46)."""
    Ms = 0.5 * (M + M.T)
    a = _mv(Ms[:3, :3].copy(), nu[:3].copy()) + _mv(Ms[:3, 3:].copy(), nu[3:].copy())
    b = _mv(Ms[3:, :3].copy(), nu[:3].copy()) + _mv(Ms[3:, 3:].copy(), nu[3:].copy())
    C = np.zeros((6, 6))
    Sa = Smtrx(a)
    C[:3, 3:] = -Sa
    C[3:, :3] = -Sa
    C[3:, 3:] = -Smtrx(b)
    return C


@jit
def gvect(W, B, theta, phi, r_bg, r_bb):
    """Restoring forces and moments g(eta) of a submerged body (Fossen Eq. 4.6)."""
    xg, yg, zg = r_bg[0], r_bg[1], r_bg[2]
    xb, yb, zb = r_bb[0], r_bb[1], r_bb[2]
    cth, sth = np.cos(theta), np.sin(theta)
    cphi, sphi = np.cos(phi), np.sin(phi)
    g = np.empty(6)
    g[0] = (W - B) * sth
    g[1] = -(W - B) * cth * sphi
    g[2] = -(W - B) * cth * cphi
    g[3] = -(yg * W - yb * B) * cth * cphi + (zg * W - zb * B) * cth * sphi
    g[4] = (zg * W - zb * B) * sth + (xg * W - xb * B) * cth * cphi
    g[5] = -(xg * W - xb * B) * cth * sphi - (yg * W - yb * B) * sth
    return g


@jit
def damping_force(D_lin, D_quad, nu, v):
    """D(nu) v with D(nu) = diag(D_lin) + diag(D_quad |nu|) (Table 2)."""
    return (D_lin + D_quad * np.abs(nu)) * v


@jit
def fossen_rhs(eta, nu, tau, Delta, M, M_inv, D_lin, D_quad, coriolis, restoring, W, B, r_bg, r_bb):
    """(eta_dot, nu_dot) of M nu_dot + C nu + D nu + g = tau + J^T Delta, eta_dot = J nu.

    ``coriolis`` and ``restoring`` are flags: 0 for zero (Table 2), 1 for Fossen's
    m2c / gvect.
    """
    Jm = J(eta)
    force = tau + _mtv(Jm, Delta) - damping_force(D_lin, D_quad, nu, nu)
    if coriolis != 0:
        force = force - _mv(m2c(M, nu), nu)
    if restoring != 0:
        force = force - gvect(W, B, eta[4], eta[3], r_bg, r_bb)
    return _mv(Jm, nu), _mv(M_inv, force)


@jit
def pid_law(
    eta, nu, eta_d, eta_d_dot, eta_d_ddot, Delta_hat, M, D_lin, D_quad, Kp, Lam, Kd, coriolis
):
    """Model-based PID of Eq. 3; returns (tau_c, s). See :func:`auvblocks.controllers.pid_law`."""
    Jm = J(eta)
    Ji = J_inv(eta)
    Jid = J_inv_dot(eta, nu)
    eta_t = eta - eta_d
    eta_t_dot = _mv(Jm, nu) - eta_d_dot
    eta_r_dot = eta_d_dot - Lam * eta_t
    nu_r = _mv(Ji, eta_r_dot)
    nu_r_dot = _mv(Jid, eta_r_dot) + _mv(Ji, eta_d_ddot - Lam * eta_t_dot)
    s = eta_t_dot + Lam * eta_t
    tau_c = _mv(M, nu_r_dot) + damping_force(D_lin, D_quad, nu, nu_r)
    if coriolis != 0:
        tau_c = tau_c + _mv(m2c(M, nu), nu_r)
    tau_c = tau_c - _mtv(Jm, Kp * eta_t + Kd * s + Delta_hat)
    return tau_c, s


@jit
def saturation_sum(F, F_dot, limits, k, lam):
    """Sigma = sum_i k_i exp(lam (F_i^2 - lim_i^2)) 2 lam F_i F_dot_i (Eq. 30)."""
    total = 0.0
    for i in range(F.shape[0]):
        total += (
            k[i] * np.exp(lam * (F[i] * F[i] - limits[i] * limits[i])) * 2.0 * lam * F[i] * F_dot[i]
        )
    return total


@jit
def saturation_compensation(s, sigma, eps):
    """s / (|s|^2 + eps) * sigma."""
    return s * (sigma / (np.dot(s, s) + eps))


@jit
def saturation_aware_law(
    eta,
    nu,
    eta_d,
    eta_d_dot,
    eta_d_ddot,
    Delta_hat,
    F,
    F_dot,
    M,
    D_lin,
    D_quad,
    Kp,
    Lam,
    Kd,
    coriolis,
    limits,
    k,
    lam,
    eps,
):
    """Eq. 30: Eq. 3 minus J^T s / (|s|^2 + eps) Sigma; returns (tau_c, s)."""
    tau_c, s = pid_law(
        eta, nu, eta_d, eta_d_dot, eta_d_ddot, Delta_hat, M, D_lin, D_quad, Kp, Lam, Kd, coriolis
    )
    sigma = saturation_sum(F, F_dot, limits, k, lam)
    return tau_c - _mtv(J(eta), saturation_compensation(s, sigma, eps)), s


@jit
def actuator_rhs(xi, xi_dot, u, healthy, a1, a2, limit, filter_first):
    """(xi_dot, xi_ddot) of 1/(1 + a1 s + a2 s^2) (Eqs. 37-39).

    ``filter_first`` True: the filter is driven by the raw command
    ("filter_then_saturate"); False: by the saturated command (as printed).
    A failed actuator (healthy < 0.5) is frozen.
    """
    if healthy < 0.5:
        return 0.0, 0.0
    drive = u if filter_first else min(max(u, -limit), limit)
    return xi_dot, (drive - xi - a1 * xi_dot) / a2


@jit
def actuator_output(xi, xi_dot, healthy, limit, filter_first):
    """(F, F_dot) of one actuator: zero when failed; clipped, with zero rate, at the limit
    when ``filter_first``."""
    if healthy < 0.5:
        return 0.0, 0.0
    if not filter_first or abs(xi) < limit:
        return xi, xi_dot
    return np.copysign(limit, xi), 0.0


@jit
def actuator_mode_output(xi, xi_dot, mode, limit):
    """(F, F_dot) of a healthy "filter_then_saturate" actuator in a limit mode.

    ``mode`` 0 (inside): (xi, xi_dot), xi clipped at +-1.5 limit (only trial iterates of
    an integrator get there); +1 / -1 (at a limit): (+-limit, 0).
    """
    if mode == 0.0:
        return min(max(xi, -1.5 * limit), 1.5 * limit), xi_dot
    return np.copysign(limit, mode), 0.0


@jit
def actuator_forces(F_f, F_a, M_y, L_f, L_a):
    """tau = [0, 0, F_f + F_a, 0, M_y + L_a F_a - L_f F_f, 0] (Eq. 13)."""
    tau = np.zeros(6)
    tau[2] = F_f + F_a
    tau[4] = M_y + L_a * F_a - L_f * F_f
    return tau


@jit
def allocate(B, tauc_Z, tauc_M):
    """u = B [tauc_Z, tauc_M] for a (3, 2) allocation matrix B_bar (Eqs. 14, 18)."""
    u = np.empty(3)
    for i in range(3):
        u[i] = B[i, 0] * tauc_Z + B[i, 1] * tauc_M
    return u
