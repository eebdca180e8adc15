"""Scenarios and event-exact simulation of the closed loop.

python-control has no event handling, so :func:`simulate` integrates the
closed loop piecewise between event times (the reference's corners, fault
onsets), restarting the solver at each one, and joins the pieces into one
``TimeResponseData``. At an event time the response holds two samples: the
value just before and just after.

Two equivalent systems can be integrated (``Scenario.path``): ``"fused"`` (the
default), one compiled system from :func:`auvblocks.fused.fused_closed_loop`,
or ``"diagram"``, the ten-block ``ct.interconnect`` of
:func:`auvblocks.closed_loop`. They have the same states, inputs and outputs
and give the same trajectories; the fused one is 15-40 times faster end to end
(``analysis/bench/run.py``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import control as ct
import numpy as np
import scipy.integrate

from .._checks import choice, real
from ..blocks.actuators import ACTUATOR_MODELS
from ..blocks.controllers import CONTROLLERS
from ..blocks.faults import FAULTS, FaultSchedule
from ..blocks.plant import CORIOLIS_OPTIONS, RESTORING_OPTIONS
from ..blocks.reference import Trajectory, ramp_reference
from ..exceptions import AuvblocksError, ParameterError, SimulationError
from ..model.params import Gains, Vehicle, paper_gains, paper_vehicle
from ..sim.compiled import FusedLoop, fused_closed_loop
from ..sim.diagram import ALLOCATIONS, closed_loop

__all__ = [
    "Scenario",
    "SolverOptions",
    "simulate",
    "paper_scenarios",
    "SOLVERS",
    "PATHS",
    "event_times",
    "default_solver",
]

SOLVERS = ("Radau", "BDF", "LSODA", "RK45", "DOP853", "RK23")

#: How a scenario's closed loop is built: one compiled system, or the block diagram.
PATHS = ("fused", "diagram")


@dataclass(frozen=True)
class SolverOptions:
    """Integrator settings for ``scipy.integrate.solve_ivp``.

    The field defaults are the baseline's settings; a :class:`Scenario` built
    without ``solver`` takes :func:`default_solver` of its controller, chosen by
    the accuracy/cost study in ``analysis/solver_study.py`` (results in
    ``analysis/solver_study.md``).
    """

    method: str = "LSODA"
    rtol: float = 1e-6
    atol: float = 1e-8
    max_step: float = np.inf

    def __post_init__(self):
        choice(self.method, "solver.method", SOLVERS)
        real(self.rtol, "solver.rtol", lo=0.0, lo_open=True, hi=0.1)
        real(self.atol, "solver.atol", lo=0.0, lo_open=True)
        real(self.max_step, "solver.max_step", lo=0.0, lo_open=True) if np.isfinite(
            self.max_step
        ) else None


def default_solver(controller: str) -> SolverOptions:
    """The integrator settings :class:`Scenario` uses unless told otherwise.

    Chosen by measurement (``analysis/solver_study.md``): accuracy against a
    tight-tolerance reference and cost, per controller.

    - baseline: LSODA, rtol 1e-6, atol 1e-8. Every paper metric equals the
      rtol 1e-10 reference's to the printed digit; max |z error| < 2e-5 m,
      max |theta error| < 3e-5 deg; the cheapest method at that accuracy.
    - proposed: LSODA, rtol 1e-8, atol 1e-10. The saturation-aware law switches
      at the actuator limits (F_dot jumps between xi_dot and 0 with the barrier
      weight near 1): Radau and BDF fail there below rtol 1e-4 and RK45 below
      1e-6, and at rtol 1e-6 LSODA's pitch metrics are still off by up to 6 deg.
      At 1e-8 they agree with a 1e-9 run to about 1e-3 deg.
    """
    choice(controller, "controller", CONTROLLERS)
    if controller == "proposed":
        return SolverOptions(method="LSODA", rtol=1e-8, atol=1e-10)
    return SolverOptions(method="LSODA", rtol=1e-6, atol=1e-8)


@dataclass(frozen=True)
class Scenario:
    """One simulation: controller, fault, reference, horizon and solver.

    Attributes
    ----------
    controller : {"baseline", "proposed"}
    fault : {None, "aft", "surface"}
    fault_time : float
        Onset of the fault [s]; 0 <= fault_time < duration when a fault is set.
    duration : float
        Horizon [s] (300 s: the horizon that reproduces the paper's RMS).
    actuator_model : {"filter_then_saturate", "saturate_then_filter"}
    allocation : {None, "nominal", "fault_tolerant", "pseudo_inverse"}
        None: the paper's pairing (nominal for baseline, switched for proposed).
    reference : Trajectory, optional
        Default: the paper's ramp to 50 m in 5 s with 0.01 s corner pulses.
    vehicle, gains : optional
        Default: Table 2.
    coriolis, restoring : str
        Plant/controller model options (default: zero, as in the paper).
    solver : SolverOptions, optional
        Default: :func:`default_solver` for the controller (chosen by the solver
        study, ``analysis/solver_study.md``).
    dt : float
        Output sampling interval [s].
    name : str
        A label (the paper's scenarios are ``baseline_aft`` etc.).
    path : {"fused", "diagram"}
        Integrate the compiled single system (default) or the block diagram;
        the two are equivalent (same states, outputs and trajectories).
    """

    controller: str = "baseline"
    fault: str | None = None
    fault_time: float = 0.0
    duration: float = 300.0
    actuator_model: str = "filter_then_saturate"
    allocation: str | None = None
    reference: Trajectory | None = None
    vehicle: Vehicle | None = None
    gains: Gains | None = None
    coriolis: str = "zero"
    restoring: str = "zero"
    solver: SolverOptions | None = None
    dt: float = 0.05
    name: str = ""
    path: str = "fused"

    def __post_init__(self):
        choice(self.controller, "controller", CONTROLLERS)
        choice(self.fault, "fault", tuple(FAULTS))
        choice(self.actuator_model, "actuator_model", ACTUATOR_MODELS)
        if self.allocation is not None:
            choice(self.allocation, "allocation", ALLOCATIONS)
        choice(self.coriolis, "coriolis", CORIOLIS_OPTIONS)
        choice(self.restoring, "restoring", RESTORING_OPTIONS)
        duration = real(self.duration, "duration", lo=0.0, lo_open=True)
        ft = real(self.fault_time, "fault_time", lo=0.0)
        if self.fault is not None and ft >= duration:
            raise ParameterError(
                f"fault_time must be before the end of the horizon (duration = {duration} s), "
                f"got {ft} s"
            )
        dt = real(self.dt, "dt", lo=0.0, lo_open=True, hi=duration)
        for field_name, value in (("duration", duration), ("fault_time", ft), ("dt", dt)):
            object.__setattr__(self, field_name, value)
        if self.reference is not None and not isinstance(self.reference, Trajectory):
            raise ParameterError(f"reference must be a Trajectory, got {self.reference!r}")
        if self.vehicle is not None and not isinstance(self.vehicle, Vehicle):
            raise ParameterError(f"vehicle must be a Vehicle, got {self.vehicle!r}")
        if self.gains is not None and not isinstance(self.gains, Gains):
            raise ParameterError(f"gains must be a Gains, got {self.gains!r}")
        choice(self.path, "path", PATHS)
        if self.solver is None:
            object.__setattr__(self, "solver", default_solver(self.controller))
        if not isinstance(self.solver, SolverOptions):
            raise ParameterError(f"solver must be a SolverOptions, got {self.solver!r}")
        if not self.name:
            object.__setattr__(self, "name", f"{self.controller}_{self.fault or 'none'}")

    @property
    def faults(self) -> FaultSchedule:
        return FaultSchedule(self.fault, self.fault_time if self.fault else 0.0)

    @property
    def trajectory(self) -> Trajectory:
        return ramp_reference() if self.reference is None else self.reference

    def system(self, path: str | None = None) -> ct.NonlinearIOSystem:
        """The closed loop of this scenario (Figure 5).

        Parameters
        ----------
        path : {"fused", "diagram"}, optional
            Default: ``self.path``. ``"fused"`` gives one compiled ``ct.nlsys``
            (:func:`auvblocks.fused.fused_closed_loop`), ``"diagram"`` the
            ``ct.interconnect`` of the ten blocks; both take the same options.
        """
        path = self.path if path is None else choice(path, "path", PATHS)
        build = fused_closed_loop if path == "fused" else closed_loop
        return build(
            controller=self.controller,
            allocation=self.allocation,
            actuator_model=self.actuator_model,
            vehicle=self.vehicle or paper_vehicle(),
            gains=self.gains or paper_gains(),
            reference=self.trajectory,
            faults=self.faults,
            coriolis=self.coriolis,
            restoring=self.restoring,
            name=self.name,
        )


def paper_scenarios(actuator_model: str = "filter_then_saturate", **kwargs) -> dict[str, Scenario]:
    """The five scenarios of Section 5, keyed as in ``metrics.json``."""
    specs = {
        "baseline_none": ("baseline", None, 0.0),
        "baseline_aft": ("baseline", "aft", 50.0),
        "baseline_surface": ("baseline", "surface", 25.0),
        "proposed_aft": ("proposed", "aft", 50.0),
        "proposed_surface": ("proposed", "surface", 25.0),
    }
    return {
        name: Scenario(
            controller=c, fault=f, fault_time=t, actuator_model=actuator_model, name=name, **kwargs
        )
        for name, (c, f, t) in specs.items()
    }


def event_times(scenario: Scenario) -> np.ndarray:
    """Segment boundaries: 0, the reference's corners, the fault onset, the horizon."""
    T = scenario.duration
    ev = {0.0, T, *scenario.trajectory.events, *scenario.faults.events}
    return np.array(sorted(t for t in ev if 0.0 <= t <= T))


def _segment_grid(a: float, b: float, dt: float) -> np.ndarray:
    k0 = int(np.floor(a / dt + 1e-9)) + 1
    k1 = int(np.ceil(b / dt - 1e-9)) - 1
    inner = dt * np.arange(k0, k1 + 1) if k1 >= k0 else np.empty(0)
    return np.concatenate([[a], inner, [b]])


def simulate(
    scenario: Scenario, *, system: ct.NonlinearIOSystem | None = None, disturbance=None
) -> ct.TimeResponseData:
    """Simulate a scenario, exactly at its event times.

    Parameters
    ----------
    scenario : Scenario
    system : ct.NonlinearIOSystem, optional
        The closed loop to integrate; default ``scenario.system()`` (fused or
        diagram, by ``scenario.path``). Any system with the inputs and outputs
        of :func:`auvblocks.closed_loop` works; a system made by
        :func:`auvblocks.fused.fused_closed_loop` is integrated through its
        compiled kernel directly.
    disturbance : callable, optional
        ``disturbance(t) -> (6,)`` inertial disturbance Delta [N, N m]; default 0.

    Returns
    -------
    ct.TimeResponseData
        Time [s], outputs and states by name (angles in rad). Extra attributes:
        ``scenario``, ``nfev`` (right-hand-side evaluations, Jacobian ones
        included), ``wall_time`` [s], ``segments`` (event times).
    """
    if not isinstance(scenario, Scenario):
        raise ParameterError(f"scenario must be a Scenario, got {type(scenario).__name__}")
    sys = scenario.system() if system is None else system
    opts = scenario.solver
    if disturbance is None:
        zero = np.zeros(sys.ninputs)

        def disturbance(t):
            return zero

    fused = getattr(sys, "fused", None)
    fused = fused if isinstance(fused, FusedLoop) else None
    events = event_times(scenario)
    x = np.zeros(sys.nstates)
    ts, xs, nfev = [], [], 0
    start = time.perf_counter()

    for a, b in zip(events[:-1], events[1:], strict=False):
        # The solver evaluates the right-hand side at t = b, which still belongs to this
        # segment: the system is asked for its left limit there (time just before b).
        if fused is not None:
            rhs = fused.segment_rhs(a, b, disturbance)
        else:
            b_minus = float(np.nextafter(b, -np.inf))

            def rhs(t, xx, b=b, b_minus=b_minus):
                return sys.dynamics(t if t < b else b_minus, xx, disturbance(t))

        grid = _segment_grid(a, b, scenario.dt)
        try:
            sol = scipy.integrate.solve_ivp(
                rhs,
                (a, b),
                x,
                method=opts.method,
                t_eval=grid,
                rtol=opts.rtol,
                atol=opts.atol,
                max_step=opts.max_step,
            )
        except AuvblocksError as exc:
            raise SimulationError(
                f"scenario {scenario.name!r}: a block failed in segment [{a}, {b}] s "
                f"with {opts.method}: {exc}"
            ) from exc
        if sol.status != 0:
            raise SimulationError(
                f"scenario {scenario.name!r}: {opts.method} failed in segment [{a}, {b}] s "
                f"near t = {sol.t[-1] if sol.t.size else a:.9g} s: {sol.message}"
            )
        nfev += sol.nfev
        st = np.asarray(sol.t, dtype=float)
        ts.append(st)
        xs.append(np.asarray(sol.y, dtype=float).reshape(sys.nstates, st.size))
        x = xs[-1][:, -1].copy()
    t = np.concatenate(ts)
    X = np.concatenate(xs, axis=1)
    U = np.stack([np.asarray(disturbance(tk), dtype=float) for tk in t], axis=1)
    # At an event the response holds two samples: the one that ends a segment must see
    # that segment's signals (the left limit) and the one that starts the next its
    # post-event signals: outputs are evaluated with the time nudged into the segment
    # that the sample belongs to.
    first = np.cumsum([len(seg) for seg in ts])[:-1]
    t_signals = t.copy()
    t_signals[first] = np.nextafter(t[first], np.inf)
    t_signals[first - 1] = np.nextafter(t[first - 1], -np.inf)
    if fused is not None:
        # the fault signals are constant on each segment: read them once per segment
        health = np.empty((3, t.size))
        deltas = np.empty(t.size, dtype=np.int64)
        for (a, b), lo, hi in zip(
            zip(events[:-1], events[1:], strict=False),
            np.r_[0, first],
            np.r_[first, t.size],
            strict=False,
        ):
            h, d = fused.signals(0.5 * (a + b))
            health[:, lo:hi] = h[:, None]
            deltas[lo:hi] = d
        Y = fused.outputs(t, X, U, signal_times=t_signals, health=health, deltas=deltas)
    else:
        Y = np.stack([sys.output(tk, X[:, k], U[:, k]) for k, tk in enumerate(t_signals)], axis=1)
    wall = time.perf_counter() - start
    resp = ct.TimeResponseData(
        t,
        Y,
        X,
        U,
        output_labels=sys.output_labels,
        state_labels=sys.state_labels,
        input_labels=sys.input_labels,
        title=f"auvblocks scenario {scenario.name}",
        sysname=sys.name,
        plot_inputs=False,
    )
    resp.scenario = scenario
    resp.nfev = nfev
    resp.wall_time = wall
    resp.segments = events
    return resp
