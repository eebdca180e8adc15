"""Control allocation for the heave/pitch actuators: one entry point, one registry.

The vehicle makes its heave force and pitch moment with three actuators,
``u = [u_f, u_a, u_y]`` (front thruster [N], aft thruster [N], control-surface
moment [N m]), through the configuration matrix of Eq. 13,

    [tau_Z, tau_M] = T u,    T = [[1, 1, 0], [-L_f, L_a, 1]].

An actuator with effectiveness ``k_i`` in [0, 1] delivers ``k_i u_i``, so the
matrix that maps the commands to the delivered forces is ``T_k = T diag(k)``.
:func:`allocate` turns a commanded pair ``tau_c = (tauc_Z, tauc_M)`` [N, N m]
into ``u`` with one of the methods of :data:`ALLOCATION_METHODS`.

Two kinds of method:

* *unbounded* (``"nominal"``, ``"fault_tolerant"``, ``"pseudo_inverse"``,
  ``"weighted_pseudo_inverse"``): a fixed or effectiveness-dependent matrix times
  ``tau_c``; the limits are not used (the actuator block clips);
* *bounded* (``"redistributed"``, ``"daisy_chain"``, ``"bounded_least_squares"``,
  ``"qp"``): the commands are within ``|u_i| <= limits_i``. The last two are
  *optimal*: they solve

      minimise ||T_k u - tau_c||  over  |u_i| <= limits_i,
      and among the minimisers, minimise u^T W u,

  so a feasible demand is met exactly and an infeasible one with the smallest
  shortfall ``||T_k u - tau_c||``. The first two are the classic heuristics:
  within the limits, but they can fall short of a demand that another command
  could meet (see their descriptions).

For the simulation loop, :func:`bounded_allocate_kernel` solves the optimal
bounded problem exactly in compiled code (``backend="compiled"`` of
``"bounded_least_squares"`` and ``"qp"``); the library backends
(:func:`scipy.optimize.lsq_linear`, a QP solver through qpsolvers) are the
references it is tested against.

Arguments are checked once, in :func:`allocate`; the kernel does no checking.
"""

from __future__ import annotations

import functools
import math
import numbers
import types
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import sparse
from scipy.optimize import lsq_linear

from ..exceptions import MissingExtraError, ParameterError, SimulationError
from .params import Vehicle, paper_vehicle

__all__ = [
    "ALLOCATION_METHODS",
    "AllocationMethod",
    "BACKENDS",
    "FAILED_BELOW",
    "QP_SOLVER",
    "QP_SOLVER_OPTIONS",
    "allocate",
    "bounded_allocate_kernel",
    "effective_matrix",
    "failed_actuators",
    "fault_tolerant_matrix",
    "lsq_allocate",
    "qp_allocate",
    "shortfall",
]

#: Effectiveness below which ``"fault_tolerant"`` and ``"pseudo_inverse"`` treat an
#: actuator as failed (the paper's methods know only healthy or failed actuators).
FAILED_BELOW = 0.5

#: ``backend`` values of :func:`allocate`.
BACKENDS = ("library", "compiled")

#: The QP solver (a qpsolvers name) used by ``"qp"`` with the library backend.
QP_SOLVER = "daqp"

#: Default settings of the QP solvers :func:`qp_allocate` knows: DAQP's primal tolerance is
#: 1e-6 by default (bounds overshoot by that much, and a clipped solution misses the demand
#: by as much), OSQP's 1e-3; quadprog solves to machine precision.
QP_SOLVER_OPTIONS: Mapping[str, Mapping[str, object]] = types.MappingProxyType(
    {
        "daqp": {"primal_tol": 1e-12, "dual_tol": 1e-12},
        "osqp": {
            "eps_abs": 1e-10,
            "eps_rel": 1e-10,
            "polishing": True,
            "max_iter": 200_000,
            "raise_error": False,
        },
        "quadprog": {},
    }
)

#: Actuator names, in the order of ``u``.
_ACTUATORS = ("front", "aft", "surface")


@dataclass(frozen=True)
class AllocationMethod:
    """What an allocation method does and which guarantees it gives.

    Attributes
    ----------
    description : str
        What the method computes, in one paragraph.
    bounded : bool
        The commands are always within the limits.
    optimal : bool
        A feasible demand is met exactly, an infeasible one with the smallest
        shortfall ``||T_k u - tau_c||`` (ties broken by the smallest ``u^T W u``).
    effectiveness_aware : bool
        The method uses the effectiveness; an actuator with effectiveness 0 gets
        no command.
    weighted : bool
        The method accepts ``weights``.
    backends : tuple of str
        The ``backend`` values it accepts.
    """

    description: str
    bounded: bool
    optimal: bool
    effectiveness_aware: bool
    weighted: bool
    backends: tuple[str, ...] = ("library",)


#: name -> :class:`AllocationMethod`, read-only.
ALLOCATION_METHODS: Mapping[str, AllocationMethod] = types.MappingProxyType(
    {
        "nominal": AllocationMethod(
            "The faultless allocation B_bar(0) of Eq. 14, whatever the effectiveness: the "
            "thrusters share the heave force so that they make no moment (u_f = L_a tauc_Z / L, "
            "u_a = L_f tauc_Z / L, L = L_f + L_a) and the surface makes the moment (u_y = "
            "tauc_M). Unbounded; not effectiveness-aware (a failed actuator is still commanded).",
            bounded=False,
            optimal=False,
            effectiveness_aware=False,
            weighted=False,
        ),
        "fault_tolerant": AllocationMethod(
            "The paper's switched allocation B_bar(delta) of Eq. 18. An actuator whose "
            "effectiveness is below FAILED_BELOW (0.5) is failed, the others are treated as "
            "healthy (a partial loss above the threshold is ignored). No failure: B_bar(0); aft "
            "thruster failed (delta = 1): u_f = tauc_Z, u_y = tauc_M + L_f tauc_Z; surface "
            "failed (delta = 2): the thrusters make heave and moment. Front thruster failed "
            "(no matrix in the paper; the mirror image of delta = 1): u_a = tauc_Z, u_y = "
            "tauc_M - L_a tauc_Z. Two or more failed: the pseudo-inverse of the remaining "
            "actuator's column. Unbounded.",
            bounded=False,
            optimal=False,
            effectiveness_aware=True,
            weighted=False,
        ),
        "pseudo_inverse": AllocationMethod(
            "u = pinv(T with the failed actuators' columns removed) tauc, failed meaning "
            "effectiveness below FAILED_BELOW: the least-norm command that meets the demand "
            "with the healthy actuators, treated as fully effective. Unbounded.",
            bounded=False,
            optimal=False,
            effectiveness_aware=True,
            weighted=False,
        ),
        "weighted_pseudo_inverse": AllocationMethod(
            "u = W^-1/2 pinv(T_k W^-1/2) tauc with T_k = T diag(k): the command of least "
            "u^T W u that meets the demand with the actuators' actual effectiveness (the "
            "least-squares one if the effective actuators cannot meet it). W = diag(weights), "
            "default the identity. Unbounded.",
            bounded=False,
            optimal=False,
            effectiveness_aware=True,
            weighted=True,
        ),
        "redistributed": AllocationMethod(
            "Redistributed weighted pseudo-inverse: start from the weighted pseudo-inverse; "
            "every actuator beyond its limit is set to that limit and fixed, and the rest of "
            "the demand is allocated again to the free actuators by their weighted "
            "pseudo-inverse; repeat until no free actuator exceeds its limit or none is free. "
            "Bounded; meets a feasible demand in most cases but not all (fixing an actuator at "
            "its limit can be the wrong choice).",
            bounded=True,
            optimal=False,
            effectiveness_aware=True,
            weighted=True,
        ),
        "daisy_chain": AllocationMethod(
            "Daisy chain, surface first: the control surface is asked for the whole moment "
            "(u_y = tauc_M / k_y, clipped to its limit); the thrusters are then asked for the "
            "heave force and the moment the surface could not make, through the pseudo-inverse "
            "of their effective columns, and each is clipped to its limit. Without saturation "
            "and with full effectiveness this is B_bar(0). Bounded; it falls short of feasible "
            "demands when the thrusters saturate while the surface has moment to spare, and "
            "with a failed thruster (the remaining one is asked for heave and moment at once).",
            bounded=True,
            optimal=False,
            effectiveness_aware=True,
            weighted=False,
        ),
        "bounded_least_squares": AllocationMethod(
            "The optimal bounded allocation: minimise ||T_k u - tauc|| within the limits, then "
            "u^T W u among the minimisers. Library backend: scipy.optimize.lsq_linear (BVLS, "
            "lsq_allocate) with the tie-break as a small Tikhonov term (1e-6 times the "
            "smallest non-zero singular value of T_k W^-1/2). Compiled backend: "
            "bounded_allocate_kernel, exact. Bounded and optimal.",
            bounded=True,
            optimal=True,
            effectiveness_aware=True,
            weighted=True,
            backends=BACKENDS,
        ),
        "qp": AllocationMethod(
            "The optimal bounded allocation as quadratic programmes with the limits as "
            "constraints, solved by QP_SOLVER (DAQP) through qpsolvers (qp_allocate): the least "
            "u^T W u with T_k u = tauc within the limits; if that is infeasible, the least "
            "||T_k u - tauc||^2 within the limits by three proximal-point QPs (strictly convex, "
            "and exact in the limit), then the least u^T W u that delivers the same forces. "
            "Compiled backend: bounded_allocate_kernel. Bounded and optimal.",
            bounded=True,
            optimal=True,
            effectiveness_aware=True,
            weighted=True,
            backends=BACKENDS,
        ),
    }
)


# --------------------------------------------------------------------------------------------
# The compiled exact solver
# --------------------------------------------------------------------------------------------

#: A free variable may exceed its bounds by this much (relative) and still be kept (clipped).
_FEASIBLE_TOL = 1e-10
#: Slack of the KKT sign conditions, relative to |T_j| times the problem's scale.
_KKT_TOL = 1e-12
#: The free columns' Gram matrix G is taken as rank 1 when det G <= this * (trace G)^2.
_RANK_TOL = 1e-12


@numba.njit(cache=True, inline="always")
def _bound_ok(s, g, tol):
    """KKT sign condition of one variable: at its lower bound (s = 1) the gradient g of
    the squared residual must be >= 0, at its upper bound (s = 2) <= 0; free (s = 0): none
    (the face solution makes g zero)."""
    if s == 1:
        return g >= -tol
    if s == 2:
        return g <= tol
    return True


@numba.njit(cache=True, inline="always")
def _face_candidate(code, T, tau, lo, hi, scale):
    """The least-norm least-squares point of one face of the box.

    ``code`` in 0..26 holds one base-3 digit per variable: 0 free, 1 at its lower
    bound, 2 at its upper bound. The free variables solve min ||T u - tau|| with the
    others fixed, least-norm if that is not unique. Returns (within, kkt, u0, u1, u2,
    squared residual, squared norm): ``within`` is False if a free variable falls
    outside its bounds (beyond a small tolerance; within it, it is clipped); ``kkt``
    tells whether the bound variables satisfy the KKT sign conditions, i.e. whether
    the point minimises the residual over the whole box.
    """
    s0 = code % 3
    s1 = (code // 3) % 3
    s2 = code // 9
    x0 = lo[0] if s0 == 1 else (hi[0] if s0 == 2 else 0.0)
    x1 = lo[1] if s1 == 1 else (hi[1] if s1 == 2 else 0.0)
    x2 = lo[2] if s2 == 1 else (hi[2] if s2 == 2 else 0.0)
    # what the free variables have to deliver
    b0 = tau[0] - T[0, 0] * x0 - T[0, 1] * x1 - T[0, 2] * x2
    b1 = tau[1] - T[1, 0] * x0 - T[1, 1] * x1 - T[1, 2] * x2
    # Gram matrix G = A A^T of the free columns A
    g00 = 0.0
    g01 = 0.0
    g11 = 0.0
    if s0 == 0:
        g00 += T[0, 0] * T[0, 0]
        g01 += T[0, 0] * T[1, 0]
        g11 += T[1, 0] * T[1, 0]
    if s1 == 0:
        g00 += T[0, 1] * T[0, 1]
        g01 += T[0, 1] * T[1, 1]
        g11 += T[1, 1] * T[1, 1]
    if s2 == 0:
        g00 += T[0, 2] * T[0, 2]
        g01 += T[0, 2] * T[1, 2]
        g11 += T[1, 2] * T[1, 2]
    # least-norm least squares: x_free = A^T y with y = G^-1 b (rank 2) or b / trace G
    # (rank 1: pinv(A) = A^T / ||A||_F^2); no free column or all zero: y = 0
    tr = g00 + g11
    y0 = 0.0
    y1 = 0.0
    if tr > 0.0:
        det = g00 * g11 - g01 * g01
        if det > _RANK_TOL * tr * tr:
            y0 = (g11 * b0 - g01 * b1) / det
            y1 = (g00 * b1 - g01 * b0) / det
        else:
            y0 = b0 / tr
            y1 = b1 / tr
    within = True
    if s0 == 0:
        x0 = T[0, 0] * y0 + T[1, 0] * y1
        m = _FEASIBLE_TOL * (1.0 + abs(lo[0]) + abs(hi[0]))
        if x0 < lo[0] - m or x0 > hi[0] + m:
            within = False
        x0 = min(max(x0, lo[0]), hi[0])
    if s1 == 0:
        x1 = T[0, 1] * y0 + T[1, 1] * y1
        m = _FEASIBLE_TOL * (1.0 + abs(lo[1]) + abs(hi[1]))
        if x1 < lo[1] - m or x1 > hi[1] + m:
            within = False
        x1 = min(max(x1, lo[1]), hi[1])
    if s2 == 0:
        x2 = T[0, 2] * y0 + T[1, 2] * y1
        m = _FEASIBLE_TOL * (1.0 + abs(lo[2]) + abs(hi[2]))
        if x2 < lo[2] - m or x2 > hi[2] + m:
            within = False
        x2 = min(max(x2, lo[2]), hi[2])
    if not within:
        return False, False, x0, x1, x2, np.inf, np.inf
    r0 = T[0, 0] * x0 + T[0, 1] * x1 + T[0, 2] * x2 - tau[0]
    r1 = T[1, 0] * x0 + T[1, 1] * x1 + T[1, 2] * x2 - tau[1]
    # gradient T^T r of the squared residual / 2, and the KKT sign conditions
    t = _KKT_TOL * scale
    kkt = (
        _bound_ok(s0, T[0, 0] * r0 + T[1, 0] * r1, t * (abs(T[0, 0]) + abs(T[1, 0])))
        and _bound_ok(s1, T[0, 1] * r0 + T[1, 1] * r1, t * (abs(T[0, 1]) + abs(T[1, 1])))
        and _bound_ok(s2, T[0, 2] * r0 + T[1, 2] * r1, t * (abs(T[0, 2]) + abs(T[1, 2])))
    )
    return within, kkt, x0, x1, x2, r0 * r0 + r1 * r1, x0 * x0 + x1 * x1 + x2 * x2


@numba.njit(cache=True)
def bounded_allocate_kernel(
    T_eff: NDArray[np.float64],
    tau: NDArray[np.float64],
    lo: NDArray[np.float64],
    hi: NDArray[np.float64],
    out: NDArray[np.float64],
) -> float:
    """Exact bounded least squares for 2 outputs and 3 actuators, compiled.

    Solves

        minimise ||T_eff u - tau||  subject to  lo <= u <= hi,
        then, among the minimisers, minimise ||u||,

    by enumerating the 27 faces of the box (each variable at its lower bound, at
    its upper bound or free). On each face the free variables get the least-norm
    least-squares solution in closed form; it is a candidate if they stay within
    their bounds. The solution is a candidate: on the face of its own active
    bounds, the KKT conditions make it that face's least-norm least-squares point.
    A candidate minimises the residual over the box if and only if the gradient
    T_eff^T r (r = T_eff u - tau) points into the box at its bound variables (the
    KKT sign conditions, checked to a slack of 1e-12 |T_eff[:, j]| times the
    problem's scale |tau| + sum_j |T_eff[:, j]| max(|lo_j|, |hi_j|)); the
    solution is the minimiser of least norm. (Comparing residual norms instead
    would not resolve errors orthogonal to a large residual.) Should round-off
    leave no candidate passing the test, the one of least residual is returned.
    If the unconstrained least-norm least-squares point (all variables free) is
    within the box, it is the solution at once: the unsaturated case costs one face.

    No argument checks and no heap allocation: the caller provides float64
    arrays of the right shapes with ``lo <= hi``, finite values.

    Parameters
    ----------
    T_eff : (2, 3) ndarray
        Effective configuration matrix T diag(k) [-, m].
    tau : (2,) ndarray
        Demanded heave force and pitch moment [N, N m].
    lo, hi : (3,) ndarray
        Lower and upper bounds of u [N, N, N m].
    out : (3,) ndarray
        Receives the solution u [N, N, N m].

    Returns
    -------
    float
        The shortfall ||T_eff u - tau|| of the solution [N, N m mixed].
    """
    scale = abs(tau[0]) + abs(tau[1])
    for j in range(3):
        scale += (abs(T_eff[0, j]) + abs(T_eff[1, j])) * max(abs(lo[j]), abs(hi[j]))
    # the unconstrained least-norm least-squares point, if within the box, is the solution
    within, kkt, x0, x1, x2, res, nrm = _face_candidate(0, T_eff, tau, lo, hi, scale)
    if within:
        out[0] = x0
        out[1] = x1
        out[2] = x2
        return math.sqrt(res)
    least = np.inf  # norm of the best minimiser so far
    chosen = np.inf  # its squared residual
    fallback = np.inf  # least squared residual of any candidate (all-bound faces always are)
    f0 = f1 = f2 = 0.0
    for code in range(1, 27):
        within, kkt, x0, x1, x2, res, nrm = _face_candidate(code, T_eff, tau, lo, hi, scale)
        if not within:
            continue
        if kkt and nrm < least:
            least = nrm
            chosen = res
            out[0] = x0
            out[1] = x1
            out[2] = x2
        if res < fallback:
            fallback = res
            f0, f1, f2 = x0, x1, x2
    if least == np.inf:
        out[0] = f0
        out[1] = f1
        out[2] = f2
        chosen = fallback
    return math.sqrt(chosen)


# --------------------------------------------------------------------------------------------
# Matrices
# --------------------------------------------------------------------------------------------


def effective_matrix(effectiveness: ArrayLike, L_f: float, L_a: float) -> NDArray[np.float64]:
    """T diag(k): the map from commands to delivered [tau_Z, tau_M].

    Parameters
    ----------
    effectiveness : (3,) array_like
        Effectiveness k of [front, aft, surface] [-], in [0, 1].
    L_f, L_a : float
        Distances of the front and aft thrusters from the body origin [m].

    Returns
    -------
    (2, 3) ndarray
        [[k_f, k_a, 0], [-L_f k_f, L_a k_a, k_y]] [-, m].
    """
    T = np.array([[1.0, 1.0, 0.0], [-float(L_f), float(L_a), 1.0]])
    return T * np.asarray(effectiveness, dtype=float)


def failed_actuators(effectiveness: ArrayLike) -> tuple[int, ...]:
    """Indices (0 front, 1 aft, 2 surface) of the actuators with effectiveness < FAILED_BELOW.

    Parameters
    ----------
    effectiveness : (3,) array_like
        Effectiveness of [front, aft, surface] [-].

    Returns
    -------
    tuple of int
        The failed actuators, in increasing order.
    """
    return tuple(
        i for i, k in enumerate(np.asarray(effectiveness, float).tolist()) if k < FAILED_BELOW
    )


def _pinv_columns(T: NDArray[np.float64], cols: tuple[int, ...]) -> NDArray[np.float64]:
    """pinv of T restricted to ``cols``, as a (3, 2) matrix with zero rows elsewhere."""
    P = np.zeros((3, 2))
    if cols:
        P[list(cols), :] = np.linalg.pinv(T[:, list(cols)])
    return P


def fault_tolerant_matrix(failed: tuple[int, ...], L_f: float, L_a: float) -> NDArray[np.float64]:
    """The allocation matrix B with u = B tauc of ``"fault_tolerant"`` (entries [-], [1/m], [m]).

    Parameters
    ----------
    failed : tuple of int
        Failed actuators (0 front, 1 aft, 2 surface), as :func:`failed_actuators` gives.
    L_f, L_a : float
        Distances of the front and aft thrusters from the body origin [m].

    Returns
    -------
    (3, 2) ndarray
        ``()``: B_bar(0) of Eq. 14; ``(1,)``: B_bar(1); ``(2,)``: B_bar(2) (Eq. 18);
        ``(0,)``: the front-thruster analogue [[0, 0], [1, 0], [-L_a, 1]] (the aft
        thruster makes all the heave and the surface cancels its moment L_a u_a, so
        T B = I); two or more: the pseudo-inverse of the remaining column.
    """
    L = L_f + L_a
    failed = tuple(sorted(set(failed)))
    if failed == ():
        return np.array([[L_a / L, 0.0], [L_f / L, 0.0], [0.0, 1.0]])
    if failed == (0,):
        return np.array([[0.0, 0.0], [1.0, 0.0], [-L_a, 1.0]])
    if failed == (1,):
        return np.array([[1.0, 0.0], [0.0, 0.0], [L_f, 1.0]])
    if failed == (2,):
        return np.array([[L_a, -1.0], [L_f, 1.0], [0.0, 0.0]]) / L
    healthy = tuple(i for i in range(3) if i not in failed)
    return _pinv_columns(effective_matrix(np.ones(3), L_f, L_a), healthy)


def shortfall(
    tau_c: ArrayLike, u: ArrayLike, effectiveness: ArrayLike, L_f: float, L_a: float
) -> float:
    """||T_k u - tau_c||: how far the delivered forces are from the demand.

    Parameters
    ----------
    tau_c : (2,) array_like
        Demanded [tauc_Z, tauc_M] [N, N m].
    u : (3,) array_like
        Commands [u_f, u_a, u_y] [N, N, N m].
    effectiveness : (3,) array_like
        Effectiveness of [front, aft, surface] [-].
    L_f, L_a : float
        Distances of the front and aft thrusters from the body origin [m].

    Returns
    -------
    float
        The Euclidean norm of the force and moment error [N and N m mixed].
    """
    T_k = effective_matrix(effectiveness, L_f, L_a)
    return float(np.linalg.norm(T_k @ np.asarray(u, float) - np.asarray(tau_c, float)))


# --------------------------------------------------------------------------------------------
# The methods: f(tau, k, limits, L_f, L_a, weights, backend) -> u
# --------------------------------------------------------------------------------------------


def _weighted_pinv(T_k: NDArray[np.float64], w: NDArray[np.float64], cols) -> NDArray[np.float64]:
    """W^-1/2 pinv(T_k W^-1/2) restricted to ``cols`` (zero rows elsewhere)."""
    s = 1.0 / np.sqrt(w)
    return _pinv_columns(T_k * s, tuple(cols)) * s[:, None]


@functools.lru_cache(maxsize=64)
def _switched_matrix(kind: str, failed: tuple[int, ...], L_f: float, L_a: float):
    """The matrices of the switched methods, which depend on the failed set only."""
    if kind == "fault_tolerant":
        B = fault_tolerant_matrix(failed, L_f, L_a)
    else:
        healthy = tuple(i for i in range(3) if i not in failed)
        B = _pinv_columns(effective_matrix(np.ones(3), L_f, L_a), healthy)
    B.setflags(write=False)
    return B


def _nominal(tau, k, lim, L_f, L_a, w, backend):
    return _switched_matrix("fault_tolerant", (), L_f, L_a) @ tau


def _fault_tolerant(tau, k, lim, L_f, L_a, w, backend):
    return _switched_matrix("fault_tolerant", failed_actuators(k), L_f, L_a) @ tau


def _pseudo_inverse(tau, k, lim, L_f, L_a, w, backend):
    return _switched_matrix("pseudo_inverse", failed_actuators(k), L_f, L_a) @ tau


def _weighted_pseudo_inverse(tau, k, lim, L_f, L_a, w, backend):
    T_k = effective_matrix(k, L_f, L_a)
    return _weighted_pinv(T_k, w, np.flatnonzero(k > 0)) @ tau


def _redistributed(tau, k, lim, L_f, L_a, w, backend):
    T_k = effective_matrix(k, L_f, L_a)
    u = np.zeros(3)
    free = [i for i in range(3) if k[i] > 0]
    while free:
        fixed = [i for i in range(3) if i not in free]
        rest = tau - T_k[:, fixed] @ u[fixed]
        u[free] = (_weighted_pinv(T_k, w, free) @ rest)[free]
        over = [i for i in free if abs(u[i]) > lim[i]]
        if not over:
            break
        for i in over:
            u[i] = math.copysign(lim[i], u[i])
            free.remove(i)
    return u


def _daisy_chain(tau, k, lim, L_f, L_a, w, backend):
    T_k = effective_matrix(k, L_f, L_a)
    u = np.zeros(3)
    if k[2] > 0:  # group 1: the surface, for the moment
        u[2] = np.clip(tau[1] / k[2], -lim[2], lim[2])
    thrusters = tuple(i for i in (0, 1) if k[i] > 0)  # group 2: the thrusters, for the rest
    rest = tau - T_k[:, 2] * u[2]
    u[:2] = np.clip((_pinv_columns(T_k, thrusters) @ rest)[:2], -lim[:2], lim[:2])
    return u


def lsq_allocate(
    T_eff: NDArray[np.float64],
    tau: NDArray[np.float64],
    lo: NDArray[np.float64],
    hi: NDArray[np.float64],
) -> NDArray[np.float64]:
    """The bounded problem of :func:`bounded_allocate_kernel` by :func:`scipy.optimize.lsq_linear`.

    The library reference of ``"bounded_least_squares"``. BVLS solves
    min ||T_eff u - tau||^2 + eps^2 ||u||^2 within the bounds, with eps = 1e-6
    times the smallest non-zero singular value of ``T_eff``: the Tikhonov term
    picks the least-norm minimiser when the minimiser is not unique and moves
    the residual by a relative O(1e-12) otherwise. Variables with ``lo == hi`` (to
    1e-12, relative) are fixed there (lsq_linear needs ``lo < hi``). No argument checks.

    Parameters
    ----------
    T_eff : (2, 3) ndarray
        Effective configuration matrix [-, m].
    tau : (2,) ndarray
        Demanded heave force and pitch moment [N, N m].
    lo, hi : (3,) ndarray
        Bounds of u, ``lo <= hi`` [N, N, N m].

    Returns
    -------
    (3,) ndarray
        The commands u, within the bounds [N, N, N m].
    """
    u, free, A, rest = _fix_equal_bounds(T_eff, tau, lo, hi)
    if free.size:
        sv = np.linalg.svd(A, compute_uv=False)
        nonzero = sv[sv > 1e-12 * max(sv[0], 1e-300)]
        eps = 1e-6 * (nonzero[-1] if nonzero.size else 1.0)
        M = np.vstack([A, eps * np.eye(free.size)])
        rhs = np.concatenate([rest, np.zeros(free.size)])
        sol = lsq_linear(M, rhs, bounds=(lo[free], hi[free]), method="bvls", tol=1e-15)
        u[free] = np.clip(sol.x, lo[free], hi[free])
    return u


def qp_allocate(
    T_eff: NDArray[np.float64],
    tau: NDArray[np.float64],
    lo: NDArray[np.float64],
    hi: NDArray[np.float64],
    *,
    solver: str = QP_SOLVER,
    rho: float = 1e-6,
    prox: int = 3,
    **options: Any,
) -> NDArray[np.float64]:
    """The bounded problem of :func:`bounded_allocate_kernel` by quadratic programmes.

    The library backend of ``"qp"``, through qpsolvers:

    1. the least ||u||^2 with T_eff u = tau (its row-space part, so a rank-deficient
       T_eff is handled) and lo <= u <= hi. If the solver finds it, the demand is
       met, to the solver's precision;
    2. otherwise (infeasible), the least ||T_eff u - tau||^2 within the bounds, by
       ``prox`` proximal-point steps u_{j+1} = argmin ||T_eff u - tau||^2 +
       r ||D (u - u_j)||^2 from u_0 = 0, in the variables D u scaled to unit columns
       (D = diag of the column norms), r = ``rho`` times the smallest non-zero
       singular value of T_eff D^-1 squared (each QP strictly convex; the steps
       remove the bias of the proximal term), then the least ||u||^2 that delivers
       the same forces T_eff u.

    Variables with ``lo == hi`` (to 1e-12, relative) are fixed there. No argument checks.

    Parameters
    ----------
    T_eff : (2, 3) ndarray
        Effective configuration matrix [-, m].
    tau : (2,) ndarray
        Demanded heave force and pitch moment [N, N m].
    lo, hi : (3,) ndarray
        Bounds of u, ``lo <= hi`` [N, N, N m].
    solver : str
        A qpsolvers solver name (default :data:`QP_SOLVER`).
    rho : float
        Relative weight of the proximal term [-].
    prox : int
        Number of proximal-point steps.
    **options
        Solver settings, over :data:`QP_SOLVER_OPTIONS`.

    Returns
    -------
    (3,) ndarray
        The commands u, within the bounds [N, N, N m].

    Raises
    ------
    SimulationError
        The solver failed on the shortfall problem (which is always feasible).
    MissingExtraError
        qpsolvers or the solver is not installed.
    """
    qpsolvers = _qpsolvers()
    options = {**QP_SOLVER_OPTIONS.get(solver, {}), **options}
    if solver in qpsolvers.sparse_solvers and solver not in qpsolvers.dense_solvers:
        matrix = sparse.csc_matrix  # what a sparse-only solver (OSQP) takes
    else:
        matrix = np.asarray
    u, free, A, rest = _fix_equal_bounds(T_eff, tau, lo, hi)
    n = free.size
    if n == 0:
        return u
    lof, hif = lo[free], hi[free]
    U, sv, Vt = np.linalg.svd(A, full_matrices=False)
    r = int(np.sum(sv > 1e-12 * max(sv[0], 1e-300)))
    if r == 0:  # nothing delivers any force: the least-norm command
        u[free] = np.clip(0.0, lof, hif)
        return u

    def least_norm(target):
        rhs = (U[:, :r].T @ target) / sv[:r]  # A v = target, on A's range, as Vt_r v = rhs
        with warnings.catch_warnings():  # infeasible is an answer here, not a failure
            warnings.filterwarnings("ignore", category=UserWarning, module="qpsolvers")
            return qpsolvers.solve_qp(
                matrix(np.eye(n)),
                np.zeros(n),
                A=matrix(Vt[:r]),
                b=rhs,
                lb=lof,
                ub=hif,
                solver=solver,
                **options,
            )

    x = least_norm(rest)
    if x is None:
        # least shortfall, in variables scaled to unit columns (a weak actuator's small
        # column would otherwise make the QPs ill-conditioned)
        c = np.linalg.norm(A, axis=0)
        c[c == 0.0] = 1.0
        As, los, his = A / c, lof * c, hif * c
        s_min = np.linalg.svd(As, compute_uv=False)
        s_min = s_min[s_min > 1e-12 * s_min[0]][-1]
        reg = rho * s_min**2
        H = matrix(As.T @ As + reg * np.eye(n))
        xs = np.zeros(n)
        for _ in range(prox):
            xs = qpsolvers.solve_qp(
                H, -As.T @ rest - reg * xs, lb=los, ub=his, solver=solver, **options
            )
            if xs is None:
                raise SimulationError(
                    f"QP solver {solver!r} failed on the (feasible) shortfall problem with "
                    f"T_eff = {T_eff.tolist()}, tau = {tau.tolist()}"
                )
            xs = np.clip(xs, los, his)
        x = np.clip(xs / c, lof, hif)
        polished = least_norm(A @ x)
        if polished is not None:
            x = polished
    u[free] = np.clip(x, lof, hif)
    return u


def _qpsolvers():
    try:
        import qpsolvers
    except ImportError as exc:  # pragma: no cover - the test extra installs it
        raise MissingExtraError(
            'allocate(method="qp") needs qpsolvers and DAQP: pip install "auvblocks[allocation]"'
            ' (or use backend="compiled")'
        ) from exc
    return qpsolvers


def _fix_equal_bounds(T_eff, tau, lo, hi):
    """Fix the variables whose bounds coincide to 1e-12 (relative) at their lower bound.

    The library solvers need lo < hi and misbehave on far narrower boxes than their
    tolerances; fixing such a variable moves the solution by at most the box's width.
    Returns (u with the fixed values, free indices, their columns, the demand left).
    """
    open_ = hi - lo > 1e-12 * (1.0 + np.abs(lo) + np.abs(hi))
    u = np.where(open_, 0.0, lo).astype(float)
    free = np.flatnonzero(open_)
    return u, free, T_eff[:, free], tau - T_eff @ u


def _scaled(T_k, lim, w):
    """The bounded problem in v = W^1/2 u, whose least ||v|| is the least u^T W u."""
    sw = np.sqrt(w)
    return T_k / sw, -lim * sw, lim * sw, sw


def _bounded(tau, k, lim, L_f, L_a, w, backend, library):
    A, lo, hi, sw = _scaled(effective_matrix(k, L_f, L_a), lim, w)
    if backend == "compiled":
        v = np.empty(3)
        bounded_allocate_kernel(A, tau, lo, hi, v)
    else:
        v = library(A, tau, lo, hi)
    return np.clip(v / sw, -lim, lim)


def _bounded_least_squares(tau, k, lim, L_f, L_a, w, backend):
    return _bounded(tau, k, lim, L_f, L_a, w, backend, lsq_allocate)


def _qp(tau, k, lim, L_f, L_a, w, backend):
    return _bounded(tau, k, lim, L_f, L_a, w, backend, qp_allocate)


_IMPLEMENTATIONS: dict[str, Callable[..., NDArray[np.float64]]] = {
    "nominal": _nominal,
    "fault_tolerant": _fault_tolerant,
    "pseudo_inverse": _pseudo_inverse,
    "weighted_pseudo_inverse": _weighted_pseudo_inverse,
    "redistributed": _redistributed,
    "daisy_chain": _daisy_chain,
    "bounded_least_squares": _bounded_least_squares,
    "qp": _qp,
}


# --------------------------------------------------------------------------------------------
# The entry point and its checks
# --------------------------------------------------------------------------------------------


def _is_real(x) -> bool:
    return isinstance(x, numbers.Real) and not isinstance(x, (bool, np.bool_))


def _vector(value, name: str, n: int) -> NDArray[np.float64]:
    """``value`` as a float vector of length n: finite real numbers, no bools or strings."""
    expected = f"{n} finite real numbers"
    if isinstance(value, np.ndarray) and value.dtype.kind in "iuf" and value.shape == (n,):
        a = value.astype(float)  # the common cases first: a numeric array,
    elif (
        isinstance(value, (tuple, list))
        and len(value) == n
        and all(type(x) is float or type(x) is int for x in value)
    ):
        a = np.array(value, dtype=float)  # or a tuple of Python numbers (not bools)
    else:
        if isinstance(value, (str, bytes)):
            raise ParameterError(f"{name} must be {expected}, got {value!r}")
        try:
            items = np.asarray(value, dtype=object)
        except (TypeError, ValueError) as exc:
            raise ParameterError(f"{name} must be {expected}, got {value!r}") from exc
        if items.shape != (n,):
            raise ParameterError(
                f"{name} must have shape ({n},), got {value!r} (shape {items.shape})"
            )
        if not all(_is_real(x) for x in items):
            raise ParameterError(f"{name} must be {expected}, got {value!r}")
        a = items.astype(float)
    if not all(math.isfinite(x) for x in a.tolist()):
        raise ParameterError(f"{name} must be {expected}, got {value!r}")
    return a


def _length(value, name: str) -> float:
    if not _is_real(value) or not math.isfinite(float(value)) or float(value) <= 0:
        raise ParameterError(f"{name} must be a finite real number > 0 [m], got {value!r}")
    return float(value)


@functools.cache
def _default_vehicle() -> Vehicle:
    return paper_vehicle()


def allocate(
    tau_c: ArrayLike,
    method: str = "fault_tolerant",
    *,
    effectiveness: ArrayLike = (1.0, 1.0, 1.0),
    limits: ArrayLike | None = None,
    vehicle: Vehicle | None = None,
    L_f: float | None = None,
    L_a: float | None = None,
    weights: ArrayLike | None = None,
    backend: str = "library",
) -> NDArray[np.float64]:
    """Allocate a commanded heave force and pitch moment to the three actuators.

    Parameters
    ----------
    tau_c : (2,) array_like
        Commanded (tauc_Z, tauc_M) [N, N m].
    method : str
        A key of :data:`ALLOCATION_METHODS` (default ``"fault_tolerant"``, Eq. 18).
    effectiveness : (3,) array_like
        Detected effectiveness of [front thruster, aft thruster, surface] [-], each
        in [0, 1]; actuator i delivers k_i u_i. Default: all healthy.
    limits : (3,) array_like, optional
        Limits of |u_f|, |u_a| [N] and |u_y| [N m], each >= 0. Default: the
        vehicle's (``Vehicle.limits``). Used by the bounded methods only.
    vehicle : Vehicle, optional
        Supplies L_f, L_a and the default limits. Default: :func:`paper_vehicle`.
    L_f, L_a : float, optional
        Thruster distances from the body origin [m], instead of a vehicle (give
        both or neither, and not with ``vehicle``).
    weights : (3,) array_like, optional
        Positive diagonal of W in the cost u^T W u [1/N^2, 1/N^2, 1/(N m)^2 up to
        a common factor]; only for methods with ``weighted`` in the registry.
        Default: the identity. (Only a diagonal W keeps a zero-effectiveness
        actuator at zero command.)
    backend : {"library", "compiled"}
        ``"compiled"`` runs :func:`bounded_allocate_kernel`; accepted by the methods
        whose registry entry lists it (``"bounded_least_squares"``, ``"qp"``).

    Returns
    -------
    (3,) ndarray
        Commands [u_f, u_a, u_y] [N, N, N m].

    Raises
    ------
    ParameterError
        An argument has the wrong type, shape or range; the message names it.
    MissingExtraError
        ``method="qp"`` with the library backend and qpsolvers/DAQP not installed.
    """
    if not isinstance(method, str) or method not in ALLOCATION_METHODS:
        listed = ", ".join(repr(m) for m in ALLOCATION_METHODS)
        raise ParameterError(f"method must be one of {listed}, got {method!r}")
    spec = ALLOCATION_METHODS[method]
    if not isinstance(backend, str) or backend not in spec.backends:
        listed = ", ".join(repr(b) for b in spec.backends)
        raise ParameterError(
            f"backend must be one of {listed} for method {method!r}, got {backend!r}"
        )
    tau = _vector(tau_c, "tau_c", 2)
    k = _vector(effectiveness, "effectiveness", 3)
    if not all(0.0 <= x <= 1.0 for x in k.tolist()):
        bad = ", ".join(
            f"{n} {x!r}" for n, x in zip(_ACTUATORS, k.tolist(), strict=True) if not 0.0 <= x <= 1.0
        )
        raise ParameterError(
            f"effectiveness must be in [0, 1] for each of [front, aft, surface], got "
            f"{k.tolist()} ({bad})"
        )
    if vehicle is not None:
        if not isinstance(vehicle, Vehicle):
            raise ParameterError(f"vehicle must be a Vehicle, got {vehicle!r}")
        if L_f is not None or L_a is not None:
            raise ParameterError(
                f"give vehicle or L_f and L_a, not both (got L_f={L_f!r}, L_a={L_a!r})"
            )
        lf, la = vehicle.L_f, vehicle.L_a
    elif L_f is None and L_a is None:
        vehicle = _default_vehicle()
        lf, la = vehicle.L_f, vehicle.L_a
    elif L_f is None or L_a is None:
        raise ParameterError(f"give both L_f and L_a or neither, got L_f={L_f!r}, L_a={L_a!r}")
    else:
        lf, la = _length(L_f, "L_f"), _length(L_a, "L_a")
    if limits is None:
        lim = np.asarray((vehicle or _default_vehicle()).limits, dtype=float)
    else:
        lim = _vector(limits, "limits", 3)
        if min(lim.tolist()) < 0.0:
            raise ParameterError(f"limits must be >= 0 [N, N, N m], got {lim.tolist()}")
    if weights is None:
        w = np.ones(3)
    elif not spec.weighted:
        raise ParameterError(
            f"weights are not used by method {method!r}; got weights={weights!r}"
            " (methods with weights: "
            + ", ".join(repr(m) for m, s in ALLOCATION_METHODS.items() if s.weighted)
            + ")"
        )
    else:
        w = _vector(weights, "weights", 3)
        if min(w.tolist()) <= 0.0:
            raise ParameterError(f"weights must be > 0, got {w.tolist()}")
    u = _IMPLEMENTATIONS[method](tau, k, lim, lf, la, w, backend)
    return np.asarray(u, dtype=float).reshape(3)
