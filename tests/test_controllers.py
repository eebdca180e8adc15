"""Control laws: model-based PID (Eqs. 3-4) and the saturation-aware law (Eq. 30).

Tolerances, unless a comment at the assertion says otherwise: where the test recomputes
a quantity by the same formula in a different order, 1e-12 (absolute, or relative for
quantities far from 1) -- the numbers involved are O(1)..O(1e3), so round-off is
O(1e-13); 1e-14..1e-15 where only a handful of operations on O(1) numbers are involved.
"""

# ruff: noqa: N802, N803, N806

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from auvblocks.blocks.controllers import (
    model_based_pid,
    pid_law,
    saturation_aware_law,
    saturation_aware_pid,
    saturation_compensation,
    saturation_sum,
)
from auvblocks.exceptions import ParameterError
from auvblocks.model import gnc
from auvblocks.model.params import paper_gains, paper_vehicle
from auvblocks.model.signals import OUTPUTS, RATES, TAUC

V = paper_vehicle()
G = paper_gains()
Z6 = np.zeros(6)
LIMITS = np.array([50.0, 50.0, 30.0])
K = np.array([15.0, 15.0, 25.0])
LAM = 0.1

# An attitude away from zero, so that J is not the identity and J^T != J^-1.
ETA = np.r_[1.0, -2.0, 12.0, 0.2, -0.3, 0.5]
NU = np.r_[0.3, -0.1, 0.8, 0.05, -0.1, 0.02]


def test_pid_is_zero_at_rest_on_the_reference():
    tau_c, s = pid_law(Z6, Z6, Z6, Z6, Z6, Z6, V, G)
    np.testing.assert_array_equal(tau_c, 0.0)
    np.testing.assert_array_equal(s, 0.0)


@pytest.mark.parametrize("eta_d", [np.r_[0, 0, 30.0, 0, 0, 0], np.r_[3, 1, 50.0, 0.1, -0.2, 1.0]])
def test_pid_is_zero_at_zero_error_with_zero_reference_rates(eta_d):
    # eta = eta_d, nu = 0, eta_d_dot = eta_d_ddot = 0: every term of Eq. 3 vanishes.
    tau_c, s = pid_law(eta_d, Z6, eta_d, Z6, Z6, Z6, V, G)
    np.testing.assert_allclose(tau_c, 0.0, atol=1e-12)
    np.testing.assert_allclose(s, 0.0, atol=1e-12)


def test_pid_tracking_without_error_is_the_inverse_dynamics():
    # eta = eta_d and J nu = eta_d_dot: s = 0, nu_r = nu, nu_r_dot = J_inv_dot eta_d_dot
    # + J^-1 eta_d_ddot, so tau_c = M nu_r_dot + D(nu) nu (feed-forward only).
    eta_d_dot = gnc.J(ETA) @ NU
    eta_d_ddot = np.r_[0.1, 0.0, -0.2, 0.0, 0.05, 0.0]
    tau_c, s = pid_law(ETA, NU, ETA, eta_d_dot, eta_d_ddot, Z6, V, G)
    nu_r_dot = gnc.J_inv_dot(ETA, NU) @ eta_d_dot + gnc.J_inv(ETA) @ eta_d_ddot
    np.testing.assert_allclose(s, 0.0, atol=1e-12)
    np.testing.assert_allclose(tau_c, V.M @ nu_r_dot + V.damping(NU) @ NU, rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("z_d, theta_d", [(1.0, 0.0), (50.0, 0.0), (0.0, 0.1), (-5.0, -0.2)])
def test_pid_at_rest_with_a_set_point_error(z_d, theta_d):
    # At rest at eta = 0 (J = I), constant eta_d: eta_t = -eta_d, s = Lambda eta_t,
    # nu_r = -Lambda eta_t, nu_r_dot = 0, so
    # tau_c = -(D(0) Lambda + Kp + Kd Lambda) eta_t, per axis (M enters only via nu_r_dot).
    eta_d = np.r_[0, 0, z_d, 0, theta_d, 0]
    tau_c, s = pid_law(Z6, Z6, eta_d, Z6, Z6, Z6, V, G)
    eta_t = -eta_d
    expected = -(V.D_lin * G.Lambda + G.Kp + G.Kd * G.Lambda) * eta_t
    np.testing.assert_allclose(tau_c, expected, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(s, G.Lambda * eta_t, rtol=1e-12, atol=1e-15)
    # heave: 5.5 * 0.01 + 1 + 5 * 0.01 = 1.105 N per metre of depth error
    assert tau_c[2] == pytest.approx(1.105 * z_d, rel=1e-12)


def test_disturbance_estimate_enters_through_J_transpose():
    Delta_hat = np.r_[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    a, _ = pid_law(ETA, NU, ETA, Z6, Z6, Z6, V, G)
    b, _ = pid_law(ETA, NU, ETA, Z6, Z6, Delta_hat, V, G)
    np.testing.assert_allclose(b - a, -gnc.J(ETA).T @ Delta_hat, rtol=1e-12, atol=1e-12)


def test_baseline_block_state_derivative_is_gamma_s():
    # Eq. 4: Delta_hat_dot = gamma s; with the paper's gamma = 0 it is frozen.
    gains = G.replace(gamma=2.5)
    eta_d = np.r_[0, 0, 5.0, 0, 0.1, 0]
    u = np.r_[ETA, NU, eta_d, Z6, Z6]
    _, s = pid_law(ETA, NU, eta_d, Z6, Z6, Z6, V, gains)
    assert np.linalg.norm(s) > 0.1  # control: s is not trivially zero here
    np.testing.assert_allclose(model_based_pid(V, gains).dynamics(0.0, Z6, u), 2.5 * s, rtol=1e-12)
    np.testing.assert_array_equal(model_based_pid(V, G).dynamics(0.0, Z6, u), 0.0)


def test_baseline_block_output_is_pid_law():
    eta_d = np.r_[0, 0, 5.0, 0, 0.1, 0]
    Delta_hat = np.r_[0, 0, 1.0, 0, -2.0, 0]
    u = np.r_[ETA, NU, eta_d, 0.1 * np.ones(6), 0.01 * np.ones(6)]
    expected, _ = pid_law(ETA, NU, eta_d, 0.1 * np.ones(6), 0.01 * np.ones(6), Delta_hat, V, G)
    np.testing.assert_allclose(
        model_based_pid(V, G).output(0.0, Delta_hat, u), expected, rtol=1e-14, atol=1e-14
    )


# ------------------------------------------------------------------- Sigma --------
def _sigma_definition(F, F_dot):
    # Eq. 31's extra term: sum_i k_i exp(lam (F_i^2 - lim_i^2)) 2 lam F_i F_dot_i
    F, F_dot = np.asarray(F), np.asarray(F_dot)
    return float(np.sum(K * np.exp(LAM * (F**2 - LIMITS**2)) * 2 * LAM * F * F_dot))


@pytest.mark.parametrize(
    "F, F_dot",
    [
        ([49.9, 0.0, 0.0], [1.0, 0.0, 0.0]),
        ([49.5, -49.8, 29.9], [2.0, -1.0, 3.0]),
        ([50.0, 50.0, 30.0], [1.0, 1.0, 1.0]),  # at the limits: exp(0) = 1
        ([0.0, 0.0, 0.0], [10.0, 10.0, 10.0]),  # F = 0: zero
    ],
)
def test_saturation_sum_closed_form(F, F_dot):
    assert saturation_sum(F, F_dot, LIMITS, K, LAM) == pytest.approx(
        _sigma_definition(F, F_dot), rel=1e-14, abs=0
    )


def test_saturation_sum_at_the_limits():
    # exp(0) = 1: Sigma = sum k_i 2 lam lim_i F_dot_i = 2*0.1*(15*50 + 15*50 + 25*30) = 450
    assert saturation_sum(LIMITS, [1, 1, 1], LIMITS, K, LAM) == pytest.approx(450.0, rel=1e-14)


def test_saturation_sum_is_the_barrier_rate():
    # Sigma = d/dt sum_i k_i exp(lam (F_i^2 - lim_i^2)) along F(t) = F0 + t F_dot.
    F0, F_dot = np.array([49.0, -48.5, 29.0]), np.array([3.0, -2.0, 1.5])

    def barrier(t):
        F = F0 + t * F_dot
        return np.sum(K * np.exp(LAM * (F**2 - LIMITS**2)))

    h = 1e-5
    fd = (barrier(h) - barrier(-h)) / (2 * h)
    # central difference: truncation ~ h^2 |barrier'''| ~ 1e-10 * 1e2; 1e-6 relative.
    assert saturation_sum(F0, F_dot, LIMITS, K, LAM) == pytest.approx(fd, rel=1e-6)


@pytest.mark.parametrize("F", [[0.0, 0.0, 0.0], [10.0, -20.0, 5.0], [45.0, -45.0, 20.0]])
def test_saturation_term_vanishes_far_from_the_limits(F):
    # Largest factor here: exp(0.1 (45^2 - 50^2)) = exp(-47.5) ~ 2e-21 (surface at 20 of
    # 30 N m: exp(-50)); s/(|s|^2 + eps) <= 1/(2 sqrt(eps)) = 500 and 2 lam k F F_dot
    # <= 1.4e4, so the extra term is below 1e-13 N. (At 25 of 30 N m it is already
    # exp(-27.5) ~ 1e-12 times that: "far" means more than ~5 N from the limit.)
    eta_d = np.r_[0, 0, 5.0, 0, 0.1, 0]
    F_dot = [100.0, -100.0, 50.0]
    base, s0 = pid_law(ETA, NU, eta_d, Z6, Z6, Z6, V, G)
    prop, s1 = saturation_aware_law(ETA, NU, eta_d, Z6, Z6, Z6, F, F_dot, V, G)
    np.testing.assert_allclose(prop, base, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(s1, s0)


def test_saturation_term_near_a_limit_is_active():
    # Control case: at 49.9 N and 10 N/s, Sigma ~ 15 e^-1 * 2 * 0.1 * 499 ~ 550.
    eta_d = np.r_[0, 0, 5.0, 0, 0.1, 0]
    F, F_dot = [49.9, 0.0, 0.0], [10.0, 0.0, 0.0]
    base, s = pid_law(ETA, NU, eta_d, Z6, Z6, Z6, V, G)
    prop, _ = saturation_aware_law(ETA, NU, eta_d, Z6, Z6, Z6, F, F_dot, V, G)
    sigma = _sigma_definition(F, F_dot)
    expected = base - gnc.J(ETA).T @ (s * sigma / (s @ s + G.eps))
    np.testing.assert_allclose(prop, expected, rtol=1e-12, atol=1e-12)
    assert np.max(np.abs(prop - base)) > 1.0


@pytest.mark.parametrize("eps", [1e-2, 1e-6, 1e-9, 1e-12])
def test_extra_term_cancels_sigma_as_eps_vanishes(eps):
    # extra = -J^T s/(|s|^2 + eps) Sigma, so s^T J^-T extra = -Sigma |s|^2 / (|s|^2 + eps)
    # exactly, -> -Sigma as eps -> 0 (the cancellation in V3_dot, Eqs. 31-32). J^-T (not
    # J^-1) is what makes this hold at any attitude; at zero attitude the two coincide.
    gains = G.replace(eps=eps)
    eta_d = np.r_[0, 0, 5.0, 0, 0.1, 0]
    F, F_dot = [49.9, -49.7, 29.8], [3.0, -2.0, 1.0]
    base, s = pid_law(ETA, NU, eta_d, Z6, Z6, Z6, V, gains)
    prop, _ = saturation_aware_law(ETA, NU, eta_d, Z6, Z6, Z6, F, F_dot, V, gains)
    sigma = _sigma_definition(F, F_dot)
    projected = s @ np.linalg.solve(gnc.J(ETA).T, prop - base)
    ss = s @ s
    assert projected == pytest.approx(-sigma * ss / (ss + eps), rel=1e-9)
    # and the limit: relative gap eps / |s|^2 (|s|^2 ~ 0.3 here)
    assert abs(projected + sigma) <= abs(sigma) * (eps / ss) * (1 + 1e-6) + 1e-9 * abs(sigma)


def test_saturation_compensation_closed_form():
    s = np.array([0.0, 0.0, 3.0, 0.0, 4.0, 0.0])  # |s|^2 = 25
    np.testing.assert_allclose(saturation_compensation(s, 2.0, 0.0), s * 2.0 / 25.0)
    np.testing.assert_allclose(saturation_compensation(s, 2.0, 25.0), s * 2.0 / 50.0)
    # s = 0: finite thanks to eps
    np.testing.assert_array_equal(saturation_compensation(np.zeros(6), 5.0, 1e-6), 0.0)


def test_failed_actuator_contributes_nothing():
    # A failed actuator outputs F = F_dot = 0, and F = 0 gives a zero term.
    assert saturation_sum([49.9, 0.0, 29.9], [1.0, 0.0, 2.0], LIMITS, K, LAM) == pytest.approx(
        _sigma_definition([49.9, 0.0, 0.0], [1.0, 0.0, 0.0])
        + _sigma_definition([0.0, 0.0, 29.9], [0.0, 0.0, 2.0]),
        rel=1e-14,
    )


def test_proposed_block_output_is_the_law():
    eta_d = np.r_[0, 0, 5.0, 0, 0.1, 0]
    F, F_dot = np.array([49.9, -49.7, 29.8]), np.array([3.0, -2.0, 1.0])
    u = np.r_[ETA, NU, eta_d, Z6, Z6, F, F_dot]
    sys = saturation_aware_pid(V, G)
    assert list(sys.input_labels[30:]) == list(OUTPUTS + RATES)
    assert list(sys.output_labels) == list(TAUC)
    expected, _ = saturation_aware_law(ETA, NU, eta_d, Z6, Z6, Z6, F, F_dot, V, G)
    np.testing.assert_allclose(sys.output(0.0, Z6, u), expected, rtol=1e-14, atol=1e-14)


def test_proposed_equals_baseline_far_from_limits():
    eta_d = np.r_[0, 0, 5.0, 0, 0.1, 0]
    u = np.r_[ETA, NU, eta_d, Z6, Z6]
    base = model_based_pid(V, G).output(0.0, Z6, u)
    prop = saturation_aware_pid(V, G).output(0.0, Z6, np.r_[u, [10, 10, 5], [1, 1, 1]])
    np.testing.assert_allclose(prop, base, rtol=0, atol=1e-12)


@pytest.mark.parametrize("factory", [model_based_pid, saturation_aware_pid])
def test_unknown_coriolis_option_raises(factory):
    with pytest.raises(ParameterError, match="coriolis"):
        factory(V, G, coriolis="yes")


@given(st.lists(st.floats(-2, 2, allow_nan=False), min_size=6, max_size=6))
def test_coriolis_option_adds_C_nu_r(nu):
    nu = np.array(nu)
    eta_d = np.r_[0, 0, 5.0, 0, 0.1, 0]
    a, _ = pid_law(ETA, nu, eta_d, Z6, Z6, Z6, V, G)
    b, _ = pid_law(ETA, nu, eta_d, Z6, Z6, Z6, V, G, coriolis="m2c")
    nu_r = gnc.J_inv(ETA) @ (-G.Lambda * (ETA - eta_d))
    np.testing.assert_allclose(b - a, gnc.m2c(V.M, nu) @ nu_r, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("law", ["pid", "proposed"])
def test_laws_raise_at_the_pitch_singularity(law):
    # The laws use J^-1 and d/dt J^-1: at |theta| = 90 deg they must raise, not return inf.
    from auvblocks.exceptions import SingularityError

    eta = np.r_[0, 0, 10.0, 0, np.pi / 2, 0]
    with pytest.raises(SingularityError):
        if law == "pid":
            pid_law(eta, NU, Z6, Z6, Z6, Z6, V, G)
        else:
            saturation_aware_law(eta, NU, Z6, Z6, Z6, Z6, [49.9, 0, 0], [1, 0, 0], V, G)
