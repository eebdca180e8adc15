"""Scenarios and event-exact simulation of the closed loop.

python-control has no event handling, so :func:`simulate` integrates the
closed loop piecewise between event times (the reference's corners, fault
onsets), restarting the solver at each one, and joins the pieces into one
``TimeResponseData``. At an event time the response holds two samples: the
value just before and just after.

The default integrator is the compiled Radau IIA(5) of :mod:`auvblocks.sim.integrate`,
which also locates the actuator-limit switches; scipy's ``solve_ivp`` methods are the
reference path (``SolverOptions(method=...)``).

Two executions of one loop description can be integrated (``Scenario.path``):
``"compiled"`` (the default), the diagram compiled by
:func:`auvblocks.sim.compiled.compile_loop`, or ``"diagram"``, the
``ct.interconnect`` of the blocks (:func:`auvblocks.closed_loop`). They have the
same states, inputs and outputs and give the same trajectories; the compiled one
is 15-40 times faster end to end (``analysis/bench/run.py``).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import control as ct
import numpy as np
import scipy.integrate
from numpy.typing import NDArray

from .._checks import choice, real
from ..blocks.controllers import CONTROLLERS
from ..exceptions import AuvblocksError, ParameterError, SimulationError, SingularityError
from ..model.gnc import PITCH_SINGULARITY_TOL
from .compiled import CompiledLoop, compile_loop
from .diagram import closed_loop
from .integrate import integrate_loop
from .options import LoopOptions

__all__ = [
    "Scenario",
    "ScenarioResponse",
    "SolverOptions",
    "simulate",
    "paper_scenarios",
    "SOLVERS",
    "PATHS",
    "event_times",
    "segment_grid",
    "default_solver",
    "SCIPY_SOLVERS",
    "SCIPY_FALLBACK",
]

#: ``"radau5"``: the compiled Radau IIA(5) with actuator-limit modes
#: (:mod:`auvblocks.sim.integrate`); the others are ``scipy.integrate.solve_ivp``'s.
SOLVERS = ("radau5", "Radau", "BDF", "LSODA", "RK45", "DOP853", "RK23")
SCIPY_SOLVERS = SOLVERS[1:]

#: How a scenario's closed loop is built: compiled from the diagram, or the diagram itself.
PATHS = ("compiled", "diagram")


@dataclass(frozen=True)
class SolverOptions:
    """Integrator settings.

    ``method="radau5"`` integrates the compiled loop in compiled code
    (:func:`auvblocks.sim.integrate.integrate_loop`: Radau IIA(5), the actuator-limit
    switches located as events); any other method is ``scipy.integrate.solve_ivp``'s
    (the reference path). A :class:`Scenario` built without ``solver`` takes
    :func:`default_solver` of its controller, chosen by the accuracy/cost study in
    ``analysis/solver_study.py`` (results in ``analysis/solver_study.md``).

    radau5 needs a compiled loop without Python-evaluated sources and no
    disturbance; :func:`simulate` runs any other case (the diagram path, a user's
    ``Trajectory`` subclass, a disturbance) with :data:`SCIPY_FALLBACK` instead.

    Attributes
    ----------
    method : str
        One of :data:`SOLVERS`.
    rtol, atol : float
        Relative and absolute tolerances.
    max_step : float
        Largest step [s].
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


#: What a radau5 run falls back to where the compiled integrator cannot run (the
#: diagram path, Python-evaluated sources, a disturbance), per controller: the
#: previous defaults (scipy LSODA, rtol 1e-6 baseline / 1e-8 proposed).
SCIPY_FALLBACK = {
    "baseline": SolverOptions(method="LSODA", rtol=1e-6, atol=1e-8),
    "proposed": SolverOptions(method="LSODA", rtol=1e-8, atol=1e-10),
}


def default_solver(controller: str) -> SolverOptions:
    """The integrator settings :class:`Scenario` uses unless told otherwise.

    Chosen by measurement (``analysis/solver_study.md``, "Compiled Radau IIA(5) with
    actuator-limit modes"): radau5, rtol 1e-6, atol 1e-8, for both controllers.

    - The actuator-limit switches are located as events, so the right-hand side is
      smooth between them and the saturation-aware runs converge: the default and
      10x and 100x tighter tolerances agree within 2e-3 deg on every pitch metric and
      4e-5 m (or s) on every depth metric of proposed_aft and proposed_surface.
    - The five paper scenarios give the previous defaults' metrics (scipy LSODA, rtol
      1e-6 baseline / 1e-8 proposed) to the printed digits, with fewer evaluations,
      faster.
    - scipy's methods stay selectable (the reference path); :data:`SCIPY_FALLBACK`
      holds the previous defaults, used where radau5 cannot run.

    Parameters
    ----------
    controller : {"baseline", "proposed"}
        The controller.

    Returns
    -------
    SolverOptions
    """
    choice(controller, "controller", CONTROLLERS)
    return SolverOptions(method="radau5", rtol=1e-6, atol=1e-8)


@dataclass(frozen=True, kw_only=True)
class Scenario(LoopOptions):
    """One simulation: a loop description (:class:`LoopOptions`) plus horizon and solver.

    Every field of :class:`LoopOptions` (controller, allocation, actuator_model,
    fault, fault_time, reference, vehicle, gains, coriolis, restoring, speed,
    surge_loop, surface_authority, remove_failed) is a field of a scenario, with
    the same defaults; a scenario adds:

    Attributes
    ----------
    duration : float
        Horizon [s] (300 s: the horizon that reproduces the paper's RMS); a fault
        must start before it.
    solver : SolverOptions, optional
        Default: :func:`default_solver` for the controller (chosen by the solver
        study, ``analysis/solver_study.md``).
    dt : float
        Output sampling interval [s].
    name : str
        A label (the paper's scenarios are ``baseline_aft`` etc.).
    path : {"compiled", "diagram"}
        Integrate the compiled loop (default) or the block diagram; the two are
        the same loop (same states, outputs and trajectories).

    Notes
    -----
    With ``speed > 0`` the run starts in level flight: surge velocity ``speed``,
    the main thruster's integrator at zero (its feed-forward holds the speed),
    everything else at rest. In the paper's model (no Coriolis, no restoring
    forces) that is an equilibrium; with ``coriolis="m2c"`` or
    ``restoring="gvect"`` it is only the starting point.
    """

    duration: float = 300.0
    solver: SolverOptions | None = None
    dt: float = 0.05
    name: str = ""
    path: str = "compiled"

    def __post_init__(self):
        super().__post_init__()
        duration = real(self.duration, "duration", lo=0.0, lo_open=True)
        if self.fault is not None and self.fault_time >= duration:
            raise ParameterError(
                f"fault_time must be before the end of the horizon (duration = {duration} s), "
                f"got {self.fault_time} s"
            )
        dt = real(self.dt, "dt", lo=0.0, lo_open=True, hi=duration)
        object.__setattr__(self, "duration", duration)
        object.__setattr__(self, "dt", dt)
        choice(self.path, "path", PATHS)
        if self.solver is None:
            object.__setattr__(self, "solver", default_solver(self.controller))
        if not isinstance(self.solver, SolverOptions):
            raise ParameterError(f"solver must be a SolverOptions, got {self.solver!r}")
        if not isinstance(self.name, str):
            raise ParameterError(f"name must be a str, got {self.name!r}")
        if not self.name:
            object.__setattr__(self, "name", f"{self.controller}_{self.fault or 'none'}")

    def system(self, path: str | None = None) -> ct.NonlinearIOSystem:
        """The closed loop of this scenario (Figure 5).

        Parameters
        ----------
        path : {"compiled", "diagram"}, optional
            Default: ``self.path``. ``"compiled"`` gives one compiled ``ct.nlsys``
            (:func:`auvblocks.sim.compiled.compile_loop` of the diagram),
            ``"diagram"`` the ``ct.interconnect`` of the blocks.

        Returns
        -------
        ct.NonlinearIOSystem
        """
        path = self.path if path is None else choice(path, "path", PATHS)
        diagram = closed_loop(self, name=self.name)
        return compile_loop(diagram) if path == "compiled" else diagram

    def initial_state(self, system: ct.NonlinearIOSystem) -> NDArray[np.float64]:
        """The state the run starts from: at rest, or in level flight at ``speed``.

        Parameters
        ----------
        system : ct.NonlinearIOSystem
            The closed loop (its state names locate the surge velocity).

        Returns
        -------
        (nstates,) array
        """
        x0 = np.zeros(system.nstates)
        if self.speed:
            x0[list(system.state_labels).index("plant_u")] = self.speed
        return x0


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


def segment_grid(a: float, b: float, dt: float) -> np.ndarray:
    """Output times of the segment [a, b]: both ends and the multiples of dt inside.

    Parameters
    ----------
    a, b : float
        Segment ends [s].
    dt : float
        Sampling interval [s].

    Returns
    -------
    (n,) array
    """
    k0 = int(np.floor(a / dt + 1e-9)) + 1
    k1 = int(np.ceil(b / dt - 1e-9)) - 1
    inner = dt * np.arange(k0, k1 + 1) if k1 >= k0 else np.empty(0)
    return np.concatenate([[a], inner, [b]])


class ScenarioResponse(ct.TimeResponseData):
    """The response of :func:`simulate`: a ``ct.TimeResponseData`` and how it was made.

    Signals, states and inputs by name as in any python-control response
    (``resp.outputs[resp.output_labels.index("z")]``, ``resp.to_pandas()``). At
    each event time (a reference corner, a fault onset) the response holds two
    samples at the same time: the value just before and just after.

    Attributes
    ----------
    scenario : Scenario
        What was simulated.
    nfev : int
        Right-hand-side evaluations (Jacobian ones included).
    wall_time : float
        Wall-clock time of the integration and output evaluation [s].
    segments : (k,) array
        The event times that bound the integrated segments [s].
    """

    scenario: Scenario
    nfev: int
    wall_time: float
    segments: NDArray[np.float64]


def _segment_rhs(sys, compiled, b, disturbance, theta_index):
    """f(t, x) on a segment ending at b: sources read at their left limit at t = b."""
    cos, tol = math.cos, PITCH_SINGULARITY_TOL
    if compiled is not None:
        g = compiled.rhs_function(b, disturbance)
    else:
        b_minus = float(np.nextafter(b, -np.inf))

        def g(t, x):
            return sys.dynamics(t if t < b else b_minus, x, disturbance(t))

    if theta_index is None:
        return g

    def f(t, x):
        if abs(cos(x[theta_index])) < tol:
            raise SingularityError(
                f"block 'plant' at t = {t:.9g} s: zyx Euler kinematics are singular at "
                f"theta = {math.degrees(x[theta_index]):.6g} deg"
            )
        return g(t, x)

    return f


def _integrate_radau5(scenario, sys, compiled, events):
    """The compiled Radau IIA(5) run; returns (t, X, segment sizes, nfev)."""
    opts = scenario.solver
    grids = [segment_grid(a, b, scenario.dt) for a, b in zip(events[:-1], events[1:], strict=True)]
    run = integrate_loop(
        compiled,
        scenario.initial_state(sys),
        events,
        grids,
        rtol=opts.rtol,
        atol=opts.atol,
        max_step=opts.max_step,
    )
    if run.status != 0:
        a, b = events[run.segment], events[run.segment + 1]
        why = run.message
        i = compiled.theta_index
        last = run.X[:, np.isfinite(run.X[0])]
        if i is not None and last.size and abs(math.cos(last[i, -1])) < 1e-3:
            why += (
                f"; block 'plant': the zyx Euler kinematics are near singular "
                f"(theta = {math.degrees(last[i, -1]):.6g} deg)"
            )
        raise SimulationError(
            f"scenario {scenario.name!r}: radau5 failed in segment [{a}, {b}] s "
            f"near t = {run.t_end:.9g} s: {why}"
        )
    t = np.concatenate(grids)
    return t, run.X, [len(g) for g in grids], run.counters["nfev"]


def _integrate(scenario, sys, compiled, disturbance, events):
    """Integrate segment by segment; returns (t, X, segment sizes, nfev)."""
    opts = scenario.solver
    labels = list(sys.state_labels)
    theta_index = labels.index("plant_theta") if "plant_theta" in labels else None
    x = scenario.initial_state(sys)
    ts, xs, nfev = [], [], 0
    for a, b in zip(events[:-1], events[1:], strict=True):
        rhs = _segment_rhs(sys, compiled, b, disturbance, theta_index)
        grid = segment_grid(a, b, scenario.dt)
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
    return np.concatenate(ts), np.concatenate(xs, axis=1), [len(s) for s in ts], nfev


def simulate(
    scenario: Scenario,
    *,
    system: ct.NonlinearIOSystem | None = None,
    disturbance=None,
) -> ScenarioResponse:
    """Simulate a scenario, exactly at its event times.

    Parameters
    ----------
    scenario : Scenario
        What to simulate.
    system : ct.NonlinearIOSystem, optional
        The closed loop to integrate; default ``scenario.system()`` (compiled or
        diagram, by ``scenario.path``). A system made by
        :func:`auvblocks.sim.compiled.compile_loop` is integrated through its
        compiled evaluator directly.
    disturbance : callable, optional
        ``disturbance(t) -> (6,)`` inertial disturbance Delta [N, N m]; default 0.

    Returns
    -------
    ScenarioResponse
        Time [s], outputs and states by name (angles in rad), and how the run went.

    Notes
    -----
    ``scenario.solver.method == "radau5"`` (the default) integrates the compiled loop
    in compiled code (:func:`auvblocks.sim.integrate.integrate_loop`); a diagram, a
    loop with Python-evaluated sources or a ``disturbance`` is integrated instead by
    scipy with :data:`SCIPY_FALLBACK` of the controller. Other methods are scipy's.
    """
    if not isinstance(scenario, Scenario):
        raise ParameterError(f"scenario must be a Scenario, got {type(scenario).__name__}")
    sys = scenario.system() if system is None else system
    own_disturbance = disturbance is not None
    if disturbance is None:
        zero = np.zeros(sys.ninputs)

        def disturbance(t):
            return zero

    compiled = getattr(sys, "compiled", None)
    compiled = compiled if isinstance(compiled, CompiledLoop) else None
    events = event_times(scenario)
    start = time.perf_counter()
    if scenario.solver.method == "radau5":
        if compiled is not None and not compiled.has_python_sources and not own_disturbance:
            t, X, sizes, nfev = _integrate_radau5(scenario, sys, compiled, events)
        else:  # the compiled integrator cannot run this system: the scipy fallback
            fallback = dataclasses.replace(scenario, solver=SCIPY_FALLBACK[scenario.controller])
            t, X, sizes, nfev = _integrate(fallback, sys, compiled, disturbance, events)
    else:
        t, X, sizes, nfev = _integrate(scenario, sys, compiled, disturbance, events)
    U = np.stack([np.asarray(disturbance(tk), dtype=float) for tk in t], axis=1)
    # At an event the response holds two samples: the one that ends a segment must see
    # that segment's signals (the left limit) and the one that starts the next its
    # post-event signals: outputs are evaluated with the time nudged into the segment
    # that the sample belongs to.
    first = np.cumsum(sizes)[:-1]
    t_signals = t.copy()
    t_signals[first] = np.nextafter(t[first], np.inf)
    t_signals[first - 1] = np.nextafter(t[first - 1], -np.inf)
    if compiled is not None:
        Y = compiled.outputs(t_signals, X, U)
    else:
        Y = np.stack([sys.output(tk, X[:, k], U[:, k]) for k, tk in enumerate(t_signals)], axis=1)
    wall = time.perf_counter() - start
    resp = ScenarioResponse(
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
