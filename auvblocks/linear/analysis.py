"""Operating points, linearisation, loop transfers and stability margins of the closed loop.

Everything here works on the granular Figure 5 diagram of
:func:`auvblocks.closed_loop`; nothing re-derives the model.

* :func:`analysis_diagram` -- the closed loop set up for analysis: a constant
  depth reference (:class:`~auvblocks.blocks.reference.HoldReference`), a fault
  state that holds from t = 0 with the failed actuator removed and the matching
  allocation (Eq. 18), and, for flight, the main thruster in a surge-speed loop.
* :func:`operating_point` -- hover or level flight found with
  ``ct.find_operating_point``; raises :class:`TrimError` naming the constraint
  that could not be met.
* :func:`linearize` -- ``ct.linearize`` with the signal names kept; :func:`pole_table`.
* :func:`loop_transfer` -- the loop L(s) at a named signal, the diagram cut there
  (:func:`auvblocks.diagram.break_loop`) and every other loop closed.
* :func:`loop_margins` -- gain, phase, delay and disk margins, crossovers and
  peak sensitivity.

Sign convention
---------------
Cutting the diagram at a signal ``y`` leaves the block that makes ``y`` and a
new input ``y_in`` read where ``y`` was read; the intact loop is ``y_in = y``.
With P(s) the transfer from ``y_in`` to ``y`` (other loops closed),
:func:`loop_transfer` returns **L(s) = -P(s)**, so that the intact loop is the
negative unity feedback of L, 1 + L is the return difference and
S = (1 + L)^-1 -- the convention of ``ct.stability_margins``,
``ct.nyquist_response`` and ``ct.disk_margins``.

What linear analysis cannot see
-------------------------------
At an equilibrium the actuator rates are zero and the outputs are far from
their limits, so the saturation-aware term of Eq. 30 and its first derivatives
vanish: the baseline and the proposed controller have *one* linearisation. The
saturation of Eq. 36 is itself a nonlinearity that a linearisation at an
unsaturated point does not see; :func:`saturation_describing_function` gives
the describing-function view of it.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import control as ct
import numpy as np
from numpy.typing import NDArray

from .._checks import choice, real
from ..blocks.allocation import FAULT_STATES, fault_state
from ..blocks.main_thruster import SurgeLoop
from ..blocks.reference import HoldReference
from ..exceptions import ParameterError, SignalError, TrimError
from ..model.params import Gains, Vehicle, paper_gains, paper_vehicle
from ..sim.diagram import LOOP_SIGNALS, break_loop, closed_loop, cut_input_name

__all__ = [
    "KINDS",
    "FAULT_NAMES",
    "LOOPS",
    "MIMO_LOOP",
    "analysis_diagram",
    "OperatingPoint",
    "operating_point",
    "linearize",
    "Pole",
    "pole_table",
    "pole_table_markdown",
    "loop_transfer",
    "loop_transfers",
    "LoopMargins",
    "loop_margins",
    "default_omega",
    "available_loops",
    "saturation_describing_function",
    "frequency_response",
    "diagram_fault_state",
]

KINDS = ("hover", "flight")
#: fault state delta -> the name FaultSchedule uses
FAULT_NAMES = {0: None, 1: "aft", 2: "surface"}
#: the MIMO loop at both controller outputs
MIMO_LOOP = ("tauc_Z", "tauc_M")
#: every loop name :func:`loop_transfer` accepts
LOOPS = LOOP_SIGNALS + ("tauc_Z,tauc_M",)
#: actuator command removed with the actuator in each fault state
_REMOVED_COMMAND = {0: None, 1: "u_a", 2: "u_y"}


def default_omega() -> NDArray[np.float64]:
    """Frequency grid of the margin computations: 1e-4 .. 1e3 rad/s, 3000 points."""
    return np.logspace(-4, 3, 3000)


# --------------------------------------------------------------------------- diagrams


def _check_depth(depth) -> float:
    d = real(depth, "depth")
    if d < 0:
        raise ParameterError(f"depth must be >= 0 m (z is positive down, NED), got {d} m")
    return d


def analysis_diagram(
    *,
    kind: str = "hover",
    speed: float | None = None,
    depth: float = 50.0,
    fault: int = 0,
    controller: str = "baseline",
    allocation: str = "fault_tolerant",
    actuator_model: str = "filter_then_saturate",
    vehicle: Vehicle | None = None,
    gains: Gains | None = None,
    coriolis: str = "zero",
    restoring: str = "zero",
    surface_authority: str = "constant",
    surge_loop: SurgeLoop | None = None,
    name: str | None = None,
) -> ct.InterconnectedSystem:
    """The Figure 5 closed loop set up for trimming and linearisation.

    Parameters
    ----------
    kind : {"hover", "flight"}
        Hover: no surge force (the paper's model). Flight: the main thruster in a
        surge-speed loop holding ``speed``.
    speed : float, optional
        Surge speed [m/s]; must be > 0 for flight and 0 (or None) for hover.
    depth : float
        Depth held by the constant reference [m]; >= 0.
    fault : {0, 1, 2}
        Fault state delta, holding from t = 0: the failed actuator is removed
        from the diagram and ``allocation`` switched to B_bar(delta).
    controller : {"baseline", "proposed"}
    allocation : {"fault_tolerant", "nominal", "pseudo_inverse"}
        Default the switched allocation of Eq. 18 (the matching B_bar(delta)).
        ``"nominal"`` keeps B_bar(0) whatever the fault, as the paper's baseline does.
    actuator_model, vehicle, gains, coriolis, restoring : optional
        As for :func:`auvblocks.closed_loop`. With ``coriolis="m2c"`` level flight
        needs something that holds roll (Table 2 has no roll controller and no
        restoring): e.g. ``restoring="gvect"`` with a vehicle whose centre of gravity
        is below its centre of buoyancy.
    surface_authority : {"constant", "speed_squared"}
        Control-surface moment constant (paper) or growing with u^2.
    surge_loop : SurgeLoop, optional
        Gains of the surge-speed loop (flight); its speed must equal ``speed``.

    Returns
    -------
    ct.InterconnectedSystem
    """
    choice(kind, "kind", KINDS)
    depth = _check_depth(depth)
    delta = fault_state(fault)
    loop = None
    if kind == "flight":
        if speed is None or real(speed, "speed") <= 0:
            raise ParameterError(
                f"flight needs speed > 0 m/s, got speed = {speed!r}; use kind='hover' for speed 0"
            )
        speed = float(speed)
        loop = SurgeLoop(speed=speed) if surge_loop is None else surge_loop
        if abs(loop.speed - speed) > 1e-12:
            raise ParameterError(
                f"surge_loop.speed = {loop.speed} m/s differs from speed = {speed} m/s"
            )
    elif speed is not None and real(speed, "speed") != 0:
        raise ParameterError(f"hover has speed 0, got speed = {speed!r}; use kind='flight'")
    vehicle = paper_vehicle() if vehicle is None else vehicle
    gains = paper_gains() if gains is None else gains
    return closed_loop(
        controller=controller,
        allocation=allocation,
        actuator_model=actuator_model,
        vehicle=vehicle,
        gains=gains,
        reference=HoldReference(depth),
        fault=FAULT_NAMES[delta],
        fault_time=0.0,
        coriolis=coriolis,
        restoring=restoring,
        speed=0.0 if loop is None else loop.speed,
        surge_loop=loop,
        surface_authority=surface_authority,
        remove_failed=True,
        name=name or f"{controller}_{kind}_d{delta}",
    )


def _block_names(diagram) -> list[str]:
    return [blk.name for blk in getattr(diagram, "syslist", ())]


def _output(diagram, x, u, signal: str, t: float = 0.0) -> float:
    labels = list(diagram.output_labels)
    if signal not in labels:
        raise SignalError(f"diagram {diagram.name!r} has no output {signal!r}")
    return float(diagram.output(t, x, u)[labels.index(signal)])


def diagram_fault_state(diagram) -> int:
    """The fault state delta that ``diagram`` is in at t = 0 (its ``delta`` output)."""
    x = np.zeros(diagram.nstates)
    u = np.zeros(diagram.ninputs)
    return fault_state(_output(diagram, x, u, "delta"))


# --------------------------------------------------------------------------- trim


@dataclass(frozen=True, eq=False)
class OperatingPoint:
    """An operating point of a closed-loop diagram.

    Attributes
    ----------
    kind : {"hover", "flight"}
    speed : float
        Surge speed at the point [m/s].
    depth : float
        Depth [m].
    fault : int
        Fault state delta of the diagram.
    states, inputs, outputs : arrays
        State, input (disturbance, zero) and output vectors of the diagram.
    state_labels, input_labels, output_labels : tuples of str
    residual : float
        Largest |x_dot| over the constrained state derivatives.
    fixed : tuple of str
        States held at their guess: constant ones (derivative identically zero,
        e.g. the disturbance estimate with gamma = 0) and ignorable ones (nothing
        else depends on them: x, y, psi). They are dropped by :func:`linearize`
        and :func:`loop_transfer` with ``reduce=True``.
    drift : dict
        d/dt of the ignorable states at the point (x_dot = u0 in flight).
    """

    kind: str
    speed: float
    depth: float
    fault: int
    states: NDArray[np.float64]
    inputs: NDArray[np.float64]
    outputs: NDArray[np.float64]
    state_labels: tuple[str, ...]
    input_labels: tuple[str, ...]
    output_labels: tuple[str, ...]
    residual: float
    fixed: tuple[str, ...] = ()
    drift: dict = field(default_factory=dict)

    def state(self, name: str) -> float:
        """Value of a state by name."""
        return float(self.states[self.state_labels.index(name)])

    def output(self, name: str) -> float:
        """Value of an output signal by name."""
        if name not in self.output_labels:
            raise SignalError(f"operating point has no output {name!r}")
        return float(self.outputs[self.output_labels.index(name)])

    def summary(self) -> str:
        """A one-paragraph description."""
        return (
            f"{self.kind} at {self.depth:g} m, u = {self.speed:g} m/s, fault state "
            f"{self.fault} ({FAULT_STATES[self.fault][0]}): theta = "
            f"{np.degrees(self.output('theta')):.4g} deg, w = {self.output('w'):.3g} m/s, "
            f"[F_f, F_a, M_y] = [{self.output('F_f'):.4g}, {self.output('F_a'):.4g}, "
            f"{self.output('M_y'):.4g}]; residual {self.residual:.2e}"
        )


def _classify_states(A: NDArray, B: NDArray, f0: NDArray, tol: float = 1e-10):
    """Split the states into constant ones, ignorable ones and the rest (indices)."""
    n = A.shape[0]
    scale = max(1.0, float(np.abs(A).max()))
    const = {
        i
        for i in range(n)
        if np.all(np.abs(A[i]) <= tol * scale)
        and np.all(np.abs(B[i]) <= tol * scale)
        and abs(f0[i]) <= tol * scale
    }
    ign: set[int] = set()
    while True:
        new = {
            j
            for j in range(n)
            if j not in ign
            and j not in const
            and all(abs(A[i, j]) <= tol * scale for i in range(n) if i != j and i not in ign)
            and abs(A[j, j]) <= tol * scale
        }
        if not new:
            break
        ign |= new
    return sorted(const), sorted(ign)


def _solve_trim(diagram, x0, u0, fixed, free):
    with warnings.catch_warnings():
        # python-control 0.10.2 counts every output as a constraint when
        # deriv_indices is given without outputs (it then uses none of them);
        # the problem solved is square (free states = constrained derivatives).
        warnings.filterwarnings("ignore", message="number of constraints", category=UserWarning)
        return ct.find_operating_point(
            diagram,
            x0,
            u0,
            state_indices=fixed,
            input_indices=list(range(diagram.ninputs)),
            deriv_indices=free,
            return_result=True,
            root_kwargs={"options": {"xtol": 1e-13}},
        )


def operating_point(
    diagram: ct.InterconnectedSystem,
    kind: str = "hover",
    depth: float = 50.0,
    speed: float | None = None,
    *,
    tol: float = 1e-7,
) -> OperatingPoint:
    """Hover or level flight of a closed-loop diagram, by ``ct.find_operating_point``.

    Parameters
    ----------
    diagram : ct.InterconnectedSystem
        A diagram with a constant reference, e.g. from :func:`analysis_diagram`.
    kind : {"hover", "flight"}
    depth : float
        Depth of the point [m]; must be what the diagram's reference holds.
    speed : float, optional
        Flight: the surge speed expected at the point [m/s] (checked); None
        accepts whatever the diagram's surge loop holds. Hover: 0 or None.
    tol : float
        Largest state-derivative residual accepted.

    Returns
    -------
    OperatingPoint

    Raises
    ------
    TrimError
        If the reference is not constant at ``depth``, flight is asked of a
        diagram without a main thruster, the solver does not converge (the
        message names the state derivative with the largest residual), the main
        thruster is at its limit, or hover drifts.
    ParameterError
        For a negative depth, an unknown kind or a bad speed.
    """
    choice(kind, "kind", KINDS)
    depth = _check_depth(depth)
    if kind == "hover" and speed not in (None, 0, 0.0):
        raise ParameterError(f"hover has speed 0, got speed = {speed!r}; use kind='flight'")
    if kind == "flight":
        if speed is not None and real(speed, "speed") <= 0:
            raise ParameterError(f"flight needs speed > 0 m/s, got speed = {speed!r}")
        if "main_thruster" not in _block_names(diagram):
            raise TrimError(
                "level flight needs a surge force, and diagram "
                f"{diagram.name!r} has no main thruster; build it with "
                "analysis_diagram(kind='flight', speed=...) or "
                "closed_loop(speed=...)"
            )
    labels = tuple(diagram.state_labels)
    x0 = np.zeros(diagram.nstates)
    u0 = np.zeros(diagram.ninputs)
    for name, value in (("plant_z", depth), ("plant_u", speed or 0.0)):
        if name in labels:
            x0[labels.index(name)] = value
    zd = [_output(diagram, x0, u0, "z_d", t) for t in (0.0, 1e4)]
    if any(abs(z - depth) > 1e-9 * max(1.0, depth) for z in zd):
        raise TrimError(
            f"the diagram's reference must hold z_d = {depth} m at all times to "
            f"trim; it gives z_d(0) = {zd[0]:g} m and z_d(1e4 s) = {zd[1]:g} m. "
            "Build it with analysis_diagram(depth=...) or "
            "closed_loop(reference=HoldReference(depth))"
        )
    delta = diagram_fault_state(diagram)
    # States held fixed are classified where the dynamics are evaluated: first at the
    # guess, then again at the solution (a state ignorable at the guess, e.g. phi with
    # v = 0, may matter at the trim), re-solving until the classification settles.
    x, u = x0, u0
    fixed: list[int] = []
    for _ in range(4):
        lin_k = diagram.linearize(x, u)
        const, ign = _classify_states(
            np.asarray(lin_k.A), np.asarray(lin_k.B), diagram.dynamics(0.0, x, u)
        )
        new_fixed = sorted(set(const) | set(ign))
        if new_fixed == fixed:
            break
        fixed = new_fixed
        free = [i for i in range(diagram.nstates) if i not in fixed]
        res = _solve_trim(diagram, x, u, fixed, free)
        x, u = np.asarray(res.states, float), np.asarray(res.inputs, float)
    f = diagram.dynamics(0.0, x, u)
    residual = float(np.max(np.abs(f[free]))) if free else 0.0
    if not np.all(np.isfinite(f)) or residual > tol:
        worst = free[int(np.argmax(np.abs(f[free])))]
        extra = ""
        if "X_main" in diagram.output_labels:
            X = _output(diagram, x, u, "X_main")
            extra = (
                f"; the main thruster gives X_main = {X:.4g} N at u = "
                f"{x[labels.index('plant_u')]:.4g} m/s"
            )
        raise TrimError(
            f"could not trim {diagram.name!r} for {kind} at depth {depth} m"
            f"{'' if speed is None else f', speed {speed} m/s'}: the constraint "
            f"d({labels[worst]})/dt = 0 is missed by {f[worst]:.3g} (tolerance {tol:g}; "
            f"solver: {' '.join(res.result.message.split())}){extra}"
        )
    y = np.asarray(diagram.output(0.0, x, u), float)
    out_labels = tuple(diagram.output_labels)
    drift = {labels[i]: float(f[i]) for i in ign}
    u_op = float(y[out_labels.index("u")])
    if kind == "hover":
        moving = {k: v for k, v in drift.items() if abs(v) > 1e-6}
        if moving:
            raise TrimError(f"{diagram.name!r} does not hover: it drifts with {moving}")
    else:
        turning = {
            k: v
            for k, v in drift.items()
            if k not in ("plant_x", "plant_y", "plant_psi") and abs(v) > 1e-6
        }
        if turning:
            raise TrimError(
                f"{diagram.name!r} has no level flight at u = {u_op:.4g} m/s: at the closest "
                f"point it drifts with {turning}; nothing in the diagram holds these "
                "states (no controller or restoring force acts on them)"
            )
        if "X_main" in out_labels:
            X = float(y[out_labels.index("X_main")])
            if abs(X) >= _surge_limit(diagram) * (1 - 1e-9):
                raise TrimError(
                    f"level flight at {u_op:.4g} m/s needs more thrust than the "
                    f"main thruster's limit (X_main = {X:.4g} N)"
                )
        if speed is not None and abs(u_op - speed) > 1e-6 * max(1.0, speed):
            raise TrimError(
                f"the diagram's surge loop holds u = {u_op:.6g} m/s, not the "
                f"requested speed = {speed} m/s"
            )
    return OperatingPoint(
        kind=kind,
        speed=u_op,
        depth=float(y[out_labels.index("z")]),
        fault=delta,
        states=x,
        inputs=u,
        outputs=y,
        state_labels=labels,
        input_labels=tuple(diagram.input_labels),
        output_labels=out_labels,
        residual=residual,
        fixed=tuple(labels[i] for i in fixed),
        drift=drift,
    )


def _surge_limit(diagram) -> float:
    """X_lim of the diagram's main thruster, read from the block by probing it."""
    blk = next(b for b in diagram.syslist if b.name == "main_thruster")
    return float(abs(blk.output(0.0, np.array([1e12]), np.array([-1e12]))[0]))


# --------------------------------------------------------------------------- linearisation


def _drop_states(
    sys: ct.StateSpace, names: Sequence[str], name: str | None = None
) -> ct.StateSpace:
    labels = list(sys.state_labels)
    keep = [i for i, s in enumerate(labels) if s not in set(names)]
    A, B, C, D = (np.asarray(m) for m in (sys.A, sys.B, sys.C, sys.D))
    return ct.ss(
        A[np.ix_(keep, keep)],
        B[keep],
        C[:, keep],
        D,
        inputs=list(sys.input_labels),
        outputs=list(sys.output_labels),
        states=[labels[i] for i in keep],
        name=name or sys.name,
    )


def linearize(
    diagram: ct.InterconnectedSystem,
    op: OperatingPoint,
    *,
    reduce: bool = True,
    name: str | None = None,
) -> ct.StateSpace:
    """``ct.linearize`` of ``diagram`` at ``op``, with every signal name kept.

    Parameters
    ----------
    diagram : ct.InterconnectedSystem
    op : OperatingPoint
        From :func:`operating_point` on this diagram.
    reduce : bool
        Drop the states listed in ``op.fixed`` (constant or ignorable: they only
        add poles at zero that no loop sees). ``False`` keeps every state.

    Returns
    -------
    ct.StateSpace
        Deviations from ``op``: inputs, outputs and states named as in ``diagram``.
    """
    if tuple(diagram.state_labels) != op.state_labels:
        raise ParameterError("op was not found on this diagram: its states differ")
    lin = ct.linearize(
        diagram, op.states, op.inputs, copy_names=True, name=name or f"{diagram.name}_lin"
    )
    return _drop_states(lin, op.fixed) if reduce else lin


@dataclass(frozen=True)
class Pole:
    """A closed-loop pole with its damping ratio and natural frequency."""

    value: complex
    damping: float
    natural_frequency: float

    @property
    def time_constant(self) -> float:
        """1 / (-Re p) [s] (inf for a pole on the imaginary axis)."""
        re = -self.value.real
        return np.inf if re == 0 else 1.0 / re


def pole_table(sys: ct.StateSpace) -> list[Pole]:
    """Poles of ``sys`` with damping ratio zeta = -Re p / |p| and wn = |p| [rad/s].

    Complex pairs are listed once (positive imaginary part); sorted by wn.
    """
    poles = np.linalg.eigvals(np.asarray(sys.A)) if sys.nstates else np.array([])
    rows = []
    for p in poles:
        if p.imag < -1e-12:
            continue
        wn = float(abs(p))
        zeta = float(-p.real / wn) if wn > 0 else 1.0
        rows.append(Pole(complex(p.real, max(p.imag, 0.0)), zeta, wn))
    return sorted(rows, key=lambda r: (r.natural_frequency, r.value.imag))


def pole_table_markdown(poles: Sequence[Pole]) -> str:
    """The pole table as Markdown."""
    lines = [
        "| pole | damping | natural frequency (rad/s) | time constant (s) |",
        "|---|---|---|---|",
    ]
    for p in poles:
        v = p.value
        s = f"{v.real:.4g}" + (f" ± {v.imag:.4g}j" if v.imag > 1e-12 else "")
        tc = "inf" if not np.isfinite(p.time_constant) else f"{p.time_constant:.4g}"
        lines.append(f"| {s} | {p.damping:.3f} | {p.natural_frequency:.4g} | {tc} |")
    return "\n".join(lines)


# --------------------------------------------------------------------------- loops


def available_loops(fault: int) -> tuple[str, ...]:
    """Loop names that exist in fault state ``fault`` (a removed actuator has no loop)."""
    removed = _REMOVED_COMMAND[fault_state(fault)]
    return tuple(s for s in LOOPS if s != removed)


def _loop_signals(at) -> tuple[str, ...]:
    if isinstance(at, str):
        sig = tuple(a.strip() for a in at.split(",")) if "," in at else (at,)
    else:
        sig = tuple(at)
    if len(sig) == 1 and sig[0] in LOOP_SIGNALS:
        return sig
    if sig == MIMO_LOOP:
        return sig
    raise SignalError(
        f"unknown loop {at!r}: valid loops are {', '.join(LOOP_SIGNALS)} and "
        f"the MIMO loop ['tauc_Z', 'tauc_M']"
    )


def loop_transfer(
    diagram_or_options,
    at="tauc_Z",
    op: OperatingPoint | None = None,
    fault: int | None = None,
    *,
    reduce: bool = True,
) -> ct.StateSpace:
    """The loop transfer L(s) at a named signal, every other loop closed.

    Parameters
    ----------
    diagram_or_options : ct.InterconnectedSystem or mapping
        A diagram with a constant reference (e.g. from :func:`analysis_diagram`),
        or the keyword arguments of :func:`analysis_diagram`.
    at : str or sequence of str
        ``"u_f"``, ``"u_a"``, ``"u_y"`` (actuator commands), ``"tauc_Z"``,
        ``"tauc_M"`` (heave and pitch controller outputs), or
        ``["tauc_Z", "tauc_M"]`` for the 2x2 MIMO loop.
    op : OperatingPoint, optional
        Operating point of the intact diagram; found with :func:`operating_point`
        if not given (the diagram's kind and depth are read from it).
    fault : {0, 1, 2}, optional
        Fault state. With options it selects the diagram; with a diagram it must
        match the diagram's own fault state.
    reduce : bool
        Drop the states that are constant or ignorable at ``op``.

    Returns
    -------
    ct.StateSpace
        L(s) = -P(s), P the transfer from the injected ``<at>_in`` to ``at``
        (see the module docstring); input ``<at>_in``, output ``at``.

    Raises
    ------
    SignalError
        For an unknown loop name (the message lists the valid ones) or the
        command of an actuator that is removed in this fault state.
    """
    sigs = _loop_signals(at)
    if isinstance(diagram_or_options, Mapping):
        opts = dict(diagram_or_options)
        if fault is not None:
            opts["fault"] = fault
        diagram = analysis_diagram(**opts)
    elif hasattr(diagram_or_options, "syslist"):
        diagram = diagram_or_options
    else:
        raise ParameterError(
            "diagram_or_options must be a diagram or a dict of "
            f"analysis_diagram options, got {type(diagram_or_options).__name__}"
        )
    delta = diagram_fault_state(diagram)
    if fault is not None and fault_state(fault) != delta:
        raise ParameterError(
            f"fault = {fault!r} but the diagram is in fault state {delta}; "
            "pass options instead of a diagram to choose the fault state"
        )
    removed = _REMOVED_COMMAND[delta]
    if removed in sigs:
        raise SignalError(
            f"no loop at {removed!r} in fault state {delta} "
            f"({FAULT_STATES[delta][0]}): that actuator is removed; loops in "
            f"this state: {', '.join(available_loops(delta))}"
        )
    if op is None:
        kind = "flight" if "main_thruster" in _block_names(diagram) else "hover"
        z_d = _output(diagram, np.zeros(diagram.nstates), np.zeros(diagram.ninputs), "z_d")
        op = operating_point(diagram, kind=kind, depth=z_d)
    if tuple(diagram.state_labels) != op.state_labels:
        raise ParameterError("op was not found on this diagram: its states differ")
    cut = break_loop(diagram, sigs)
    u_cut = np.concatenate([op.inputs, [op.output(s) for s in sigs]])
    lin = ct.linearize(cut, op.states, u_cut, copy_names=True)
    if reduce:
        lin = _drop_states(lin, op.fixed)
    ins = [list(lin.input_labels).index(cut_input_name(s)) for s in sigs]
    outs = [list(lin.output_labels).index(s) for s in sigs]
    L = ct.ss(
        np.asarray(lin.A),
        np.asarray(lin.B)[:, ins],
        -np.asarray(lin.C)[outs],
        -np.asarray(lin.D)[np.ix_(outs, ins)],
        inputs=[cut_input_name(s) for s in sigs],
        outputs=list(sigs),
        states=list(lin.state_labels),
        name="L_" + "_".join(sigs),
    )
    return L


def loop_transfers(
    diagram: ct.InterconnectedSystem,
    op: OperatingPoint,
    loops: Sequence[str] | None = None,
    *,
    reduce: bool = True,
) -> dict[str, ct.StateSpace]:
    """Every loop of ``loops`` from one linearisation of the diagram cut at all of them.

    The diagram is cut at every signal the loops name, linearised once at ``op``,
    and each loop L is obtained by closing the other cuts again algebraically
    (y_J = r_J for the signals J not in the loop). The result equals
    :func:`loop_transfer` loop by loop (tested) at a fraction of the cost.

    Parameters
    ----------
    diagram : ct.InterconnectedSystem
    op : OperatingPoint
        Operating point of ``diagram``.
    loops : sequence of str, optional
        Names from :data:`LOOPS`; default every loop that exists in the diagram's
        fault state (:func:`available_loops`).

    Returns
    -------
    dict
        loop name -> L(s) (negative-feedback convention), as from :func:`loop_transfer`.
    """
    delta = diagram_fault_state(diagram)
    loops = list(available_loops(delta) if loops is None else loops)
    wanted = {lp: _loop_signals(lp) for lp in loops}
    removed = _REMOVED_COMMAND[delta]
    for sigs in wanted.values():
        if removed in sigs:
            raise SignalError(
                f"no loop at {removed!r} in fault state {delta}: that actuator "
                f"is removed; loops in this state: "
                f"{', '.join(available_loops(delta))}"
            )
    if tuple(diagram.state_labels) != op.state_labels:
        raise ParameterError("op was not found on this diagram: its states differ")
    cuts = [sig for sig in LOOP_SIGNALS if any(sig in v for v in wanted.values())]
    cut = break_loop(diagram, cuts)
    u_cut = np.concatenate([op.inputs, [op.output(sig) for sig in cuts]])
    lin = ct.linearize(cut, op.states, u_cut, copy_names=True)
    if reduce:
        lin = _drop_states(lin, op.fixed)
    A, B, C, D = (np.asarray(m, float) for m in (lin.A, lin.B, lin.C, lin.D))
    ins = [list(lin.input_labels).index(cut_input_name(sig)) for sig in cuts]
    outs = [list(lin.output_labels).index(sig) for sig in cuts]
    Bc, Cc, Dc = B[:, ins], C[outs], D[np.ix_(outs, ins)]
    result = {}
    for lp, sigs in wanted.items():
        K = [cuts.index(sig) for sig in sigs]
        J = [i for i in range(len(cuts)) if i not in K]
        E = np.linalg.inv(np.eye(len(J)) - Dc[np.ix_(J, J)])
        BJE = Bc[:, J] @ E
        DKJE = Dc[np.ix_(K, J)] @ E
        Acl = A + BJE @ Cc[J]
        Bcl = Bc[:, K] + BJE @ Dc[np.ix_(J, K)]
        Ccl = Cc[K] + DKJE @ Cc[J]
        Dcl = Dc[np.ix_(K, K)] + DKJE @ Dc[np.ix_(J, K)]
        result[lp] = ct.ss(
            Acl,
            Bcl,
            -Ccl,
            -Dcl,
            inputs=[cut_input_name(sg) for sg in sigs],
            outputs=list(sigs),
            states=list(lin.state_labels),
            name="L_" + "_".join(sigs),
        )
    return result


# --------------------------------------------------------------------------- margins


@dataclass(frozen=True)
class LoopMargins:
    """Stability margins of one loop (None where a margin does not exist).

    Attributes
    ----------
    gain_margin_db : float or None
        Gain margin [dB] at the phase crossover closest to instability; None if
        the phase never crosses -180 deg (infinite margin).
    phase_margin_deg : float or None
        Phase margin [deg]; None if |L| never crosses 1.
    gain_crossover_rad_s, phase_crossover_rad_s : float or None
        Frequencies [rad/s] of the phase and gain margins.
    delay_margin_s : float or None
        Smallest added loop delay that destabilises [s]: min over gain crossovers
        of PM / w; None without a gain crossover.
    disk_margin : float or None
        Balanced (skew 0) disk margin alpha; for the MIMO loop it needs slycot.
    disk_gain_margin_db, disk_phase_margin_deg : float or None
        The gain and phase variations the disk margin guarantees.
    peak_sensitivity : float or None
        max over w of |S(jw)| (max singular value for MIMO).
    stable : bool
        Whether the intact closed loop (L closed by negative unity feedback) is
        stable; margins of an unstable loop are not margins.
    note : str
        E.g. why a margin is missing.
    """

    gain_margin_db: float | None
    phase_margin_deg: float | None
    gain_crossover_rad_s: float | None
    phase_crossover_rad_s: float | None
    delay_margin_s: float | None
    disk_margin: float | None
    disk_gain_margin_db: float | None
    disk_phase_margin_deg: float | None
    peak_sensitivity: float | None
    stable: bool
    note: str = ""


def _finite(v) -> float | None:
    v = float(v)
    return v if np.isfinite(v) else None


def _closed_loop_stable(L: ct.StateSpace) -> bool:
    n = L.ninputs
    A, B, C, D = (np.asarray(m) for m in (L.A, L.B, L.C, L.D))
    if A.size == 0:
        return True
    K = np.linalg.solve(np.eye(n) + D, np.eye(n))  # u = -(I + D)^-1 C x
    Acl = A - B @ K @ C
    return bool(np.all(np.linalg.eigvals(Acl).real < -1e-9))


def frequency_response(L: ct.StateSpace, omega) -> NDArray[np.complex128]:
    """L(jw) of a state-space system on a grid, shape (p, m, len(omega)).

    One batched linear solve, (jw I - A) X = B for every w at once; the same
    numbers as ``L(1j * omega)`` and much faster for a few thousand frequencies.
    """
    omega = np.atleast_1d(np.asarray(omega, float))
    A, B, C, D = (np.asarray(m, float) for m in (L.A, L.B, L.C, L.D))
    if A.size == 0:
        return np.repeat(D[:, :, None], omega.size, axis=2).astype(complex)
    n = A.shape[0]
    M = 1j * omega[:, None, None] * np.eye(n)[None] - A[None]
    X = np.linalg.solve(M, np.broadcast_to(B, (omega.size,) + B.shape))  # (k, n, m)
    return np.moveaxis(C[None] @ X, 0, 2) + D[:, :, None]


def _siso_crossings(L: ct.StateSpace, omega: NDArray):
    """Refined gain and phase crossover frequencies of a SISO loop."""
    from scipy.optimize import brentq

    A, B, C, D = (np.asarray(m, float) for m in (L.A, L.B, L.C, L.D))
    eye = np.eye(A.shape[0])

    def Ljw(w):
        if A.size == 0:
            return complex(D[0, 0])
        return complex((C @ np.linalg.solve(1j * w * eye - A, B))[0, 0] + D[0, 0])

    resp = frequency_response(L, omega)[0, 0]
    mag = np.abs(resp)
    wg = []
    for k in np.nonzero(np.diff(np.sign(mag - 1.0)))[0]:
        wg.append(brentq(lambda w: abs(Ljw(w)) - 1.0, omega[k], omega[k + 1], xtol=1e-12))
    wp = []
    im = resp.imag
    for k in np.nonzero(np.diff(np.sign(im)))[0]:
        if resp[k].real < 0 or resp[k + 1].real < 0:
            w = brentq(lambda w: Ljw(w).imag, omega[k], omega[k + 1], xtol=1e-12)
            if Ljw(w).real < 0:
                wp.append(w)
    return resp, wg, wp, Ljw


def _disk_margin_siso(resp: NDArray) -> tuple[float, float | None, float | None]:
    """Balanced (skew 0) disk margin from L(jw): alpha = min_w 1 / |S - 1/2|.

    The guaranteed gain range is [(2 - a)/(2 + a), (2 + a)/(2 - a)] and phase
    +-2 atan(a/2); the same numbers as ``ct.disk_margins(L, omega, skew=0)``
    (tested), without evaluating L again.
    """
    S = 1.0 / (1.0 + resp)
    alpha = float(np.min(1.0 / np.abs(S - 0.5)))
    dgm = (2 + alpha) / (2 - alpha) if alpha < 2 else np.inf
    dpm = float(np.degrees(2 * np.arctan(alpha / 2)))
    return alpha, (float(20 * np.log10(dgm)) if np.isfinite(dgm) else None), dpm


def loop_margins(L: ct.StateSpace, omega: NDArray | None = None) -> LoopMargins:
    """Classical and disk margins of a loop from :func:`loop_transfer`.

    SISO: gain and phase margins with their crossovers (refined by root finding
    on the exact frequency response, checked against ``ct.stability_margins``
    in the tests), delay margin, peak sensitivity and the balanced disk margin of
    ``ct.disk_margins``. MIMO: peak sensitivity and, with slycot installed, the
    MIMO disk margin; the classical margins are None.

    Parameters
    ----------
    L : ct.StateSpace
        Loop transfer, negative-feedback convention.
    omega : array, optional
        Frequency grid [rad/s]; default :func:`default_omega`.
    """
    omega = default_omega() if omega is None else np.asarray(omega, float)
    stable = _closed_loop_stable(L)
    if not L.issiso():
        resp = frequency_response(L, omega)  # (n, n, len(omega))
        n = L.ninputs
        S = np.linalg.inv(np.eye(n)[None] + np.moveaxis(resp, 2, 0))  # (k, n, n)
        ms = float(np.max(np.linalg.svd(S, compute_uv=False)[:, 0]))
        try:
            dm, dgm, dpm = ct.disk_margins(L, omega, skew=0.0)
            note = ""
            dm, dgm, dpm = _finite(dm), _finite(dgm), _finite(dpm)  # DGM is in dB already
        except ct.ControlMIMONotImplemented:
            dm = dgm = dpm = None
            note = "MIMO disk margin needs slycot: pip install 'auvblocks[mimo]'"
        return LoopMargins(None, None, None, None, None, dm, dgm, dpm, ms, stable, note)
    resp, wg, wp, Ljw = _siso_crossings(L, omega)
    notes = []
    pm = wgc = dmargin = None
    if wg:
        pms = [
            (float((np.degrees(np.angle(Ljw(w))) + 180.0 + 180.0) % 360.0 - 180.0), w) for w in wg
        ]
        pm, wgc = min(pms, key=lambda p: abs(p[0]))
        dmargin = min((np.radians(p) if p > 0 else 0.0) / w for p, w in pms)
    else:
        notes.append("|L| never crosses 1")
    gm_db = wpc = None
    if wp:
        gms = [(float(-20 * np.log10(abs(Ljw(w)))), w) for w in wp]
        gm_db, wpc = min(gms, key=lambda g: abs(g[0]))
    else:
        notes.append("phase never crosses -180 deg")
    S = 1.0 / (1.0 + resp)
    ms = float(np.max(np.abs(S)))
    dm, dgm, dpm = _disk_margin_siso(resp)
    if not stable:
        notes.append("closed loop unstable")
    return LoopMargins(
        gm_db,
        pm,
        _finite(wgc) if wgc is not None else None,
        _finite(wpc) if wpc is not None else None,
        _finite(dmargin) if dmargin is not None else None,
        dm,
        dgm,
        dpm,
        ms,
        stable,
        "; ".join(notes),
    )


# --------------------------------------------------------------------------- describing function


def saturation_describing_function(limit: float, amplitudes) -> NDArray[np.float64]:
    """Describing function N(a) of the symmetric saturation of Eq. 36.

    N(a) = 1 for a <= limit, else (2/pi) (asin(r) + r sqrt(1 - r^2)), r = limit/a,
    as ``ct.saturation_nonlinearity(limit)`` gives through ``ct.describing_function``.
    A limit cycle of the saturated loop is predicted where L(jw) = -1/N(a):
    ``ct.describing_function_response(L, ct.saturation_nonlinearity(limit), amplitudes)``.
    """
    lim = real(limit, "limit", lo=0.0, lo_open=True)
    return np.real(
        ct.describing_function(ct.saturation_nonlinearity(lim), np.asarray(amplitudes, float))
    )
