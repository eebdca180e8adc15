"""The allocation-free kernels the blocks run, against the matrix forms of gnc.

:mod:`auvblocks.model.kernels` computes Eq. 3, Eq. 30 and Eq. 1 without forming
J(eta): it applies the attitude blocks R, T and T^-1 one at a time, in place.
Here each is held to the same physics written with the full 6 x 6 matrices of
:mod:`auvblocks.model.gnc` (J, J^-1, d/dt J^-1, m2c, gvect), on drawn states,
references, gains and mass matrices, both with and without the C and g terms.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from auvblocks.model import gnc
from auvblocks.model import kernels as k

LIMITS, WEIGHTS = np.array([50.0, 50.0, 30.0]), np.array([1.0, 0.5, 2.0])


def _reference_pid(eta, nu, eta_d, eta_d_dot, eta_d_ddot, delta_hat, M, dl, dq, kp, lam, kd, cor):
    """Eq. 3 with full matrices."""
    J, Ji, Jid = gnc.J(eta), gnc.J_inv(eta), gnc.J_inv_dot(eta, nu)
    e = eta - eta_d
    e_dot = J @ nu - eta_d_dot
    eta_r_dot = eta_d_dot - lam * e
    nu_r = Ji @ eta_r_dot
    nu_r_dot = Jid @ eta_r_dot + Ji @ (eta_d_ddot - lam * e_dot)
    s = e_dot + lam * e
    tau = M @ nu_r_dot + (dl + dq * np.abs(nu)) * nu_r
    if cor:
        tau = tau + gnc.m2c(M, nu) @ nu_r
    return tau - J.T @ (kp * e + kd * s + delta_hat), s


def _reference_sigma(F, F_dot, lam):
    return float(np.sum(WEIGHTS * np.exp(lam * (F**2 - LIMITS**2)) * 2 * lam * F * F_dot))


def _reference_plant(eta, nu, tau, delta, M, dl, dq, cor, rest, W, B, r_bg, r_bb):
    """Eq. 1 with full matrices."""
    J = gnc.J(eta)
    force = tau + J.T @ delta - (dl + dq * np.abs(nu)) * nu
    if cor:
        force = force - gnc.m2c(M, nu) @ nu
    if rest:
        force = force - gnc.gvect(W, B, eta[4], eta[3], r_bg, r_bb)
    return J @ nu, np.linalg.solve(M, force)


def _pid(eta, nu, eta_d, eta_d_dot, eta_d_ddot, dh, M, dl, dq, kp, lam, kd, cor):
    tau, s = np.empty(6), np.empty(6)
    k.pid_law_into(
        eta, nu, eta_d, eta_d_dot, eta_d_ddot, dh, M, dl, dq, kp, lam, kd, cor, tau, s,
        np.empty(k.PID_WORK),
    )  # fmt: skip
    return tau, s


def _saturation_aware(*args):
    tau, s = np.empty(6), np.empty(6)
    k.saturation_aware_law_into(*args, tau, s, np.empty(k.PID_WORK))
    return tau, s


def _plant(*args):
    eta_dot, nu_dot = np.empty(6), np.empty(6)
    k.fossen_rhs_into(*args, eta_dot, nu_dot, np.empty(k.FOSSEN_WORK))
    return eta_dot, nu_dot


vec6 = st.lists(st.floats(-2.0, 2.0), min_size=6, max_size=6).map(np.array)
pos6 = st.lists(st.floats(0.2, 5.0), min_size=6, max_size=6).map(np.array)
pitch = st.floats(-1.3, 1.3)
forces = st.lists(st.floats(-55.0, 55.0), min_size=3, max_size=3).map(np.array)
seeds = st.integers(0, 2**32 - 1)
bits = st.sampled_from([0, 1])


def _mass(seed):
    a = np.random.default_rng(seed).normal(size=(6, 6))
    return a @ a.T + 6.0 * np.eye(6)  # symmetric positive definite, like a rigid body's


@settings(max_examples=150, deadline=None)
@given(eta=vec6, th=pitch, nu=vec6, ref=st.tuples(vec6, vec6, vec6), dh=vec6,
       gains=st.tuples(pos6, pos6, pos6, pos6, pos6), seed=seeds, cor=bits)  # fmt: skip
def test_pid_law_is_eq3_with_full_matrices(eta, th, nu, ref, dh, gains, seed, cor):
    eta = eta.copy()
    eta[4] = th
    dl, dq, kp, lam, kd = gains
    M = _mass(seed)
    tau, s = _pid(eta, nu, *ref, dh, M, dl, dq, kp, lam, kd, cor)
    ref_tau, ref_s = _reference_pid(eta, nu, *ref, dh, M, dl, dq, kp, lam, kd, cor)
    np.testing.assert_allclose(s, ref_s, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(tau, ref_tau, rtol=1e-11, atol=1e-10 * np.abs(ref_tau).max())


@settings(max_examples=150, deadline=None)
@given(eta=vec6, th=pitch, nu=vec6, ref=st.tuples(vec6, vec6, vec6), dh=vec6, F=forces,
       F_dot=forces, gains=st.tuples(pos6, pos6, pos6, pos6, pos6), seed=seeds,
       cor=bits)  # fmt: skip
def test_saturation_aware_law_is_eq30_with_full_matrices(
    eta, th, nu, ref, dh, F, F_dot, gains, seed, cor
):
    eta = eta.copy()
    eta[4] = th
    dl, dq, kp, lam, kd = gains
    M, lam_s, eps = _mass(seed), 1e-3, 1e-2
    tau, s = _saturation_aware(
        eta, nu, *ref, dh, F, F_dot, M, dl, dq, kp, lam, kd, cor, LIMITS, WEIGHTS, lam_s, eps
    )
    base, ref_s = _reference_pid(eta, nu, *ref, dh, M, dl, dq, kp, lam, kd, cor)
    sigma = _reference_sigma(F, F_dot, lam_s)
    ref_tau = base - gnc.J(eta).T @ (ref_s * sigma / (ref_s @ ref_s + eps))
    np.testing.assert_allclose(s, ref_s, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(tau, ref_tau, rtol=1e-11, atol=1e-10 * np.abs(ref_tau).max())


@settings(max_examples=150, deadline=None)
@given(eta=vec6, th=pitch, nu=vec6, tau=vec6, delta=vec6, damp=st.tuples(pos6, pos6),
       seed=seeds, cor=bits, rest=bits)  # fmt: skip
def test_fossen_rhs_is_eq1_with_full_matrices(eta, th, nu, tau, delta, damp, seed, cor, rest):
    eta = eta.copy()
    eta[4] = th
    dl, dq = damp
    M = _mass(seed)
    W, B, r_bg, r_bb = 100.0, 98.0, np.array([0.0, 0.01, 0.05]), np.zeros(3)
    eta_dot, nu_dot = _plant(
        eta, nu, tau, delta, M, np.linalg.inv(M), dl, dq, cor, rest, W, B, r_bg, r_bb
    )
    ref_eta_dot, ref_nu_dot = _reference_plant(
        eta, nu, tau, delta, M, dl, dq, cor, rest, W, B, r_bg, r_bb
    )
    np.testing.assert_allclose(eta_dot, ref_eta_dot, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(nu_dot, ref_nu_dot, rtol=1e-10, atol=1e-11)


def test_in_place_forms_read_no_work_entry_before_writing_it():
    """A NaN-filled work vector gives the same results as a zeroed one, for all three."""
    rng = np.random.default_rng(11)
    eta, nu, tau, delta, ref1, ref2, ref3, dh = (rng.normal(size=6) for _ in range(8))
    eta[4] = 0.4
    M, gains = _mass(5), [rng.uniform(0.5, 2.0, 6) for _ in range(5)]
    F, F_dot = rng.uniform(-50, 50, 3), rng.normal(size=3)
    for cor in (0, 1):
        outs = []
        for fill in (0.0, np.nan):
            t, s, w = np.empty(6), np.empty(6), np.full(k.PID_WORK, fill)
            k.saturation_aware_law_into(
                eta, nu, ref1, ref2, ref3, dh, F, F_dot, M, *gains, cor, LIMITS, WEIGHTS,
                1e-3, 1e-2, t, s, w,
            )  # fmt: skip
            a, b, w2 = np.empty(6), np.empty(6), np.full(k.FOSSEN_WORK, fill)
            k.fossen_rhs_into(
                eta, nu, tau, delta, M, np.linalg.inv(M), gains[0], gains[1], cor, 1,
                100.0, 98.0, np.array([0.0, 0.0, 0.05]), np.zeros(3), a, b, w2,
            )  # fmt: skip
            outs.append(np.concatenate([t, s, a, b]))
        assert np.isfinite(outs[1]).all()
        np.testing.assert_array_equal(outs[0], outs[1])


def test_in_place_forms_leave_the_attitude_blocks_in_the_work_vector():
    eta = np.array([1.0, -2.0, 3.0, 0.3, -0.4, 1.2])
    w = np.full(k.PID_WORK, np.nan)  # no entry is read before it is written
    tau, s = np.empty(6), np.empty(6)
    z = np.zeros(6)
    k.pid_law_into(eta, z, z, z, z, z, np.eye(6), z, z, z, z, z, 0, tau, s, w)
    R = w[0:9].reshape(3, 3)
    t_inv = w[18:27].reshape(3, 3)
    np.testing.assert_allclose(R, gnc.Rzyx(*eta[3:]), rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(t_inv @ w[9:18].reshape(3, 3), np.eye(3), atol=1e-12)
    assert np.isfinite(tau).all() and np.isfinite(s).all()


def test_sub_is_the_slice_for_every_layout():
    """kernels.sub (no reference counting) is a[i:j] on contiguous and strided vectors."""
    import numba

    @numba.njit
    def total(a, i, j):
        v = k.sub(a, i, j)
        return v.shape[0], v.sum(), v[0], v[-1]

    @numba.njit
    def length(a, i, j):
        return k.sub(a, i, j).shape[0]

    base = np.arange(40.0).reshape(8, 5)
    frozen = np.arange(9.0)
    frozen.setflags(write=False)
    for a in (base.reshape(-1), base[:, 2], base[3], base.reshape(-1)[::-3], frozen):
        for i, j in ((0, 2), (1, len(a)), (2, 3)):
            n, s, first, last = total(a, i, j)
            assert (n, s, first, last) == (j - i, a[i:j].sum(), a[i], a[j - 1])
        assert length(a, 2, 2) == 0
    # from Python it is the ordinary slice, which keeps its parent alive
    assert k.sub(base.reshape(-1), 2, 5).base is not None
