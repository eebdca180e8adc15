"""Actuator map (Eq. 13) and allocation (Eqs. 14, 18): the identities the paper proves.

Tolerances, unless a comment at the assertion says otherwise: where the test recomputes
a quantity by the same formula in a different order, 1e-12 (absolute, or relative for
quantities far from 1) -- the numbers involved are O(1)..O(1e3), so round-off is
O(1e-13); 1e-14..1e-15 where only a handful of operations on O(1) numbers are involved.
"""

# ruff: noqa: N802, N803, N806

import math

import control as ct
import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from auvblocks.blocks.allocation import (
    FAULT_STATES,
    actuator_forces,
    actuator_map,
    allocation_matrix,
    configuration_matrix,
    fault_state,
    fault_tolerant_allocation,
    nominal_allocation,
    pseudo_inverse_allocation,
    pseudo_inverse_matrix,
)
from auvblocks.exceptions import ParameterError
from auvblocks.model.params import paper_vehicle
from auvblocks.model.signals import COMMANDS, OUTPUTS, TAU

V = paper_vehicle()
L_f, L_a = V.L_f, V.L_a
LIMITS = V.limits  # [F_lim, F_lim, M_lim]
#: delta -> index of the failed actuator in [F_f, F_a, M_y] (None: faultless)
FAILED = {0: None, 1: 1, 2: 2}

# Commanded heave force and pitch moment spanning more than the reachable set; the
# hypothesis filter keeps those that the allocation maps inside the actuator limits.
tau_z = st.floats(-100.0, 100.0, allow_nan=False)
tau_m = st.floats(-120.0, 120.0, allow_nan=False)


def _tau_of(u, delta):
    """tau from actuator outputs equal to the commands, the failed one forced to zero."""
    F = np.array(u, dtype=float)
    if FAILED[delta] is not None:
        F[FAILED[delta]] = 0.0
    return actuator_forces(F, L_f, L_a)


# Components of tau are sums of at most three products of numbers <= ~300: round-off
# ~ 1e-13, so 1e-9 [N, N m] is a strict but safe tolerance for "tau == tau_c".
TOL = 1e-9


@pytest.mark.parametrize("delta", [0, 1, 2])
@given(tz=tau_z, tm=tau_m)
def test_allocation_reproduces_the_command(delta, tz, tm):
    u = allocation_matrix(delta, L_f, L_a) @ [tz, tm]
    assume(np.all(np.abs(u) <= LIMITS))  # "within limits": no actuator saturates
    tau = _tau_of(u, delta)
    np.testing.assert_allclose(tau, [0, 0, tz, 0, tm, 0], rtol=0, atol=TOL)


@pytest.mark.parametrize("delta", [0, 1, 2])
@given(tz=tau_z, tm=tau_m)
def test_pseudo_inverse_reproduces_the_command(delta, tz, tm):
    u = pseudo_inverse_matrix(delta, L_f, L_a) @ [tz, tm]
    assume(np.all(np.abs(u) <= LIMITS))
    np.testing.assert_allclose(_tau_of(u, delta), [0, 0, tz, 0, tm, 0], rtol=0, atol=TOL)


@pytest.mark.parametrize("delta", [0, 1, 2])
def test_allocation_is_a_right_inverse_of_the_surviving_configuration(delta):
    # T W(delta) B_bar(delta) = I_2: the matrix form of the identity above (Eqs. 14-24).
    T = configuration_matrix(L_f, L_a).copy()
    if FAILED[delta] is not None:
        T[:, FAILED[delta]] = 0.0
    np.testing.assert_allclose(T @ allocation_matrix(delta, L_f, L_a), np.eye(2), atol=1e-15)
    np.testing.assert_allclose(
        T @ pseudo_inverse_matrix(delta, L_f, L_a), np.eye(2), atol=1e-12
    )  # pinv via SVD: round-off ~ 1e-15 * cond


@pytest.mark.parametrize("delta", [1, 2])
def test_allocation_commands_nothing_to_the_failed_actuator(delta):
    for B in (allocation_matrix(delta, L_f, L_a), pseudo_inverse_matrix(delta, L_f, L_a)):
        np.testing.assert_allclose(B[FAILED[delta]], 0.0, atol=1e-15)


@pytest.mark.parametrize("delta", [1, 2])
def test_with_one_actuator_dead_the_pseudo_inverse_is_eq_18(delta):
    # Two equations, two live actuators: the solution is unique, so the Moore-Penrose
    # allocation and the paper's B_bar(delta) must coincide.
    np.testing.assert_allclose(
        pseudo_inverse_matrix(delta, L_f, L_a),
        allocation_matrix(delta, L_f, L_a),
        rtol=0,
        atol=1e-12,
    )


@given(tz=tau_z, tm=tau_m)
def test_faultless_pseudo_inverse_has_least_norm(tz, tm):
    # Both solve T u = tau_c; the pseudo-inverse solution has the smallest |u|.
    u_pinv = pseudo_inverse_matrix(0, L_f, L_a) @ [tz, tm]
    u_eq14 = allocation_matrix(0, L_f, L_a) @ [tz, tm]
    assert np.linalg.norm(u_pinv) <= np.linalg.norm(u_eq14) * (1 + 1e-12) + 1e-12


@given(tz=tau_z)
def test_faultless_thrusters_make_no_pitch_moment(tz):
    # Eq. 14: the heave split L_a/(L_f+L_a), L_f/(L_f+L_a) balances the moment arms.
    u_f, u_a, u_y = allocation_matrix(0, L_f, L_a) @ [tz, 0.0]
    assert -L_f * u_f + L_a * u_a == pytest.approx(0.0, abs=1e-12)
    assert u_y == 0.0


@pytest.mark.parametrize(
    "delta, expected",
    [
        # EQUATIONS.md, with L_f = 1, L_a = 1.5, L = 2.5
        (0, [[0.6, 0.0], [0.4, 0.0], [0.0, 1.0]]),
        (1, [[1.0, 0.0], [0.0, 0.0], [1.0, 1.0]]),
        (2, [[0.6, -0.4], [0.4, 0.4], [0.0, 0.0]]),
    ],
)
def test_allocation_matrices_are_eqs_14_and_18(delta, expected):
    np.testing.assert_allclose(allocation_matrix(delta, L_f, L_a), expected, rtol=0, atol=1e-15)


def test_actuator_forces_is_eq_13():
    # tau = [0, 0, F_f + F_a, 0, M_y + L_a F_a - L_f F_f, 0]
    np.testing.assert_allclose(
        actuator_forces([10.0, 20.0, 3.0], L_f, L_a),
        [0, 0, 30.0, 0, 3.0 + 1.5 * 20.0 - 1.0 * 10.0, 0],
    )


# ------------------------------------------------------------------ bad delta ------
BAD_DELTAS = [
    4,
    -1,
    0.5,
    1.2,
    "aft",
    None,
    pytest.param(math.nan, id="nan"),
    pytest.param(math.inf, id="inf"),
]


@pytest.mark.parametrize("delta", BAD_DELTAS, ids=repr)
def test_bad_delta_raises(delta):
    with pytest.raises(ParameterError, match="delta"):
        allocation_matrix(delta, L_f, L_a)
    with pytest.raises(ParameterError, match="delta"):
        pseudo_inverse_matrix(delta, L_f, L_a)


@pytest.mark.parametrize("delta, k", [(0, 0), (1.0, 1), (2, 2), (np.float64(2.0), 2)])
def test_good_delta_accepted(delta, k):
    assert fault_state(delta) == k
    assert set(FAULT_STATES) == {0, 1, 2, 3}


@pytest.mark.parametrize("factory", [fault_tolerant_allocation, pseudo_inverse_allocation])
def test_allocation_block_gives_nan_for_an_unknown_delta(factory):
    """No allocation exists for delta = 4: the commands are NaN, never a silent clip
    (the simulation's finiteness check then names the time and signal)."""
    sys = factory(V)
    assert np.all(np.isnan(sys.output(0.0, [], [10.0, 5.0, 4.0, 1.0, 1.0, 1.0])))
    assert np.all(np.isfinite(sys.output(0.0, [], [10.0, 5.0, 3.0, 1.0, 1.0, 1.0])))


# ------------------------------------------------------------------ blocks ---------
@pytest.mark.parametrize(
    "factory, matrix_of",
    [
        (fault_tolerant_allocation, allocation_matrix),
        (pseudo_inverse_allocation, pseudo_inverse_matrix),
        (nominal_allocation, lambda d, lf, la: allocation_matrix(0, lf, la)),
    ],
    ids=["fault_tolerant", "pseudo_inverse", "nominal"],
)
@pytest.mark.parametrize("delta", [0, 1, 2])
def test_allocation_block_switches_on_delta(factory, matrix_of, delta):
    sys = factory(V)
    assert isinstance(sys, ct.NonlinearIOSystem)
    assert list(sys.input_labels) == ["tauc_Z", "tauc_M", "delta", "k_hat_f", "k_hat_a", "k_hat_y"]
    assert list(sys.output_labels) == list(COMMANDS)
    tauc = np.array([37.0, -12.0])
    np.testing.assert_allclose(
        sys.output(0.0, [], [*tauc, delta, 1.0, 1.0, 1.0]),
        matrix_of(delta, L_f, L_a) @ tauc,
        rtol=0,
        atol=1e-12,
    )


def test_actuator_map_block_is_eq_13():
    sys = actuator_map(V)
    assert list(sys.input_labels) == list(OUTPUTS)
    assert list(sys.output_labels) == list(TAU)
    F = [12.0, -7.0, 4.0]
    np.testing.assert_allclose(sys.output(0.0, [], F), actuator_forces(F, L_f, L_a))


# --------------------------------------------------- the loop's block = the library
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from auvblocks.allocation import LOOP_METHODS, allocate, allocation_block  # noqa: E402
from auvblocks.faults import detect  # noqa: E402

_levels = st.sampled_from([0.0, 0.3, 0.7, 1.0])


@settings(max_examples=150, deadline=None)
@given(
    method=st.sampled_from(sorted(LOOP_METHODS)),
    tau=st.tuples(st.floats(-150, 150), st.floats(-120, 120)),
    k=st.tuples(_levels, _levels, _levels),
)
def test_loop_allocation_block_equals_the_library(method, tau, k):
    """The compiled block computes what allocate() does, from delta and k_hat."""
    k = np.array(k)
    if method in ("nominal", "fault_tolerant", "pseudo_inverse"):
        k[np.argsort(k)[1:]] = np.maximum(k[np.argsort(k)[1:]], 0.5)  # one fault at most
    backend = "compiled" if method in ("bounded_least_squares", "qp") else "library"
    expect = allocate(tau, method, effectiveness=k, vehicle=V, backend=backend)
    block = allocation_block(V, method)
    got = block.output(0.0, [], [tau[0], tau[1], float(detect(k)), *k])
    np.testing.assert_allclose(got, expect, rtol=1e-9, atol=1e-9)
