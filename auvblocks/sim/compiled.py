"""The Figure 5 closed loop as ONE python-control system, for fast simulation.

:func:`fused_closed_loop` takes the arguments of :func:`auvblocks.closed_loop`
and returns a single ``ct.nlsys`` with the same input (``Delta_*``), the same
outputs in the same order (:data:`auvblocks.diagram.DIAGRAM_OUTPUTS`) and the
same state names in the same order as the interconnect. Its right-hand side
calls the compiled kernels of :mod:`auvblocks.kernels` - the very functions the
block factories call - wired as in the diagram, so the two systems are
interchangeable (``tests/test_fused.py`` checks they give the same
trajectories) and ``ct.linearize``, ``ct.find_operating_point`` and
``ct.interconnect`` work on it as on the diagram.

What is not compiled: the reference trajectory and the fault schedule, which
are user objects evaluated in Python at each time (the allocation matrices
B_bar(delta) are computed once, by the functions of :mod:`auvblocks.allocation`).

The system also carries a :class:`FusedLoop` (attribute ``fused``) that
:func:`auvblocks.simulate` uses to skip python-control's per-call overhead and
to evaluate all output samples in one compiled loop.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
from numpy.typing import NDArray

from .._checks import choice
from ..blocks.allocation import FAULT_STATES, allocation_matrix, pseudo_inverse_matrix
from ..blocks.faults import FaultSchedule, detect
from ..blocks.plant import CORIOLIS_OPTIONS, RESTORING_OPTIONS
from ..blocks.reference import Trajectory
from ..exceptions import ParameterError, SingularityError
from ..model import kernels as _k
from ..model.gnc import PITCH_SINGULARITY_TOL
from ..model.params import Gains, Vehicle
from ..model.signals import ACTUATORS, DELTA, DOF, ETA, NU
from ..sim.diagram import DIAGRAM_OUTPUTS, resolve_options

__all__ = ["fused_closed_loop", "FusedLoop", "FUSED_STATES", "pack_parameters"]

#: State names of the fused system: those of the interconnect, in its order.
FUSED_STATES = (
    tuple(f"controller_Delta_hat_{d}" for d in DOF)
    + tuple(f"act_{a}_{s}" for a in ACTUATORS for s in ("xi", "xi_dot"))
    + tuple(f"plant_{n}" for n in ETA + NU)
)

NSTATES = len(FUSED_STATES)
NOUTPUTS = len(DIAGRAM_OUTPUTS)

# Layout of the packed parameter vector (see pack_parameters).
_M, _MINV, _DLIN, _DQUAD, _KP, _LAM, _KD = 0, 36, 72, 78, 84, 90, 96
_LIM, _K, _A1, _A2, _RBG, _RBB, _LF, _LA = 102, 105, 108, 111, 114, 117, 120, 121
_GAMMA, _LAMBDA, _EPS, _W, _B = 126, 127, 128, 129, 130
_PROPOSED, _FILTER_FIRST, _CORIOLIS, _RESTORING = 131, 132, 133, 134
_NPARAM = 135


def pack_parameters(
    *,
    controller: str,
    actuator_model: str,
    vehicle: Vehicle,
    gains: Gains,
    coriolis: str,
    restoring: str,
) -> NDArray[np.float64]:
    """All numbers the fused right-hand side needs, in one float vector.

    Returns
    -------
    (135,) array
        M, M^-1, damping, gains, limits, saturation weights, actuator lags,
        centres of gravity/buoyancy, the lever arms of Eq. 13 and the option
        flags, at the offsets the compiled kernel reads.
    """
    P = np.zeros(_NPARAM)
    P[_M : _M + 36] = vehicle.M.ravel()
    P[_MINV : _MINV + 36] = np.linalg.inv(vehicle.M).ravel()
    P[_DLIN : _DLIN + 6] = vehicle.D_lin
    P[_DQUAD : _DQUAD + 6] = vehicle.D_quad
    P[_KP : _KP + 6] = gains.Kp
    P[_LAM : _LAM + 6] = gains.Lambda
    P[_KD : _KD + 6] = gains.Kd
    P[_LIM : _LIM + 3] = vehicle.limits
    P[_K : _K + 3] = gains.k
    lags = (vehicle.thruster_tf, vehicle.thruster_tf, vehicle.surface_tf)
    P[_A1 : _A1 + 3] = [a1 for a1, _ in lags]
    P[_A2 : _A2 + 3] = [a2 for _, a2 in lags]
    P[_RBG : _RBG + 3] = vehicle.r_bg
    P[_RBB : _RBB + 3] = vehicle.r_bb
    P[_LF], P[_LA] = vehicle.L_f, vehicle.L_a
    P[_GAMMA], P[_LAMBDA], P[_EPS] = gains.gamma, gains.lam, gains.eps
    P[_W], P[_B] = vehicle.W, vehicle.B
    P[_PROPOSED] = float(controller == "proposed")
    P[_FILTER_FIRST] = float(actuator_model == "filter_then_saturate")
    P[_CORIOLIS] = float(coriolis == "m2c")
    P[_RESTORING] = float(restoring == "gvect")
    P.setflags(write=False)
    return P


@_k.jit
def _loop_eval(x, ref, health, delta, Delta, P, Bm, xdot, y):
    """One evaluation of the wired diagram: writes dx/dt into ``xdot`` and, if ``y`` has
    entries, the outputs (DIAGRAM_OUTPUTS order) into ``y``."""
    Delta_hat = x[0:6].copy()
    eta = x[12:18].copy()
    nu = x[18:24].copy()
    eta_d = ref[0:6].copy()
    eta_d_dot = ref[6:12].copy()
    eta_d_ddot = ref[12:18].copy()
    M = P[_M : _M + 36].copy().reshape((6, 6))
    M_inv = P[_MINV : _MINV + 36].copy().reshape((6, 6))
    D_lin = P[_DLIN : _DLIN + 6].copy()
    D_quad = P[_DQUAD : _DQUAD + 6].copy()
    Kp = P[_KP : _KP + 6].copy()
    Lam = P[_LAM : _LAM + 6].copy()
    Kd = P[_KD : _KD + 6].copy()
    limits = P[_LIM : _LIM + 3].copy()
    coriolis = int(P[_CORIOLIS])
    filter_first = P[_FILTER_FIRST] > 0.5
    # actuators: sensed outputs and rates (Eqs. 36-39, fault mask)
    F = np.zeros(3)
    F_dot = np.zeros(3)
    for i in range(3):
        F[i], F_dot[i] = _k.actuator_output(
            x[6 + 2 * i], x[7 + 2 * i], health[i], limits[i], filter_first
        )
    # controller (Eq. 3 or Eq. 30)
    if P[_PROPOSED] > 0.5:
        tau_c, s = _k.saturation_aware_law(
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
            P[_K : _K + 3].copy(),
            P[_LAMBDA],
            P[_EPS],
        )
    else:
        tau_c, s = _k.pid_law(
            eta,
            nu,
            eta_d,
            eta_d_dot,
            eta_d_ddot,
            Delta_hat,
            M,
            D_lin,
            D_quad,
            Kp,
            Lam,
            Kd,
            coriolis,
        )
    # allocation (Eq. 14 / 18): u = B_bar(delta) [tauc_Z, tauc_M]
    u_cmd = _k.allocate(Bm[delta].copy(), tau_c[2], tau_c[4])
    # actuator map (Eq. 13)
    tau = _k.actuator_forces(F[0], F[1], F[2], P[_LF], P[_LA])
    # plant (Eqs. 1-2)
    eta_dot, nu_dot = _k.fossen_rhs(
        eta,
        nu,
        tau,
        Delta,
        M,
        M_inv,
        D_lin,
        D_quad,
        coriolis,
        int(P[_RESTORING]),
        P[_W],
        P[_B],
        P[_RBG : _RBG + 3].copy(),
        P[_RBB : _RBB + 3].copy(),
    )
    xdot[0:6] = P[_GAMMA] * s
    for i in range(3):
        xdot[6 + 2 * i], xdot[7 + 2 * i] = _k.actuator_rhs(
            x[6 + 2 * i],
            x[7 + 2 * i],
            u_cmd[i],
            health[i],
            P[_A1 + i],
            P[_A2 + i],
            limits[i],
            filter_first,
        )
    xdot[12:18] = eta_dot
    xdot[18:24] = nu_dot
    if y.shape[0] > 0:
        y[0:6] = eta
        y[6:12] = nu
        y[12:24] = ref[0:12]
        y[24:30] = tau_c
        y[30:33] = u_cmd
        y[33:36] = F
        y[36:39] = F_dot
        y[39:45] = tau
        y[45:48] = health
        y[48] = delta


@_k.jit
def _loop_rhs(x, ref, health, delta, Delta, P, Bm):
    xdot = np.empty(24)
    _loop_eval(x, ref, health, delta, Delta, P, Bm, xdot, np.empty(0))
    return xdot


@_k.jit
def _loop_outputs(X, REF, HEALTH, DELTAS, U, P, Bm):
    n = X.shape[1]
    Y = np.empty((49, n))
    xdot = np.empty(24)
    y = np.empty(49)
    for k in range(n):
        _loop_eval(
            X[:, k].copy(),
            REF[:, k].copy(),
            HEALTH[:, k].copy(),
            DELTAS[k],
            U[:, k].copy(),
            P,
            Bm,
            xdot,
            y,
        )
        Y[:, k] = y
    return Y


_NO_OUTPUT = np.empty(0)


class FusedLoop:
    """The closed loop's evaluation, bound to its parameters, reference and fault schedule.

    Parameters
    ----------
    params : (135,) array
        From :func:`pack_parameters`.
    allocations : (3, 3, 2) array
        B_bar for delta = 0, 1, 2 (all equal to B_bar(0) for the nominal allocation).
    trajectory : Trajectory
    schedule : FaultSchedule
    """

    def __init__(
        self,
        params: NDArray[np.float64],
        allocations: NDArray[np.float64],
        trajectory: Trajectory,
        schedule: FaultSchedule,
    ):
        self.params = params
        self.allocations = np.ascontiguousarray(allocations, dtype=float)
        self.trajectory = trajectory
        self.schedule = schedule
        # Trajectory.__call__ is documented to be heave-only; use heave() directly when a
        # subclass has not replaced __call__ (it saves an 18-vector per call).
        self._heave_only = type(trajectory).__call__ is Trajectory.__call__

    def reference(self, t: float) -> NDArray[np.float64]:
        """[eta_d, eta_d_dot, eta_d_ddot] (18,) at time t."""
        if self._heave_only:
            ref = np.zeros(18)
            ref[2], ref[8], ref[14] = self.trajectory.heave(t)
            return ref
        return np.asarray(self.trajectory(t), dtype=float)

    def signals(self, t: float) -> tuple[NDArray[np.float64], int]:
        """(health (3,), delta) of the fault schedule and ideal detector at time t."""
        health = np.asarray(self.schedule.health(t), dtype=float)
        return health, detect(health)

    @staticmethod
    def _check(t: float, x) -> None:
        if abs(math.cos(x[16])) < PITCH_SINGULARITY_TOL:
            raise SingularityError(
                f"block 'plant' at t = {t:.9g} s: zyx Euler kinematics are singular at "
                f"theta = {math.degrees(x[16]):.6g} deg"
            )

    def rhs(self, t: float, x, Delta) -> NDArray[np.float64]:
        """dx/dt at time t for state x (24,) and disturbance Delta (6,)."""
        x = np.asarray(x, dtype=float)
        self._check(t, x)
        health, delta = self.signals(t)
        return _loop_rhs(
            x,
            self.reference(t),
            health,
            delta,
            np.asarray(Delta, dtype=float),
            self.params,
            self.allocations,
        )

    def segment_rhs(self, a: float, b: float, disturbance):
        """A ``f(t, x)`` for ``solve_ivp`` valid on the open interval (a, b).

        The fault schedule is constant between event times, so health and delta
        are read once, at the midpoint. At t = b the solver still belongs to
        this segment: the reference is read just before b (its left limit), not
        at the event itself, where it already holds the next segment's value.
        """
        health, delta = self.signals(0.5 * (a + b))
        P, Bm, check = self.params, self.allocations, self._check
        b_minus = float(np.nextafter(b, -np.inf))
        cos, tol = math.cos, PITCH_SINGULARITY_TOL
        if self._heave_only:
            heave = self.trajectory.heave

            def f(t, x):
                if abs(cos(x[16])) < tol:
                    check(t, x)
                ref = np.zeros(18)
                ref[2], ref[8], ref[14] = heave(t if t < b else b_minus)
                return _loop_rhs(x, ref, health, delta, disturbance(t), P, Bm)
        else:
            traj = self.trajectory

            def f(t, x):
                if abs(cos(x[16])) < tol:
                    check(t, x)
                return _loop_rhs(
                    x,
                    np.asarray(traj(t if t < b else b_minus), dtype=float),
                    health,
                    delta,
                    disturbance(t),
                    P,
                    Bm,
                )

        return f

    def output(self, t: float, x, Delta) -> NDArray[np.float64]:
        """The outputs (DIAGRAM_OUTPUTS order) at one time."""
        return self.outputs(
            np.array([t], dtype=float),
            np.asarray(x, dtype=float)[:, None],
            np.asarray(Delta, dtype=float)[:, None],
        )[:, 0]

    def outputs(self, t, X, U, signal_times=None, health=None, deltas=None) -> NDArray[np.float64]:
        """The outputs at many samples, in one compiled loop.

        Parameters
        ----------
        t : (n,) array
            Sample times [s].
        X : (24, n) array
            States.
        U : (6, n) array
            Disturbances.
        signal_times : (n,) array, optional
            Times at which to read the reference and fault schedule, if not ``t``
            (:func:`auvblocks.simulate` nudges a segment's first sample past its
            event so that it sees the post-event signals).
        health, deltas : (3, n) and (n,) arrays, optional
            The fault schedule's health and the detected delta at each sample, if
            already known (``simulate`` reads them once per segment).
        """
        t = np.asarray(t, dtype=float)
        ts = t if signal_times is None else np.asarray(signal_times, dtype=float)
        n = t.size
        REF = np.empty((18, n))
        for k, tk in enumerate(ts):
            REF[:, k] = self.reference(float(tk))
        if health is None or deltas is None:
            health = np.empty((3, n))
            deltas = np.empty(n, dtype=np.int64)
            for k, tk in enumerate(ts):
                health[:, k], deltas[k] = self.signals(float(tk))
        X = np.ascontiguousarray(X, dtype=float)
        bad = np.flatnonzero(np.abs(np.cos(X[16])) < PITCH_SINGULARITY_TOL)
        if bad.size:
            self._check(float(t[bad[0]]), X[:, bad[0]])
        return _loop_outputs(
            X,
            REF,
            np.ascontiguousarray(health, dtype=float),
            np.ascontiguousarray(deltas, dtype=np.int64),
            np.ascontiguousarray(U, dtype=float),
            self.params,
            self.allocations,
        )


_ALLOCATION_MATRICES = {
    "nominal": lambda k, L_f, L_a: allocation_matrix(0, L_f, L_a),
    "fault_tolerant": allocation_matrix,
    "pseudo_inverse": pseudo_inverse_matrix,
}


def fused_closed_loop(
    *,
    controller: str = "baseline",
    allocation: str | None = None,
    actuator_model: str = "filter_then_saturate",
    vehicle: Vehicle | None = None,
    gains: Gains | None = None,
    reference: Trajectory | None = None,
    faults: FaultSchedule | None = None,
    coriolis: str = "zero",
    restoring: str = "zero",
    main_thruster=None,
    surface_authority: str = "constant",
    remove_failed: bool = False,
    name: str = "auv",
) -> ct.NonlinearIOSystem:
    """The closed loop of Figure 5 as one compiled ``ct.nlsys``.

    Parameters
    ----------
    controller, allocation, actuator_model, vehicle, gains, reference, faults, \
coriolis, restoring, name
        As for :func:`auvblocks.closed_loop`.
    main_thruster, surface_authority, remove_failed
        The flight options of :func:`auvblocks.closed_loop`; only their defaults
        (no main thruster, constant surface authority, failed actuator kept) are
        fused. Anything else raises :class:`ParameterError`: build that loop with
        :func:`auvblocks.closed_loop` (``Scenario(path="diagram")``).

    Returns
    -------
    ct.NonlinearIOSystem
        Inputs ``Delta_X .. Delta_N`` [N, N m]; outputs
        :data:`auvblocks.diagram.DIAGRAM_OUTPUTS`; states :data:`FUSED_STATES`
        (the interconnect's names and order). Attribute ``fused``: the
        :class:`FusedLoop` behind it.

    Notes
    -----
    Same equations as the diagram (Eqs. 1-2, 3-4 or 30, 13, 14/18, 36-39),
    evaluated in one call instead of python-control's fixed-point pass over ten
    blocks: 50-100 times cheaper per right-hand-side evaluation (measured in
    ``analysis/bench/run.py``).
    """
    for arg, value, default in (
        ("main_thruster", main_thruster, None),
        ("surface_authority", surface_authority, "constant"),
        ("remove_failed", remove_failed, False),
    ):
        if value != default:
            raise ParameterError(
                f"fused_closed_loop supports only {arg}={default!r}, got {value!r}; use "
                f"auvblocks.closed_loop (the block diagram) for this option"
            )
    allocation, vehicle, gains, reference, faults = resolve_options(
        controller, allocation, actuator_model, vehicle, gains, reference, faults
    )
    choice(coriolis, "coriolis", CORIOLIS_OPTIONS)
    choice(restoring, "restoring", RESTORING_OPTIONS)
    for value, arg, kind in (
        (vehicle, "vehicle", Vehicle),
        (gains, "gains", Gains),
        (reference, "reference", Trajectory),
        (faults, "faults", FaultSchedule),
    ):
        if not isinstance(value, kind):
            raise TypeError(f"{arg} must be a {kind.__name__}, got {type(value).__name__}")
    P = pack_parameters(
        controller=controller,
        actuator_model=actuator_model,
        vehicle=vehicle,
        gains=gains,
        coriolis=coriolis,
        restoring=restoring,
    )
    matrix_of = _ALLOCATION_MATRICES[allocation]
    Bm = np.stack([matrix_of(k, vehicle.L_f, vehicle.L_a) for k in sorted(FAULT_STATES)])
    loop = FusedLoop(P, Bm, reference, faults)

    def updfcn(t, x, u, params):
        return loop.rhs(t, x, u)

    def outfcn(t, x, u, params):
        return loop.output(t, x, u)

    sys = ct.nlsys(
        updfcn,
        outfcn,
        inputs=list(DELTA),
        outputs=list(DIAGRAM_OUTPUTS),
        states=list(FUSED_STATES),
        name=name,
    )
    sys.fused = loop
    return sys
