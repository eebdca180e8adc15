"""Fault kinds, fault detection, and the blocks that put them into the diagram.

A fault is data: which actuator (``"front"``, ``"aft"``, ``"surface"``), when, and
what happens to it. :class:`FaultSchedule` gathers a scenario's faults and its
:class:`Detector` and turns them, once when the diagram is built, into

* the **truth**: per actuator, the piecewise-constant signals ``health_*``
  (effectiveness k), ``stuck_*``, ``stuck_value_*``, ``bias_*`` and
  ``lag_scale_*`` that the actuator blocks read (the plant sees them), and
* the **declaration**: per actuator, the effectiveness ``declared_*`` that the
  fault detection reports, after its delay, false alarms and misidentification.

Both come out of the ``faults`` source block; the ``detector`` block turns the
declaration into what the controller uses: ``k_hat_*`` (with the detector's
threshold applied) and the paper's fault state ``delta``. Every onset and end is
an event at which :func:`auvblocks.simulate` restarts its integration.

What the ideal detector declares: a loss of effectiveness k as k, a stuck
actuator as lost (k = 0: it no longer follows its command), a bias and a slowed
lag as healthy (the actuator still follows its command).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import control as ct
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._checks import real
from ..exceptions import ParameterError
from ..model import kernels as _k
from ..model.signals import (
    ACTUATOR_BY_NAME,
    DECLARED,
    DELTA_SIGNAL,
    FAULT_SIGNALS,
    K_HAT,
)
from ._kernel import BlockKernel, Kind, kernel_system

__all__ = [
    "Fault",
    "Loss",
    "Stuck",
    "Bias",
    "Intermittent",
    "Slowed",
    "Detector",
    "FaultSchedule",
    "fault_schedule",
    "fault_detector",
    "detect",
    "MAX_FAULT_RECORDS",
    "parse_fault",
    "fault_spec",
    "FAULT_SPEC_SYNTAX",
]

#: Most (onset, end) records a schedule may hold (faults, windows and declarations).
MAX_FAULT_RECORDS = 256

ACTUATOR_NAMES = tuple(ACTUATOR_BY_NAME)

# record kinds in the faults block's parameters
_LOSS, _STUCK_HOLD, _STUCK_AT, _BIAS, _SLOW, _DECLARE = 1.0, 2.0, 3.0, 4.0, 5.0, 6.0
_RECORD = 5  # actuator index, start, end, kind, value


def _actuator(name) -> str:
    if not isinstance(name, str) or name not in ACTUATOR_BY_NAME:
        listed = ", ".join(repr(n) for n in ACTUATOR_NAMES)
        raise ParameterError(f"actuator must be one of {listed}, got {name!r}")
    return name


def _time(value, name: str) -> float:
    return real(value, name, lo=0.0)


class Fault:
    """Base of the fault kinds: an actuator, an onset ``at`` [s] and an optional end.

    Subclasses describe what happens between onset and end; see :class:`Loss`,
    :class:`Stuck`, :class:`Bias`, :class:`Intermittent`, :class:`Slowed`.
    """

    actuator: str

    @property
    def end(self) -> float:
        """End of the fault [s] (inf: never)."""
        until = getattr(self, "until", None)
        return math.inf if until is None else until

    def windows(self) -> tuple[tuple[float, float], ...]:
        """The (start, end) intervals in which the fault is active [s].

        Returns
        -------
        tuple of (float, float)
        """
        return ((self.at, self.end),)

    def records(self) -> list[tuple[float, float, float, float]]:
        """(start, end, kind, value) of the truth, for the faults block.

        Returns
        -------
        list of tuple
        """
        raise NotImplementedError

    def declared(self) -> float:
        """The effectiveness an ideal detector declares while the fault is active.

        Returns
        -------
        float
        """
        return 1.0


def _check_actuator_and_window(fault) -> None:
    """Check a single-window fault's actuator, onset and end; store them as floats."""
    _actuator(fault.actuator)
    kind = type(fault).__name__
    at = _time(fault.at, f"{kind}.at")
    until = math.inf if fault.until is None else real(fault.until, f"{kind}.until")
    if until <= at:
        raise ParameterError(f"{kind}.until must be after at = {at} s, got {until} s")
    object.__setattr__(fault, "at", at)
    object.__setattr__(fault, "until", None if math.isinf(until) else until)


@dataclass(frozen=True)
class Loss(Fault):
    """Loss of effectiveness: from ``at`` the actuator delivers k times its output.

    Attributes
    ----------
    actuator : {"front", "aft", "surface"}
        Which actuator.
    at : float
        Onset [s].
    effectiveness : float
        k in [0, 1]: 0 is a total loss (the paper's failure), 1 no fault.
    until : float, optional
        End [s]; default never.
    """

    actuator: str
    at: float
    effectiveness: float = 0.0
    until: float | None = None

    def __post_init__(self):
        _check_actuator_and_window(self)
        k = real(self.effectiveness, "Loss.effectiveness", lo=0.0, hi=1.0)
        object.__setattr__(self, "effectiveness", k)

    def records(self) -> list[tuple[float, float, float, float]]:
        """(start, end, kind, value) records of the truth.

        Returns
        -------
        list of tuple
        """
        if self.effectiveness == 1.0:  # no loss at all: nothing changes, no event
            return []
        return [(self.at, self.end, _LOSS, self.effectiveness)]

    def declared(self) -> float:
        """k: an ideal detector declares the effectiveness it lost.

        Returns
        -------
        float
        """
        return self.effectiveness


@dataclass(frozen=True)
class Stuck(Fault):
    """A jammed actuator: its output is frozen from ``at``, its sensed rate is 0.

    Attributes
    ----------
    actuator : {"front", "aft", "surface"}
        Which actuator.
    at : float
        Onset [s].
    value : float, optional
        The output it is stuck at [N or N m]; None: its output just before ``at``.
    until : float, optional
        End [s]; default never.
    """

    actuator: str
    at: float
    value: float | None = None
    until: float | None = None

    def __post_init__(self):
        _check_actuator_and_window(self)
        if self.value is not None:
            object.__setattr__(self, "value", real(self.value, "Stuck.value"))

    def records(self) -> list[tuple[float, float, float, float]]:
        """(start, end, kind, value) records of the truth.

        Returns
        -------
        list of tuple
        """
        if self.value is None:
            return [(self.at, self.end, _STUCK_HOLD, 0.0)]
        return [(self.at, self.end, _STUCK_AT, self.value)]

    def declared(self) -> float:
        """0: a stuck actuator no longer follows its command.

        Returns
        -------
        float
        """
        return 0.0


@dataclass(frozen=True)
class Bias(Fault):
    """A constant offset on the delivered output from ``at`` (added after the clip).

    Attributes
    ----------
    actuator : {"front", "aft", "surface"}
        Which actuator.
    at : float
        Onset [s].
    offset : float
        Offset [N or N m].
    until : float, optional
        End [s]; default never.
    """

    actuator: str
    at: float
    offset: float
    until: float | None = None

    def __post_init__(self):
        _check_actuator_and_window(self)
        object.__setattr__(self, "offset", real(self.offset, "Bias.offset"))

    def records(self) -> list[tuple[float, float, float, float]]:
        """(start, end, kind, value) records of the truth.

        Returns
        -------
        list of tuple
        """
        if self.offset == 0.0:
            return []
        return [(self.at, self.end, _BIAS, self.offset)]


@dataclass(frozen=True)
class Slowed(Fault):
    """A sluggish actuator: its lag's time constants are ``factor`` times longer.

    Attributes
    ----------
    actuator : {"front", "aft", "surface"}
        Which actuator.
    at : float
        Onset [s].
    factor : float
        Factor c on the time constants (a1 -> c a1, a2 -> c^2 a2); in [1e-2, 1e2].
    until : float, optional
        End [s]; default never.
    """

    actuator: str
    at: float
    factor: float
    until: float | None = None

    def __post_init__(self):
        _check_actuator_and_window(self)
        object.__setattr__(self, "factor", real(self.factor, "Slowed.factor", lo=1e-2, hi=1e2))

    def records(self) -> list[tuple[float, float, float, float]]:
        """(start, end, kind, value) records of the truth.

        Returns
        -------
        list of tuple
        """
        if self.factor == 1.0:
            return []
        return [(self.at, self.end, _SLOW, self.factor)]


@dataclass(frozen=True)
class Intermittent(Fault):
    """A total loss during each (start, end) window [s].

    Attributes
    ----------
    actuator : {"front", "aft", "surface"}
        Which actuator.
    windows_ : tuple of (float, float)
        The windows, disjoint and in order (pass them as ``windows=``).
    """

    actuator: str
    windows_: tuple[tuple[float, float], ...] = field(default=())

    def __init__(self, actuator: str, windows: Sequence[tuple[float, float]]):
        object.__setattr__(self, "actuator", actuator)
        object.__setattr__(self, "windows_", windows)
        self.__post_init__()

    def __post_init__(self):
        _actuator(self.actuator)
        try:
            pairs = [tuple(w) for w in self.windows_]
        except TypeError as exc:
            raise ParameterError(
                f"Intermittent.windows must be (start, end) pairs, got {self.windows_!r}"
            ) from exc
        if not pairs or any(len(w) != 2 for w in pairs):
            raise ParameterError(
                f"Intermittent.windows must be a non-empty list of (start, end) pairs, got "
                f"{self.windows_!r}"
            )
        out, last = [], -math.inf
        for a, b in pairs:
            a = _time(a, "Intermittent.windows start")
            b = real(b, "Intermittent.windows end")
            if b <= a or a < last:
                raise ParameterError(
                    f"Intermittent.windows must be increasing, disjoint (start < end) "
                    f"pairs, got {self.windows_!r}"
                )
            out.append((a, b))
            last = b
        object.__setattr__(self, "windows_", tuple(out))

    @property
    def at(self) -> float:
        """Onset of the first window [s]."""
        return self.windows_[0][0]

    def windows(self) -> tuple[tuple[float, float], ...]:
        """The windows [s].

        Returns
        -------
        tuple of (float, float)
        """
        return self.windows_

    def records(self) -> list[tuple[float, float, float, float]]:
        """(start, end, kind, value) records of the truth.

        Returns
        -------
        list of tuple
        """
        return [(a, b, _LOSS, 0.0) for a, b in self.windows_]

    def declared(self) -> float:
        """0 inside each window.

        Returns
        -------
        float
        """
        return 0.0


@dataclass(frozen=True)
class Detector:
    """The fault detection the controller relies on (default: ideal, no delay).

    Attributes
    ----------
    delay : float
        Detection delay [s]: a fault's declaration starts (and ends) this long
        after the fault does.
    false_alarms : tuple of (float, str)
        (time [s], actuator): a total loss declared at that time for an actuator
        that is healthy, from then on.
    misidentify : mapping of str to str
        True actuator -> the actuator the detection blames instead.
    threshold : float
        A declared effectiveness below this is taken as a total loss (k_hat = 0);
        in [0, 1]; 0 keeps partial losses partial.
    """

    delay: float = 0.0
    false_alarms: tuple[tuple[float, str], ...] = ()
    misidentify: Mapping[str, str] = field(default_factory=dict)
    threshold: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "delay", real(self.delay, "Detector.delay", lo=0.0, hi=1e6))
        alarms = []
        try:
            items = list(self.false_alarms)
        except TypeError as exc:
            raise ParameterError(
                f"Detector.false_alarms must be (time, actuator) pairs, got {self.false_alarms!r}"
            ) from exc
        for item in items:
            if not isinstance(item, (tuple, list)) or len(item) != 2:
                raise ParameterError(
                    f"Detector.false_alarms must be (time, actuator) pairs, got {item!r}"
                )
            alarms.append((_time(item[0], "Detector.false_alarms time"), _actuator(item[1])))
        object.__setattr__(self, "false_alarms", tuple(alarms))
        if not isinstance(self.misidentify, Mapping):
            raise ParameterError(
                f"Detector.misidentify must be a mapping actuator -> actuator, got "
                f"{self.misidentify!r}"
            )
        for a, b in self.misidentify.items():
            _actuator(a)
            _actuator(b)
        object.__setattr__(self, "misidentify", dict(self.misidentify))
        object.__setattr__(
            self, "threshold", real(self.threshold, "Detector.threshold", lo=0.0, hi=1.0)
        )

    def __hash__(self) -> int:
        return hash(
            (self.delay, self.false_alarms, tuple(sorted(self.misidentify.items())), self.threshold)
        )


@dataclass(frozen=True)
class FaultSchedule:
    """A scenario's faults and its detector, compiled into block parameters.

    Attributes
    ----------
    faults : tuple of Fault
        The faults (any kinds, any actuators, several per actuator).
    detector : Detector
        Default: ideal.
    """

    faults: tuple[Fault, ...] = ()
    detector: Detector = field(default_factory=Detector)

    def __post_init__(self):
        if isinstance(self.faults, Fault):
            object.__setattr__(self, "faults", (self.faults,))
        try:
            faults = tuple(self.faults)
        except TypeError as exc:
            raise ParameterError(
                f"faults must be a list of Fault objects, got {self.faults!r}"
            ) from exc
        for f in faults:
            if not isinstance(f, Fault):
                raise ParameterError(
                    f"faults must hold Loss, Stuck, Bias, Intermittent or Slowed objects, got {f!r}"
                )
        object.__setattr__(self, "faults", faults)
        if not isinstance(self.detector, Detector):
            raise ParameterError(f"detector must be a Detector, got {self.detector!r}")
        n = len(self.truth_records()) + len(self.declared_records())
        if n > MAX_FAULT_RECORDS:
            raise ParameterError(
                f"faults: {n} fault windows and declarations exceed the ceiling of "
                f"{MAX_FAULT_RECORDS}"
            )

    def truth_records(self) -> list[tuple[int, float, float, float, float]]:
        """(actuator index, start, end, kind, value) of every true fault.

        Returns
        -------
        list of tuple
        """
        return [(ACTUATOR_BY_NAME[f.actuator].index, *r) for f in self.faults for r in f.records()]

    def declared_records(self) -> list[tuple[int, float, float, float, float]]:
        """(actuator index, start, end, kind, value) of what the detection declares.

        Returns
        -------
        list of tuple
        """
        det, out = self.detector, []
        for f in self.faults:
            k = f.declared()
            if k >= 1.0:
                continue
            blamed = ACTUATOR_BY_NAME[det.misidentify.get(f.actuator, f.actuator)].index
            for a, b in f.windows():
                out.append((blamed, a + det.delay, b + det.delay, _DECLARE, k))
        for t, name in det.false_alarms:
            out.append((ACTUATOR_BY_NAME[name].index, t, math.inf, _DECLARE, 0.0))
        return out

    @property
    def events(self) -> tuple[float, ...]:
        """Every onset and end of a fault or a declaration [s], sorted."""
        times = set()
        for _, a, b, _, _ in self.truth_records() + self.declared_records():
            times.add(a)
            if math.isfinite(b):
                times.add(b)
        return tuple(sorted(times))

    def parameters(self) -> NDArray[np.float64]:
        """The faults block's parameters: the records, 5 floats each.

        Returns
        -------
        (5 n,) array
        """
        rows = self.truth_records() + self.declared_records()
        return np.array([float(v) for r in rows for v in r], dtype=float)

    def health(self, t: float) -> np.ndarray:
        """True effectiveness [k_f, k_a, k_y] at time t.

        Parameters
        ----------
        t : float
            Time [s].

        Returns
        -------
        (3,) array
        """
        y = np.empty(len(FAULT_SIGNALS) + 3)
        schedule_output(float(t), np.empty(0), np.empty(0), self.parameters(), np.empty(0), y)
        return y[0 : len(FAULT_SIGNALS) : 5].copy()


@_k.jit
def schedule_output(t, x, u, p, w, y):
    """Truth (5 signals per actuator) then declaration (3) at time t from the records."""
    for i in range(3):
        y[5 * i] = 1.0  # health
        y[5 * i + 1] = 0.0  # stuck
        y[5 * i + 2] = 0.0  # stuck value
        y[5 * i + 3] = 0.0  # bias
        y[5 * i + 4] = 1.0  # lag scale
        y[15 + i] = 1.0  # declared
    for r in range(p.shape[0] // 5):
        i, a, b, kind, v = int(p[5 * r]), p[5 * r + 1], p[5 * r + 2], p[5 * r + 3], p[5 * r + 4]
        if not (a <= t < b):
            continue
        if kind == _LOSS:
            y[5 * i] *= v
        elif kind == _STUCK_HOLD:
            if y[5 * i + 1] == 0.0:
                y[5 * i + 1] = 1.0
        elif kind == _STUCK_AT:
            y[5 * i + 1] = 2.0
            y[5 * i + 2] = v
        elif kind == _BIAS:
            y[5 * i + 3] += v
        elif kind == _SLOW:
            y[5 * i + 4] *= v
        elif kind == _DECLARE:
            y[15 + i] = min(y[15 + i], v)


@_k.jit
def _fault_state(k_hat):
    """The paper's fault state from declared effectiveness: aft, surface, front (first lost)."""
    if k_hat[1] < 0.5:
        return 1
    if k_hat[2] < 0.5:
        return 2
    if k_hat[0] < 0.5:
        return 3
    return 0


@_k.jit
def detector_output(t, x, u, p, w, y):
    """k_hat_* (declared, below the threshold p[0] taken as 0) and delta."""
    for i in range(3):
        y[i] = 0.0 if u[i] < p[0] else u[i]
    y[3] = float(_fault_state(_k.sub(y, 0, 3)))


def detect(health: ArrayLike) -> int:
    """The fault state delta from effectiveness: 1 aft lost, 2 surface, 3 front, else 0.

    An actuator counts as lost below 0.5; with several lost, the first of aft,
    surface, front decides (the allocations of Eq. 18 are for one fault).

    Parameters
    ----------
    health : (3,) array
        [k_f, k_a, k_y].

    Returns
    -------
    int
    """
    h = np.asarray(health, dtype=float)
    if h.shape != (3,):
        raise ParameterError(f"health must have shape (3,), got {h.shape}")
    return int(_fault_state(h))


def fault_schedule(schedule: FaultSchedule, *, name: str = "faults") -> ct.NonlinearIOSystem:
    """Source block: the true fault signals and the declared effectiveness.

    Parameters
    ----------
    schedule : FaultSchedule
        The faults and the detector.
    name : str
        Block name.

    Returns
    -------
    ct.NonlinearIOSystem
        Outputs :data:`auvblocks.model.signals.FAULT_SIGNALS` (``health_f``,
        ``stuck_f``, ``stuck_value_f``, ``bias_f``, ``lag_scale_f``, then ``_a``,
        ``_y``) and ``declared_f``, ``declared_a``, ``declared_y``.
    """
    if not isinstance(schedule, FaultSchedule):
        raise ParameterError(f"schedule must be a FaultSchedule, got {type(schedule).__name__}")
    kernel = BlockKernel(Kind.FAULTS, schedule.parameters(), schedule_output, feedthrough=False)
    return kernel_system(kernel, inputs=(), outputs=FAULT_SIGNALS + DECLARED, name=name)


def fault_detector(
    detector: Detector | None = None, *, name: str = "detector"
) -> ct.NonlinearIOSystem:
    """The detection's output as the controller sees it: ``k_hat_*`` and ``delta``.

    Parameters
    ----------
    detector : Detector, optional
        Supplies the threshold; default ideal.
    name : str
        Block name.

    Returns
    -------
    ct.NonlinearIOSystem
        Inputs ``declared_*``; outputs ``k_hat_f``, ``k_hat_a``, ``k_hat_y``, ``delta``.
    """
    detector = Detector() if detector is None else detector
    if not isinstance(detector, Detector):
        raise ParameterError(f"detector must be a Detector, got {detector!r}")
    kernel = BlockKernel(Kind.DETECTOR, [detector.threshold], detector_output)
    return kernel_system(kernel, inputs=DECLARED, outputs=K_HAT + (DELTA_SIGNAL,), name=name)


#: The command line's fault syntax (``auvblocks sweep --fault SPEC``).
FAULT_SPEC_SYNTAX = (
    "KIND:ACTUATOR[:VALUE]@WHEN, KIND one of loss, stuck, bias, slowed, intermittent; "
    "ACTUATOR one of front, aft, surface; WHEN a time [s] or START-END; e.g. loss:aft@50 "
    "(total loss), loss:aft:0.5@40 (half), stuck:surface@33, stuck:surface:5@33, "
    "bias:front:2.5@10, slowed:aft:3@40-80, intermittent:aft@10-20,30-40"
)


def _spec_number(text: str, part: str, spec: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ParameterError(
            f"fault spec {spec!r}: {part} must be a number, got {text!r}"
        ) from None
    if not math.isfinite(value):
        raise ParameterError(f"fault spec {spec!r}: {part} must be finite, got {text!r}")
    return value


def _spec_window(text: str, spec: str) -> tuple[float, float | None]:
    a, sep, b = text.partition("-")
    start = _spec_number(a, "the onset", spec)
    return start, (_spec_number(b, "the end", spec) if sep else None)


def parse_fault(spec: str) -> Fault:
    """A fault from its command-line spelling (:data:`FAULT_SPEC_SYNTAX`).

    Parameters
    ----------
    spec : str
        E.g. ``"loss:aft:0.5@40"`` or ``"stuck:surface@33"``.

    Returns
    -------
    Fault

    Raises
    ------
    ParameterError
        Naming the part of the spec that is wrong.
    """
    if not isinstance(spec, str):
        raise ParameterError(f"a fault spec must be a str, got {spec!r}")
    head, at, when = spec.partition("@")
    if not at or not when:
        raise ParameterError(
            f"fault spec {spec!r}: missing '@WHEN' (the onset); the syntax is {FAULT_SPEC_SYNTAX}"
        )
    parts = head.split(":")
    kind = parts[0].lower()
    kinds = ("loss", "stuck", "bias", "slowed", "intermittent")
    if kind not in kinds:
        raise ParameterError(
            f"fault spec {spec!r}: kind {parts[0]!r} is not one of {', '.join(kinds)}"
        )
    if len(parts) < 2 or parts[1] not in ACTUATOR_BY_NAME:
        got = parts[1] if len(parts) > 1 else ""
        raise ParameterError(
            f"fault spec {spec!r}: actuator {got!r} is not one of front, aft, surface"
        )
    if len(parts) > 3:
        raise ParameterError(f"fault spec {spec!r}: too many ':' parts")
    actuator = parts[1]
    value = _spec_number(parts[2], "the value", spec) if len(parts) == 3 else None
    try:
        if kind == "intermittent":
            windows = [_spec_window(w, spec) for w in when.split(",")]
            if any(b is None for _, b in windows):
                raise ParameterError(
                    f"fault spec {spec!r}: intermittent windows are START-END pairs"
                )
            return Intermittent(actuator, windows=windows)
        if "," in when:
            raise ParameterError(f"fault spec {spec!r}: only intermittent takes several windows")
        start, end = _spec_window(when, spec)
        if kind == "loss":
            return Loss(actuator, start, 0.0 if value is None else value, end)
        if kind == "stuck":
            return Stuck(actuator, start, value, end)
        if value is None:
            raise ParameterError(f"fault spec {spec!r}: {kind} needs a value ({kind}:ACT:VALUE@T)")
        if kind == "bias":
            return Bias(actuator, start, value, end)
        return Slowed(actuator, start, value, end)
    except ParameterError as exc:
        if str(exc).startswith("fault spec"):
            raise
        raise ParameterError(f"fault spec {spec!r}: {exc}") from None


def fault_spec(fault: Fault) -> str:
    """The command-line spelling of a fault (the inverse of :func:`parse_fault`).

    Parameters
    ----------
    fault : Fault
        Any fault kind.

    Returns
    -------
    str
    """

    def when(a, b):
        return f"{a:g}" if b is None or math.isinf(b) else f"{a:g}-{b:g}"

    if isinstance(fault, Intermittent):
        wins = ",".join(when(a, b) for a, b in fault.windows_)
        return f"intermittent:{fault.actuator}@{wins}"
    if isinstance(fault, Loss):
        val = "" if fault.effectiveness == 0.0 else f":{fault.effectiveness:g}"
        return f"loss:{fault.actuator}{val}@{when(fault.at, fault.until)}"
    if isinstance(fault, Stuck):
        val = "" if fault.value is None else f":{fault.value:g}"
        return f"stuck:{fault.actuator}{val}@{when(fault.at, fault.until)}"
    if isinstance(fault, Bias):
        return f"bias:{fault.actuator}:{fault.offset:g}@{when(fault.at, fault.until)}"
    if isinstance(fault, Slowed):
        return f"slowed:{fault.actuator}:{fault.factor:g}@{when(fault.at, fault.until)}"
    raise ParameterError(f"not a fault: {fault!r}")
