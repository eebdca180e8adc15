"""The allocation library: properties of every method of ``ALLOCATION_METHODS``.

Tolerances: the closed-form methods are compared with numpy's pinv at 1e-9 [N, N m]
(a handful of operations on numbers up to 1e3, round-off 1e-13); the optimal bounded
methods must meet a feasible demand to 1e-9 relative and agree with the lsq_linear
reference to 1e-6 [N, N m], the issue's acceptance tolerance (the reference's
Tikhonov tie-break moves its solution by up to ~1e-8).
"""

# Fossen-style matrix names.
# ruff: noqa: N803, N806

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import lsq_linear

from auvblocks.blocks.allocation import allocation_matrix, pseudo_inverse_matrix
from auvblocks.exceptions import ParameterError
from auvblocks.model.allocation import (
    ALLOCATION_METHODS,
    FAILED_BELOW,
    allocate,
    bounded_allocate_kernel,
    effective_matrix,
    fault_tolerant_matrix,
    lsq_allocate,
    qp_allocate,
    shortfall,
)
from auvblocks.model.params import paper_vehicle

V = paper_vehicle()
L_f, L_a = V.L_f, V.L_a

#: (method, backend) for every backend of every method
CALLS = [(m, b) for m, spec in ALLOCATION_METHODS.items() for b in spec.backends]
AWARE = [(m, b) for m, b in CALLS if ALLOCATION_METHODS[m].effectiveness_aware]
BOUNDED = [(m, b) for m, b in CALLS if ALLOCATION_METHODS[m].bounded]
OPTIMAL = [(m, b) for m, b in CALLS if ALLOCATION_METHODS[m].optimal]
#: methods that reduce to the weighted pseudo-inverse of T_k when nothing saturates
PINV_LIKE = [(m, b) for m, b in CALLS if ALLOCATION_METHODS[m].weighted]

EXAMPLES = settings(deadline=None, max_examples=200)
#: for the properties checked once per method and backend (ten variants)
PER_METHOD = settings(deadline=None, max_examples=100)

effectiveness = st.tuples(
    *[st.one_of(st.sampled_from([0.0, 0.25, 0.5, 1.0]), st.floats(0.05, 1.0))] * 3
)
limits = st.tuples(*[st.one_of(st.just(0.0), st.floats(0.5, 100.0))] * 3)
positive_limits = st.tuples(*[st.floats(0.5, 100.0)] * 3)
demand = st.tuples(st.floats(-300.0, 300.0), st.floats(-300.0, 300.0))
fractions = st.tuples(*[st.floats(-1.0, 1.0)] * 3)
weights = st.tuples(*[st.floats(0.1, 10.0)] * 3)


def plain_lsq_shortfall(T, tau, lo, hi) -> float:
    """||T u - tau|| at scipy's lsq_linear solution (variables with lo == hi fixed)."""
    u = np.where(hi > lo, 0.0, lo)
    free = np.flatnonzero(hi > lo)
    if free.size:
        rest = tau - T @ u
        u[free] = lsq_linear(T[:, free], rest, bounds=(lo[free], hi[free]), method="bvls").x
    return float(np.linalg.norm(T @ u - tau))


def weighted_pinv(T, w) -> np.ndarray:
    s = 1.0 / np.sqrt(np.asarray(w, float))
    return np.linalg.pinv(T * s) * s[:, None]


def test_registry_describes_every_method():
    assert set(ALLOCATION_METHODS) == {
        "nominal",
        "fault_tolerant",
        "pseudo_inverse",
        "weighted_pseudo_inverse",
        "redistributed",
        "daisy_chain",
        "bounded_least_squares",
        "qp",
    }
    for name, spec in ALLOCATION_METHODS.items():
        assert spec.description, name
        assert "library" in spec.backends
        assert not spec.optimal or spec.bounded
    assert not ALLOCATION_METHODS["nominal"].effectiveness_aware
    assert ALLOCATION_METHODS["qp"].backends == ("library", "compiled")


@pytest.mark.parametrize("method,backend", AWARE)
@PER_METHOD
@given(tau=demand, k=effectiveness, lim=limits, failed=st.integers(0, 2))
def test_a_zero_effectiveness_actuator_gets_no_command(method, backend, tau, k, lim, failed):
    k = list(k)
    k[failed] = 0.0
    u = allocate(tau, method, effectiveness=k, limits=lim, backend=backend)
    dead = np.asarray(k) == 0.0
    # the library QP's equality rows carry round-off into the dead column: 1e-9 N
    assert np.all(np.abs(u[dead]) <= 1e-9), (u, k)


def test_nominal_ignores_effectiveness():
    tau = (40.0, 10.0)
    u = allocate(tau, "nominal", effectiveness=(1.0, 0.0, 1.0))
    assert np.allclose(u, allocation_matrix(0, L_f, L_a) @ tau, rtol=0, atol=1e-12)
    assert u[1] != 0.0  # the failed aft thruster is still commanded


@pytest.mark.parametrize("method,backend", BOUNDED)
@PER_METHOD
@given(tau=demand, k=effectiveness, lim=limits)
def test_bounded_methods_stay_within_the_limits(method, backend, tau, k, lim):
    u = allocate(tau, method, effectiveness=k, limits=lim, backend=backend)
    assert np.all(np.abs(u) <= np.asarray(lim)), (u, lim)


@pytest.mark.parametrize("method,backend", OPTIMAL)
@EXAMPLES
@given(x=fractions, k=effectiveness, lim=limits, w=st.one_of(st.none(), weights))
def test_optimal_methods_meet_a_feasible_demand(method, backend, x, k, lim, w):
    T = effective_matrix(k, L_f, L_a)
    tau = T @ (np.asarray(x) * lim)
    u = allocate(tau, method, effectiveness=k, limits=lim, weights=w, backend=backend)
    assert np.all(np.abs(u) <= np.asarray(lim))
    assert np.linalg.norm(T @ u - tau) <= 1e-9 * max(1.0, np.linalg.norm(tau)), u


@pytest.mark.parametrize("method,backend", OPTIMAL)
@EXAMPLES
@given(tau=demand, k=effectiveness, lim=limits, w=st.one_of(st.none(), weights))
def test_optimal_shortfall_is_no_larger_than_lsq_linear(method, backend, tau, k, lim, w):
    T = effective_matrix(k, L_f, L_a)
    lim = np.asarray(lim)
    u = allocate(tau, method, effectiveness=k, limits=lim, weights=w, backend=backend)
    assert (
        shortfall(tau, u, k, L_f, L_a) <= plain_lsq_shortfall(T, np.asarray(tau), -lim, lim) + 1e-6
    )


@pytest.mark.parametrize("method", ["redistributed", "daisy_chain"])
@EXAMPLES
@given(tau=demand, k=effectiveness, lim=limits)
def test_heuristics_fall_short_no_less_than_the_optimum(method, tau, k, lim):
    """The optimum bounds the heuristics' shortfall from below (they may be larger)."""
    best = allocate(tau, "bounded_least_squares", effectiveness=k, limits=lim, backend="compiled")
    u = allocate(tau, method, effectiveness=k, limits=lim)
    assert shortfall(tau, best, k, L_f, L_a) <= shortfall(tau, u, k, L_f, L_a) + 1e-9


@pytest.mark.parametrize("method,backend", PINV_LIKE)
@PER_METHOD
@given(tau=demand, k=effectiveness, lim=positive_limits, w=st.one_of(st.none(), weights))
def test_without_saturation_the_weighted_pseudo_inverse(method, backend, tau, k, lim, w):
    """weighted_pseudo_inverse always, and the bounded weighted methods when it is within
    the limits, give W^-1/2 pinv(T_k W^-1/2) tau_c (the least u^T W u that meets the
    demand, or the least-squares one)."""
    T = effective_matrix(k, L_f, L_a)
    expected = weighted_pinv(T, np.ones(3) if w is None else w) @ np.asarray(tau)
    bounded = ALLOCATION_METHODS[method].bounded
    if bounded and np.any(np.abs(expected) > np.asarray(lim)):
        return
    u = allocate(tau, method, effectiveness=k, limits=lim, weights=w, backend=backend)
    tol = 1e-6 if (bounded and backend == "library") else 1e-9
    assert np.allclose(u, expected, rtol=0, atol=tol * max(1.0, np.abs(expected).max())), (
        u,
        expected,
    )


@EXAMPLES
@given(tau=demand, k=effectiveness)
def test_pseudo_inverse_is_pinv_of_the_healthy_columns(tau, k):
    T = effective_matrix(np.ones(3), L_f, L_a)
    healthy = np.asarray(k) >= FAILED_BELOW
    expected = np.zeros(3)
    if healthy.any():
        expected[healthy] = np.linalg.pinv(T[:, healthy]) @ np.asarray(tau)
    u = allocate(tau, "pseudo_inverse", effectiveness=k)
    assert np.allclose(u, expected, rtol=0, atol=1e-9 * max(1.0, np.abs(expected).max()))


#: the paper's fault states: delta -> index of the failed actuator
PAPER_STATES = {0: None, 1: 1, 2: 2}


@pytest.mark.parametrize("delta", list(PAPER_STATES))
@EXAMPLES
@given(tau=demand, healthy=st.floats(FAILED_BELOW, 1.0), failed=st.floats(0.0, 0.49))
def test_fault_tolerant_is_the_papers_switched_allocation(delta, tau, healthy, failed):
    k = [healthy] * 3
    if PAPER_STATES[delta] is not None:
        k[PAPER_STATES[delta]] = failed
    u = allocate(tau, "fault_tolerant", effectiveness=k)
    expected = allocation_matrix(delta, L_f, L_a) @ np.asarray(tau)
    assert np.allclose(u, expected, rtol=1e-12, atol=1e-12)
    u = allocate(tau, "pseudo_inverse", effectiveness=k)
    expected = pseudo_inverse_matrix(delta, L_f, L_a) @ np.asarray(tau)
    assert np.allclose(u, expected, rtol=1e-12, atol=1e-9)


@EXAMPLES
@given(tau=demand, Lf=st.floats(0.1, 3.0), La=st.floats(0.1, 3.0))
def test_front_thruster_fault_matrix_meets_the_demand(tau, Lf, La):
    u = allocate(tau, "fault_tolerant", effectiveness=(0.0, 1.0, 1.0), L_f=Lf, L_a=La)
    assert u[0] == 0.0
    assert u[1] == tau[0]  # the aft thruster makes all the heave
    T = effective_matrix(np.ones(3), Lf, La)
    assert np.allclose(T @ u, tau, rtol=0, atol=1e-12 * (1 + np.abs(tau).max()) * (1 + La))
    # every single-failure matrix is a right inverse of T
    for failed in [(), (0,), (1,), (2,)]:
        B = fault_tolerant_matrix(failed, Lf, La)
        assert np.allclose(T @ B, np.eye(2), rtol=0, atol=1e-12)


@given(tau=demand, lim=positive_limits)
@EXAMPLES
def test_daisy_chain_without_saturation_is_the_nominal_allocation(tau, lim):
    expected = allocation_matrix(0, L_f, L_a) @ np.asarray(tau)
    if np.any(np.abs(expected) > np.asarray(lim)):
        return
    u = allocate(tau, "daisy_chain", limits=lim)
    assert np.allclose(u, expected, rtol=0, atol=1e-9 * max(1.0, np.abs(expected).max()))


# ---- the compiled kernel against the library references --------------------------------


@st.composite
def boxes(draw):
    """Random bounds lo <= hi, some equal, some not containing 0."""
    lo, hi = np.empty(3), np.empty(3)
    for j in range(3):
        a = draw(st.floats(-100.0, 100.0))
        b = draw(st.one_of(st.just(a), st.floats(-100.0, 100.0)))
        lo[j], hi[j] = min(a, b), max(a, b)
    return lo, hi


@EXAMPLES
@given(
    k=effectiveness,
    box=boxes(),
    Lf=st.floats(0.2, 3.0),
    La=st.floats(0.2, 3.0),
    x=st.one_of(st.none(), st.tuples(*[st.floats(0.0, 1.0)] * 3)),
    tau=demand,
)
def test_kernel_equals_the_library_references(k, box, Lf, La, x, tau):
    """Feasible demands (x: a point of the box) and arbitrary ones, random effectiveness
    (zeros included) and random boxes: the kernel's solution is lsq_linear's and the
    QP's to 1e-6, and a feasible demand is met."""
    lo, hi = box
    T = effective_matrix(k, Lf, La)
    tau = np.asarray(tau) if x is None else T @ (lo + np.asarray(x) * (hi - lo))
    u = np.empty(3)
    r = bounded_allocate_kernel(T, tau, lo, hi, u)
    assert np.all(lo <= u) and np.all(u <= hi)
    assert r == pytest.approx(np.linalg.norm(T @ u - tau), rel=1e-12, abs=1e-12)
    if x is not None:
        assert r <= 1e-9 * max(1.0, np.linalg.norm(tau))
    assert r <= plain_lsq_shortfall(T, tau, lo, hi) + 1e-9 * max(1.0, np.linalg.norm(tau))
    for reference in (lsq_allocate(T, tau, lo, hi), qp_allocate(T, tau, lo, hi)):
        assert np.allclose(u, reference, rtol=0, atol=1e-6), (u, reference)


def test_kernel_breaks_ties_by_the_least_norm():
    # only the surface acts on the moment and nothing on heave: u_f, u_a are free of cost
    T = effective_matrix((0.0, 0.0, 1.0), L_f, L_a)
    u = np.empty(3)
    bounded_allocate_kernel(T, np.array([10.0, 50.0]), -np.full(3, 30.0), np.full(3, 30.0), u)
    assert u.tolist() == [0.0, 0.0, 30.0]
    # heave only, two equal thrusters: the equal split
    T = np.array([[1.0, 1.0, 0.0], [0.0, 0.0, 0.0]])
    bounded_allocate_kernel(T, np.array([30.0, 0.0]), -np.full(3, 50.0), np.full(3, 50.0), u)
    assert np.allclose(u, [15.0, 15.0, 0.0], rtol=0, atol=1e-12)


# ---- argument checks ---------------------------------------------------------------------

TAU = (10.0, 5.0)


@pytest.mark.parametrize(
    "args,kwargs,name",
    [
        ((TAU, "bogus"), {}, "method"),
        ((TAU, 3), {}, "method"),
        (((1.0, 2.0, 3.0),), {}, "tau_c"),
        (("ab",), {}, "tau_c"),
        (((True, 1.0),), {}, "tau_c"),
        (((float("nan"), 0.0),), {}, "tau_c"),
        (((1.0, "2"),), {}, "tau_c"),
        ((TAU,), {"effectiveness": (1.2, 1.0, 1.0)}, "effectiveness"),
        ((TAU,), {"effectiveness": (-0.1, 1.0, 1.0)}, "effectiveness"),
        ((TAU,), {"effectiveness": (1.0, 1.0)}, "effectiveness"),
        ((TAU,), {"effectiveness": (True, 1.0, 1.0)}, "effectiveness"),
        ((TAU,), {"effectiveness": ("1", 1.0, 1.0)}, "effectiveness"),
        ((TAU,), {"effectiveness": (float("inf"), 1.0, 1.0)}, "effectiveness"),
        ((TAU, "qp"), {"limits": (-1.0, 50.0, 30.0)}, "limits"),
        ((TAU, "qp"), {"limits": (float("inf"), 50.0, 30.0)}, "limits"),
        ((TAU, "qp"), {"limits": 50.0}, "limits"),
        ((TAU, "weighted_pseudo_inverse"), {"weights": (0.0, 1.0, 1.0)}, "weights"),
        ((TAU, "weighted_pseudo_inverse"), {"weights": (1.0, 1.0)}, "weights"),
        ((TAU, "nominal"), {"weights": (1.0, 1.0, 1.0)}, "weights"),
        ((TAU, "nominal"), {"backend": "compiled"}, "backend"),
        ((TAU, "qp"), {"backend": "gpu"}, "backend"),
        ((TAU,), {"vehicle": "paper"}, "vehicle"),
        ((TAU,), {"vehicle": V, "L_f": 1.0, "L_a": 1.5}, "L_f"),
        ((TAU,), {"L_f": 1.0}, "L_a"),
        ((TAU,), {"L_f": -1.0, "L_a": 1.5}, "L_f"),
        ((TAU,), {"L_f": True, "L_a": 1.5}, "L_f"),
        ((TAU,), {"L_f": 1.0, "L_a": float("nan")}, "L_a"),
    ],
)
def test_bad_arguments_raise_parameter_error_naming_them(args, kwargs, name):
    with pytest.raises(ParameterError, match=name):
        allocate(*args, **kwargs)


def test_the_vehicle_supplies_geometry_and_limits():
    small = V.replace(F_lim=10.0, M_lim=5.0, L_f=0.5)
    u = allocate((100.0, 0.0), "bounded_least_squares", vehicle=small, backend="compiled")
    assert np.all(np.abs(u) <= small.limits)
    assert u[0] == pytest.approx(10.0) and u[1] == pytest.approx(10.0)
    same = allocate((100.0, 0.0), "qp", L_f=0.5, L_a=V.L_a, limits=small.limits)
    assert np.allclose(u, same, rtol=0, atol=1e-6)
    assert allocate(TAU).shape == (3,)
