"""Fault detection: the interface, and a detector that sees only measurements and commands.

The controller's fault detection is anything that turns what it may see into the
declaration the allocation uses: the effectiveness ``k_hat_f``, ``k_hat_a``,
``k_hat_y`` and the paper's fault state ``delta``. :class:`FaultDetection` is that
small interface; two implementations:

* :class:`~auvblocks.blocks.faults.Detector`, the ideal detection of the paper (an
  oracle: it reads the true fault schedule and declares it, optionally after a delay,
  with scripted false alarms or a wrong actuator) -- kept for comparison;
* :class:`ModelBasedDetector`: a residual generator (the effectiveness observer of
  :mod:`auvblocks.model.observer`), a decision on each normalised residual
  (:mod:`auvblocks.model.decisions`: threshold, CUSUM or GLR) and isolation by a
  fault-signature matrix. It runs at the controller's ticks and never reads the true
  fault or the true state.

What the model-based detector declares, tick by tick:

1. the observer corrects its estimate with the tick's measurements and gives the
   residuals r_k_* = (1 - k_hat) / sd(k_hat) (and, with offset estimation,
   r_b_* = b_hat / sd(b_hat));
2. each residual feeds its decision; a residual *fires* while its decision alarms and
   the estimate has moved by at least ``min_change`` (1 - k_hat >= min_change for an
   effectiveness residual, |b_hat| >= ``min_change`` times the actuator's limit for an
   offset residual): the gate keeps a statistically significant but physically tiny
   change from reconfiguring the vehicle;
3. the pattern of fired residuals is matched against the signature matrix
   (:func:`default_signature`); a match that holds for ``confirm`` seconds isolates a
   fault, and with ``latch`` (the default) the isolation is kept from then on;
4. the declaration: for an isolated loss or stuck actuator its k_hat is the observer's
   current estimate clipped to [0, 1] (below ``threshold`` taken as 0, as the ideal
   detector's threshold does); an isolated offset (bias) is declared healthy, as the
   ideal detector declares a bias; every other actuator is declared healthy;
   ``delta`` follows from k_hat by
   :func:`~auvblocks.model.allocation.declared_fault_state`.

:func:`detect_offline` runs the whole chain on a recorded response (or on arrays of
measurements and commands), which is how a detector is designed and assessed; its
result (:class:`DetectionRecord`) feeds :mod:`auvblocks.sim.fdi_metrics`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, ClassVar

import control as ct
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._checks import real, shown
from ..exceptions import ParameterError
from ..model import kernels as _k
from ..model import observer as _ob
from ..model.allocation import declared_fault_state
from ..model.decisions import (
    Cusum,
    Decision,
    Glr,
    SignatureMatrix,
    decision_step,
    isolate_kernel,
)
from ..model.signals import COMMANDS, DELTA_SIGNAL, K_HAT
from .registry import REST, register_block
from .registry import fields as block_fields

__all__ = [
    "FaultDetection",
    "ModelBasedDetector",
    "DetectionRecord",
    "default_signature",
    "detect_offline",
    "SENSOR_OF",
    "model_based_detector",
    "block_parameters",
    "MAX_LOOP_WINDOW",
    "BLOCK_PARAMS",
    "BLOCK_WORK",
]

#: Which sensor of a loop's sensor suite measures each signal the observer may use.
SENSOR_OF = {
    "u": "dvl",
    "v": "dvl",
    "w": "dvl",
    "p": "imu",
    "q": "imu",
    "r": "imu",
    "phi": "imu",
    "theta": "imu",
    "F_f": "thrusters",
    "F_a": "thrusters",
    "M_y": "thrusters",
}
#: Signals that reveal the fault itself when read exactly (the delivered actuator
#: outputs): a detector may use them only through a thruster-feedback sensor.
_NEED_SENSOR = ("F_f", "F_a", "M_y")
_ACTUATORS = ("front", "aft", "surface")


class FaultDetection:
    """The interface of a loop's fault detection.

    An implementation declares ``k_hat_f``, ``k_hat_a``, ``k_hat_y`` and ``delta``
    for the allocation. :class:`~auvblocks.blocks.faults.Detector` (ideal, from the
    true schedule) and :class:`ModelBasedDetector` (from measurements and commands)
    implement it.
    """

    #: True when the declaration comes from the true fault schedule (an oracle).
    uses_truth: ClassVar[bool] = True

    def required_signals(self) -> tuple[str, ...]:
        """The measured signals the detection reads (none for the oracle).

        Returns
        -------
        tuple of str
        """
        return ()

    def check_sensors(self, sensors: Any) -> None:
        """Refuse a loop whose sensors cannot supply :meth:`required_signals`.

        Parameters
        ----------
        sensors : SensorSuite or None
            The loop's sensors (None: every state is read exactly, and there is no
            actuator feedback sensor).

        Raises
        ------
        ParameterError
            Naming the signal and the missing sensor.
        """
        for s in self.required_signals():
            sensor = SENSOR_OF.get(s)
            present = sensors is not None and getattr(sensors, sensor, None) is not None
            if s in _NEED_SENSOR and not present:
                raise ParameterError(
                    f"{type(self).__name__} measures {s!r}, which needs the loop's "
                    f"{sensor!r} sensor (a ThrusterFeedback in sensors=SensorSuite("
                    f"{sensor}=...)); the loop has none. Add it or drop {s!r} from the "
                    "observer's measure"
                )


def default_signature(estimate_bias: bool = False) -> SignatureMatrix:
    """The signature matrix of the observer's residuals.

    Without offset estimation the rows are ``r_k_f``, ``r_k_a``, ``r_k_y`` and the
    columns ``front``, ``aft``, ``surface`` (a loss of effectiveness, or an actuator
    stuck at zero, moves only its own k). With offset estimation three rows ``r_b_*``
    are added and, per actuator, the columns ``<actuator>`` (loss: k only),
    ``<actuator>_bias`` (an offset: b only) and ``<actuator>_stuck`` (frozen at a
    non-zero output: the output no longer scales with the command, so both k and b
    move).

    Parameters
    ----------
    estimate_bias : bool

    Returns
    -------
    SignatureMatrix
    """
    if not estimate_bias:
        return SignatureMatrix(_ob.RESIDUALS[:3], _ACTUATORS, np.eye(3))
    cols, faults = [], []
    for i, a in enumerate(_ACTUATORS):
        for kind, rows in (("", (i,)), ("_bias", (3 + i,)), ("_stuck", (i, 3 + i))):
            c = np.zeros(6)
            c[list(rows)] = 1.0
            cols.append(c)
            faults.append(a + kind)
    return SignatureMatrix(_ob.RESIDUALS[:6], tuple(faults), np.array(cols).T)


@dataclass(frozen=True, eq=False)
class ModelBasedDetector(FaultDetection):
    """Fault detection from measurements and commands: observer, decisions, isolation.

    Attributes
    ----------
    observer : EffectivenessObserver, optional
        The residual generator (default: the paper's vehicle, the six body velocities
        measured, 50 Hz ticks).
    decision : Threshold, Cusum or Glr, optional
        The test applied to each normalised residual (default a one-sided CUSUM,
        drift 0.5, threshold 10).
    signature : SignatureMatrix, optional
        Rows must be the residuals the observer gives (``r_k_*``, and ``r_b_*`` with
        offset estimation); default :func:`default_signature`.
    min_change : float, optional
        The physical gate of the module docstring, in [0, 1] (default 0.2).
    threshold : float, optional
        A declared effectiveness below this is taken as a total loss, in [0, 1]
        (default 0, as :class:`~auvblocks.blocks.faults.Detector`).
    latch : bool, optional
        Keep an isolation once made (default True).
    confirm : float, optional
        The fired residuals must match one fault's column for this long before it is
        isolated [s], in [0, 60] (default 0.5; at least one tick): while a fault
        appears, the estimates of the other actuators move too for a moment.
    arm_time : float, optional
        The detector is armed this long after its first tick [s], in [0, 3600]
        (default 0: armed at once). Before, the observer runs (its estimates settle
        through the start-up transient) but no residual fires, and the decisions'
        statistics are held at zero, so they start from rest when it arms. A fault
        before it is armed is declared after, if the residuals still show it.
    """

    observer: _ob.EffectivenessObserver = field(default_factory=_ob.EffectivenessObserver)
    decision: Decision = field(default_factory=lambda: Cusum(0.5, 10.0, two_sided=False))
    signature: SignatureMatrix | None = None
    min_change: float = 0.2
    threshold: float = 0.0
    latch: bool = True
    confirm: float = 0.5
    arm_time: float = 0.0

    uses_truth: ClassVar[bool] = False

    def __post_init__(self):
        if not isinstance(self.observer, _ob.EffectivenessObserver):
            raise ParameterError(
                f"ModelBasedDetector.observer must be an EffectivenessObserver, got "
                f"{shown(self.observer)}"
            )
        if not isinstance(self.decision, Decision):
            raise ParameterError(
                f"ModelBasedDetector.decision must be a Threshold, Cusum or Glr, got "
                f"{shown(self.decision)}"
            )
        rows = _ob.RESIDUALS[: 6 if self.observer.estimate_bias else 3]
        sig = (
            default_signature(self.observer.estimate_bias)
            if self.signature is None
            else self.signature
        )
        if not isinstance(sig, SignatureMatrix):
            raise ParameterError(
                f"ModelBasedDetector.signature must be a SignatureMatrix, got {shown(sig)}"
            )
        if sig.residuals != rows:
            raise ParameterError(
                f"ModelBasedDetector.signature rows must be the observer's residuals {rows}, "
                f"got {sig.residuals}"
            )
        for f in sig.faults:
            if _fault_actuator(f) < 0:
                raise ParameterError(
                    f"ModelBasedDetector.signature: fault {f!r} must be named "
                    "'<front|aft|surface>' or '<front|aft|surface>_<stuck|bias|...>'"
                )
        object.__setattr__(self, "signature", sig)
        object.__setattr__(
            self,
            "min_change",
            real(self.min_change, "ModelBasedDetector.min_change", lo=0.0, hi=1.0),
        )
        object.__setattr__(
            self, "threshold", real(self.threshold, "ModelBasedDetector.threshold", lo=0.0, hi=1.0)
        )
        object.__setattr__(
            self, "confirm", real(self.confirm, "ModelBasedDetector.confirm", lo=0.0, hi=60.0)
        )
        object.__setattr__(
            self,
            "arm_time",
            real(self.arm_time, "ModelBasedDetector.arm_time", lo=0.0, hi=3600.0),
        )
        if not isinstance(self.latch, bool):
            raise ParameterError(
                f"ModelBasedDetector.latch must be a bool, got {shown(self.latch)}"
            )

    @property
    def arm_ticks(self) -> int:
        """``arm_time`` in ticks: the first tick index at which residuals may fire."""
        return round(self.arm_time / self.sample_time)

    @property
    def confirm_ticks(self) -> int:
        """``confirm`` in ticks (at least 1)."""
        return max(1, round(self.confirm / self.sample_time))

    def for_sensors(self, sensors: Any) -> ModelBasedDetector:
        """This detector with its observer's R taken from a sensor suite.

        Every measured signal the suite has gets the variance of
        :meth:`~auvblocks.sensors.SensorSuite.noise_variances` at the observer's
        ``sample_time``; a variance given in ``observer.measurement_noise`` is kept, as
        is the default of a signal the suite does not measure (or measures without
        error). A loop with sensors does this itself when the observer's
        ``measurement_noise`` is left empty.

        Parameters
        ----------
        sensors : SensorSuite

        Returns
        -------
        ModelBasedDetector
        """
        from .sensors import SensorSuite

        if not isinstance(sensors, SensorSuite):
            raise ParameterError(
                f"ModelBasedDetector.for_sensors: sensors must be a SensorSuite, got "
                f"{shown(sensors)}"
            )
        obs = self.observer
        var = sensors.noise_variances(obs.sample_time)
        noise = {m: var[m] for m in obs.measure if m in var}
        noise.update(obs.measurement_noise)
        return replace(self, observer=replace(obs, measurement_noise=noise))

    @property
    def sample_time(self) -> float:
        """The detector's tick period [s] (the observer's)."""
        return self.observer.sample_time

    def required_signals(self) -> tuple[str, ...]:
        """The observer's measured signals, and the attitude when it models restoring forces.

        Returns
        -------
        tuple of str
        """
        extra = ("phi", "theta") if self.observer.needs_attitude else ()
        return (*self.observer.measure, *extra)

    # ------------------------------------------------------------ packed arrays
    def parameters(self) -> dict[str, NDArray[np.float64]]:
        """The arrays the compiled detector reads.

        Returns
        -------
        dict of str to ndarray
        """
        sig = self.signature
        col_act = np.array([float(_fault_actuator(f)) for f in sig.faults])
        col_loss = np.array([0.0 if f.endswith("_bias") else 1.0 for f in sig.faults])
        rows = len(sig.residuals)
        scale = np.array([1.0] * 3 + list(self.observer.vehicle.limits) if rows == 6 else [1.0] * 3)
        return {
            "model": self.observer.parameters(),
            "q": self.observer.process_noise(),
            "R": self.observer.measurement_variances(),
            "codes": self.observer.codes(),
            "decision": self.decision.parameters(),
            "S": np.ascontiguousarray(sig.matrix, dtype=float),
            "col_act": col_act,
            "col_loss": col_loss,
            "gate": self.min_change * scale,
            "settings": np.array(
                [
                    self.threshold,
                    float(self.latch),
                    float(self.confirm_ticks),
                    float(self.arm_ticks),
                ]
            ),
        }


def _fault_actuator(name: str) -> int:
    base = name.split("_", 1)[0]
    return _ACTUATORS.index(base) if base in _ACTUATORS else -1


@_k.jit
def detector_tick(
    x, P, D, iso, cmd, y, att, prm, q, R, codes, dp, S, col_act, col_loss, gate, st, out
):
    """One tick of the model-based detector: :func:`detector_declare`, then the
    observer's prediction to the next tick with ``cmd`` held."""
    detector_declare(x, P, D, iso, y, prm, R, codes, dp, S, col_act, col_loss, gate, st, out)
    _ob.ekf_predict(x, P, cmd, att, prm, q)


@_k.jit
def detector_declare(x, P, D, iso, y, prm, R, codes, dp, S, col_act, col_loss, gate, st, out):
    """The observer's correction with y, the decisions, isolation and the declaration.

    ``D`` (n_res, state size) holds the decisions' states, ``iso`` (4,) the isolated
    column (-1: none), the tick count, the candidate column and for how many ticks
    in a row it has matched; ``st`` = [threshold, latch, confirm ticks, arm ticks];
    ``out`` receives the observer's outputs (:func:`~auvblocks.model.observer.ekf_correct`),
    then per residual the statistic and whether it fired, then the isolated column, k_hat
    (3) and delta.
    """
    n = x.shape[0]
    ny = codes.shape[0]
    nres = S.shape[0]
    nob = n + 8 + ny
    _ob.ekf_correct(x, P, y, prm, R, codes, _k.sub(out, 0, nob))
    fired = np.zeros(nres)
    armed = iso[1] >= st[3]  # the tick count against arm_time's ticks
    for i in range(nres):
        z = out[n + i]
        if armed:
            alarm = decision_step(dp, D[i], z)
        else:  # not armed yet: the statistics rest at zero
            for j in range(D.shape[1]):
                D[i, j] = 0.0
            alarm = 0.0
        if i < 3:
            moved = (1.0 - x[12 + i]) >= gate[i]
        else:
            moved = abs(x[15 + i - 3]) >= gate[i]
        fired[i] = 1.0 if (alarm > 0.5 and moved) else 0.0
        out[nob + 2 * i] = D[i, 1]
        out[nob + 2 * i + 1] = fired[i]
    c = isolate_kernel(S, fired)
    if c >= 0 and c == int(iso[2]):
        iso[3] += 1.0
    else:
        iso[2] = float(c)
        iso[3] = 1.0 if c >= 0 else 0.0
    col = int(iso[0])
    if not (st[1] > 0.5 and col >= 0):
        col = int(iso[2]) if iso[3] >= st[2] else -1
        iso[0] = float(col)
    iso[1] += 1.0
    base = nob + 2 * nres
    out[base] = float(col)
    k = np.ones(3)
    if col >= 0 and col_loss[col] > 0.5:
        a = int(col_act[col])
        v = min(max(x[12 + a], 0.0), 1.0)
        k[a] = 0.0 if v < st[0] else v
    for i in range(3):
        out[base + 1 + i] = k[i]
    out[base + 4] = float(declared_fault_state(k))


@_k.jit
def _run_detector(
    x, P, D, iso, cmds, ys, atts, prm, q, R, codes, dp, S, col_act, col_loss, gate, st, out
):
    for t in range(cmds.shape[0]):
        detector_tick(
            x,
            P,
            D,
            iso,
            cmds[t],
            ys[t],
            atts[t],
            prm,
            q,
            R,
            codes,
            dp,
            S,
            col_act,
            col_loss,
            gate,
            st,
            out[t],
        )


@dataclass(frozen=True)
class DetectionRecord:
    """What :func:`detect_offline` returns, per tick.

    Attributes
    ----------
    time : (n,) ndarray
        The ticks [s].
    estimate : ObserverRecord
        The observer's state estimates, residuals and innovations.
    statistics : (n, n_res) ndarray
        Each residual's decision statistic.
    fired : (n, n_res) ndarray of bool
        Whether each residual fired (decision alarm and the physical gate).
    isolated : (n,) ndarray of int
        The isolated fault's column in the signature (-1: none).
    k_hat : (n, 3) ndarray
        The declared effectiveness [k_f, k_a, k_y].
    delta : (n,) ndarray of int
        The declared fault state.
    faults : tuple of str
        The signature's fault names (the columns).
    """

    time: NDArray[np.float64]
    estimate: _ob.ObserverRecord
    statistics: NDArray[np.float64]
    fired: NDArray[np.bool_]
    isolated: NDArray[np.int64]
    k_hat: NDArray[np.float64]
    delta: NDArray[np.int64]
    faults: tuple[str, ...]

    @property
    def detection_time(self) -> float | None:
        """The first tick at which any residual fired [s], or None."""
        any_fired = self.fired.any(axis=1)
        return float(self.time[np.argmax(any_fired)]) if any_fired.any() else None

    @property
    def isolation_time(self) -> float | None:
        """The first tick at which a fault was isolated [s], or None."""
        hit = self.isolated >= 0
        return float(self.time[np.argmax(hit)]) if hit.any() else None

    @property
    def isolation(self) -> str | None:
        """The first fault isolated, or None."""
        hit = self.isolated >= 0
        return self.faults[int(self.isolated[np.argmax(hit)])] if hit.any() else None

    def alarm_onsets(self) -> NDArray[np.float64]:
        """Times at which the set of fired residuals goes from none to some [s].

        Returns
        -------
        ndarray
        """
        a = self.fired.any(axis=1).astype(int)
        on = np.flatnonzero(np.diff(np.concatenate(([0], a))) > 0)
        return self.time[on]


def detect_offline(
    detector: ModelBasedDetector,
    source: Any = None,
    *,
    time: ArrayLike | None = None,
    commands: ArrayLike | None = None,
    measurements: ArrayLike | None = None,
    attitude: ArrayLike | None = None,
) -> DetectionRecord:
    """Run a model-based detector over a recorded run.

    Either ``source``, a response with named outputs (a
    :class:`~auvblocks.sim.simulate.ScenarioResponse`), or the arrays ``time``,
    ``commands``, ``measurements`` (columns in the order of
    ``detector.observer.measure``) and, when the observer models the restoring forces,
    ``attitude`` (phi, theta).

    From a response the detector reads what the vehicle's computer read, at each tick:

    * the response's last sample at the tick's time (after an event there, and after
      the tick: a loop with sampled blocks writes a sample at a tick once the tick has
      run), so the commands ``u_f u_a u_y`` are those the tick sent and held until the
      next one;
    * for every signal the observer uses (and ``phi``, ``theta`` when it models the
      restoring forces) the measurement ``<s>_m`` when the response has one (a loop
      with sensors records the measurement of every signal its suite measures: noise,
      delays, lost messages as the loop's detector saw them), else the signal itself;
    * the ticks the loop ran: a response of a loop with sampled blocks (a digital
      controller, sensors) ends before the ticks at its last instant run, so its last
      sample is not replayed.

    So the replay of a run whose loop had ``detector`` gives the loop's declaration
    (``k_hat``, ``delta``) at every tick, bit for bit when every signal it uses is
    measured; a signal no sensor measures is the exact state, which the response holds
    to rounding only (at some ticks its sample is the integrator's dense output one
    rounding step after the tick), and the replay then agrees to that level. With
    sensors the loop's observer takes R from the suite (unless ``measurement_noise`` is
    given): replay ``detector.for_sensors(suite)``, the detector the loop ran.

    Parameters
    ----------
    detector : ModelBasedDetector
    source : response, optional
    time, commands, measurements, attitude : array_like, optional

    Returns
    -------
    DetectionRecord

    Raises
    ------
    ParameterError
        Both a response and arrays, or neither; a response without samples at every
        tick, or of a scenario with ``controller_jitter`` (its computer sampled between
        the response's samples); arrays of the wrong shape, spacing or values.
    """
    if not isinstance(detector, ModelBasedDetector):
        raise ParameterError(f"detector must be a ModelBasedDetector, got {shown(detector)}")
    obs = detector.observer
    if source is not None:
        if time is not None or commands is not None or measurements is not None:
            raise ParameterError("give either a response or the arrays, not both")
        time, commands, measurements, attitude = _from_response(detector, source)
    elif time is None or commands is None or measurements is None:
        raise ParameterError("detect_offline needs a response, or time, commands and measurements")
    t = np.asarray(time, dtype=float)
    if t.ndim != 1 or t.size < 1 or not np.all(np.isfinite(t)):
        raise ParameterError("time must be a finite 1-D array of ticks")
    n = t.size
    if n > 1 and np.max(np.abs(np.diff(t) - obs.sample_time)) > 1e-9:
        raise ParameterError(
            f"time must be spaced by the observer's sample_time ({obs.sample_time:g} s)"
        )
    if attitude is None and obs.needs_attitude:
        raise ParameterError(
            "attitude (phi, theta) is required: the observer models the restoring forces"
        )
    u = _ob._table(commands, "commands", (n, 3))
    y = _ob._table(measurements, "measurements", (n, len(obs.measure)))
    att = np.zeros((n, 2)) if attitude is None else _ob._table(attitude, "attitude", (n, 2))
    prm = detector.parameters()
    nres = prm["S"].shape[0]
    x, P = obs.initial(y[0])
    D = np.zeros((nres, detector.decision.state_size))
    iso = np.array([-1.0, 0.0, -1.0, 0.0])
    ny = len(obs.measure)
    nob = _ob.N_STATES + len(_ob.RESIDUALS) + ny
    out = np.empty((n, nob + 2 * nres + 5))
    _run_detector(
        x,
        P,
        D,
        iso,
        u,
        y,
        att,
        prm["model"],
        prm["q"],
        prm["R"],
        prm["codes"],
        prm["decision"],
        prm["S"],
        prm["col_act"],
        prm["col_loss"],
        prm["gate"],
        prm["settings"],
        out,
    )
    nr = len(_ob.RESIDUALS)
    est = _ob.ObserverRecord(
        t,
        out[:, : _ob.N_STATES],
        out[:, _ob.N_STATES : _ob.N_STATES + nr],
        out[:, _ob.N_STATES + nr : nob],
    )
    base = nob + 2 * nres
    return DetectionRecord(
        time=t,
        estimate=est,
        statistics=out[:, nob:base:2].copy(),
        fired=out[:, nob + 1 : base : 2] > 0.5,
        isolated=out[:, base].astype(np.int64),
        k_hat=out[:, base + 1 : base + 4].copy(),
        delta=out[:, base + 4].astype(np.int64),
        faults=detector.signature.faults,
    )


def _from_response(detector: ModelBasedDetector, r: Any):
    from .sensors import measured_name

    try:
        labels, outputs, t_all = list(r.output_labels), np.asarray(r.outputs), np.asarray(r.time)
    except AttributeError as exc:
        raise ParameterError(
            f"source must be a response with time, outputs and output_labels, got {shown(r)}"
        ) from exc
    scenario = getattr(r, "scenario", None)
    jitter = getattr(scenario, "controller_jitter", 0.0)
    if jitter:
        raise ParameterError(
            f"the response's scenario has controller_jitter = {jitter:g} s: its computer "
            "sampled at jittered instants, which the response's samples are not, so a "
            "replay cannot read what its detector read; give the arrays instead (time=, "
            "commands=, measurements=)"
        )
    T = detector.sample_time
    ticks = np.round(t_all / T)
    on = np.abs(t_all / T - ticks) < 1e-7
    # the last sample at each tick: after an event there, and after the tick itself (a
    # loop writes a sample at a tick once its sampled blocks have run)
    idx = {}
    for i in np.flatnonzero(on):
        idx[int(ticks[i])] = i
    if idx and _has_ticks(scenario) and idx[max(idx)] == t_all.size - 1:
        # the run's last sample holds the outputs of the ticks before it: the ticks at the
        # end of the horizon never ran
        del idx[max(idx)]
    if not idx:
        raise ParameterError("the response has no sample at the detector's ticks")
    first, last = min(idx), max(idx)
    missing = [j for j in range(first, last + 1) if j not in idx]
    if missing:
        raise ParameterError(
            f"the response lacks samples at the detector's ticks (first missing at "
            f"{missing[0] * T:g} s); simulate with dt = {T:g} s (Scenario(dt=...))"
        )
    sel = np.array([idx[j] for j in range(first, last + 1)])

    def col(name: str, measured: bool = True) -> NDArray[np.float64]:
        # what the computer reads: the measurement when the response has one (a loop with
        # sensors records the measurement of every signal its suite measures, and its
        # detector reads those), else the signal itself
        for s in (measured_name(name), name) if measured else (name,):
            if s in labels:
                return outputs[labels.index(s)][sel]
        raise ParameterError(f"the response has no output {name!r}")

    cmds = np.column_stack([col(s, measured=False) for s in COMMANDS])
    meas = np.column_stack([col(s) for s in detector.observer.measure])
    att = np.column_stack([col("phi"), col("theta")])
    return np.arange(first, last + 1) * T, cmds, meas, att


def _has_ticks(scenario: Any) -> bool:
    """Whether a response's scenario ran sampled blocks (a digital computer, sensors)."""
    return scenario is not None and (
        getattr(scenario, "controller_rate", None) is not None
        or getattr(scenario, "sensors", None) is not None
    )


# ------------------------------------------------------------- the sampled block
#: Largest decision state a detector block keeps per residual (a GLR window of up to
#: ``MAX_LOOP_WINDOW`` samples).
MAX_LOOP_WINDOW = 1000
_MAX_RES = 6
_MAX_MEAS = len(_ob.MEASURABLE)
_NX = _ob.N_STATES
_NOB_MAX = _NX + len(_ob.RESIDUALS) + _MAX_MEAS
# the block's memory: estimate, covariance, isolation state, previous attitude, the
# decisions' states, the output buffer
_M_X = 0
_M_P = _M_X + _NX
_M_ISO = _M_P + _NX * _NX
_M_ATT = _M_ISO + 4
_M_D = _M_ATT + 2
_M_BUF = _M_D + _MAX_RES * (3 + MAX_LOOP_WINDOW)
_MEM = _M_BUF + _NOB_MAX + 2 * _MAX_RES + 5
BLOCK_WORK = block_fields(k=1, mem=_MEM)
BLOCK_PARAMS = block_fields(
    ny=1,
    nres=1,
    nds=1,
    attitude=1,
    o_model=1,
    o_q=1,
    o_R=1,
    o_codes=1,
    o_dec=1,
    o_S=1,
    o_act=1,
    o_loss=1,
    o_gate=1,
    o_set=1,
    o_init=1,
    o_end=1,
    table=REST,
)


@_k.jit
def _seg(p, a, b):
    t = BLOCK_PARAMS.table
    return _k.sub(p, t + int(p[a]), t + int(p[b]))


@_k.jit
def detector_block_output(t, x, u, p, w, y):
    """The model-based detector at a tick (fields :data:`BLOCK_PARAMS`,
    :data:`BLOCK_WORK`): inputs the held commands u_f, u_a, u_y (those of the previous
    tick), then the measured signals, then (phi, theta) when the observer models the
    restoring forces; outputs k_hat_f, k_hat_a, k_hat_y, delta. Its memory lives in its
    work vector: at its first tick (index 0) it starts from the prior, at every later
    tick it predicts with the held commands, then corrects with the measurements and
    declares (:func:`detector_declare`)."""
    ny, nres, nds = int(p[BLOCK_PARAMS.ny]), int(p[BLOCK_PARAMS.nres]), int(p[BLOCK_PARAMS.nds])
    o = BLOCK_WORK.mem[0]
    xe = _k.sub(w, o + _M_X, o + _M_P)
    P = _k.sub(w, o + _M_P, o + _M_ISO).reshape((_NX, _NX))
    iso = _k.sub(w, o + _M_ISO, o + _M_ATT)
    att_prev = _k.sub(w, o + _M_ATT, o + _M_D)
    D = _k.sub(w, o + _M_D, o + _M_D + nres * nds).reshape((nres, nds))
    nbuf = _NX + 8 + ny + 2 * nres + 5
    buf = _k.sub(w, o + _M_BUF, o + _M_BUF + nbuf)
    prm = _seg(p, BLOCK_PARAMS.o_model, BLOCK_PARAMS.o_q)
    q = _seg(p, BLOCK_PARAMS.o_q, BLOCK_PARAMS.o_R)
    R = _seg(p, BLOCK_PARAMS.o_R, BLOCK_PARAMS.o_codes)
    codes = _seg(p, BLOCK_PARAMS.o_codes, BLOCK_PARAMS.o_dec)
    dp = _seg(p, BLOCK_PARAMS.o_dec, BLOCK_PARAMS.o_S)
    s_flat = _seg(p, BLOCK_PARAMS.o_S, BLOCK_PARAMS.o_act)
    S = s_flat.reshape((nres, s_flat.shape[0] // nres))
    col_act = _seg(p, BLOCK_PARAMS.o_act, BLOCK_PARAMS.o_loss)
    col_loss = _seg(p, BLOCK_PARAMS.o_loss, BLOCK_PARAMS.o_gate)
    gate = _seg(p, BLOCK_PARAMS.o_gate, BLOCK_PARAMS.o_set)
    st = _seg(p, BLOCK_PARAMS.o_set, BLOCK_PARAMS.o_init)
    d0 = _seg(p, BLOCK_PARAMS.o_init, BLOCK_PARAMS.o_end)
    cmd = _k.sub(u, 0, 3)
    meas = _k.sub(u, 3, 3 + ny)
    if w[BLOCK_WORK.k] < 0.5:  # the first tick: the prior, from the first measurement
        for i in range(_NX):
            xe[i] = 1.0 if 12 <= i < 15 else 0.0
            for j in range(_NX):
                P[i, j] = 0.0
            P[i, i] = d0[i]
        for j in range(ny):
            c = int(codes[j])
            if c < 6:
                xe[c] = meas[j]
                P[c, c] = R[j]
        iso[0], iso[1], iso[2], iso[3] = -1.0, 0.0, -1.0, 0.0
        for i in range(nres):
            for j in range(nds):
                D[i, j] = 0.0
    else:
        _ob.ekf_predict(xe, P, cmd, att_prev, prm, q)
    if p[BLOCK_PARAMS.attitude] > 0.5:
        att_prev[0], att_prev[1] = u[3 + ny], u[4 + ny]
    else:
        att_prev[0], att_prev[1] = 0.0, 0.0
    detector_declare(xe, P, D, iso, meas, prm, R, codes, dp, S, col_act, col_loss, gate, st, buf)
    base = _NX + 8 + ny + 2 * nres
    for i in range(4):
        y[i] = buf[base + 1 + i]


DETECTOR_BLOCK = register_block(
    "model_based_detector",
    output=detector_block_output,
    params=BLOCK_PARAMS,
    work=BLOCK_WORK,
    outputs=K_HAT + (DELTA_SIGNAL,),
    feedthrough=tuple(range(3, 3 + _MAX_MEAS + 2)),
    tick="k",
    fixed=tuple(f for f in BLOCK_PARAMS._fields if f != "table"),
)


def block_parameters(detector: ModelBasedDetector) -> NDArray[np.float64]:
    """The detector block's parameter vector (fields :data:`BLOCK_PARAMS`).

    Parameters
    ----------
    detector : ModelBasedDetector

    Returns
    -------
    ndarray
    """
    prm = detector.parameters()
    _, p0 = detector.observer.initial()
    parts = [
        ("o_model", prm["model"]),
        ("o_q", prm["q"]),
        ("o_R", prm["R"]),
        ("o_codes", prm["codes"]),
        ("o_dec", prm["decision"]),
        ("o_S", prm["S"].ravel()),
        ("o_act", prm["col_act"]),
        ("o_loss", prm["col_loss"]),
        ("o_gate", prm["gate"]),
        ("o_set", prm["settings"]),
        ("o_init", np.diag(p0).copy()),
    ]
    head = np.zeros(BLOCK_PARAMS.table)
    head[BLOCK_PARAMS.ny] = len(detector.observer.measure)
    head[BLOCK_PARAMS.nres] = prm["S"].shape[0]
    head[BLOCK_PARAMS.nds] = detector.decision.state_size
    head[BLOCK_PARAMS.attitude] = float(detector.observer.needs_attitude)
    pos = 0
    for name, a in parts:
        head[getattr(BLOCK_PARAMS, name)] = pos
        pos += a.size
    head[BLOCK_PARAMS.o_end] = pos
    return np.concatenate([head, *[a for _, a in parts]])


def model_based_detector(
    detector: ModelBasedDetector,
    *,
    measured: dict[str, str] | None = None,
    commands: tuple[str, str, str] = COMMANDS,
    name: str = "detector",
) -> ct.NonlinearIOSystem:
    """The model-based detector as a block of the loop (run it sampled, at the
    controller's ticks: :func:`auvblocks.blocks.sampling.sampled`).

    Parameters
    ----------
    detector : ModelBasedDetector
    measured : mapping of str to str, optional
        Observer signal -> the loop signal that carries its measurement (default: the
        signal of the same name, the exact state).
    commands : tuple of str
        The command signals (default ``u_f``, ``u_a``, ``u_y``).
    name : str
        Block name.

    Returns
    -------
    ct.NonlinearIOSystem
        Inputs the commands, the measured signals (and ``phi``, ``theta`` when the
        observer models the restoring forces); outputs ``k_hat_f``, ``k_hat_a``,
        ``k_hat_y``, ``delta``.
    """
    if not isinstance(detector, ModelBasedDetector):
        raise ParameterError(f"detector must be a ModelBasedDetector, got {shown(detector)}")
    if isinstance(detector.decision, Glr) and detector.decision.window > MAX_LOOP_WINDOW:
        raise ParameterError(
            f"Glr.window = {detector.decision.window} is above {MAX_LOOP_WINDOW}, the longest "
            "window a detector in the loop keeps"
        )
    measured = dict(measured or {})
    ins = [*commands]
    for s in detector.required_signals():
        ins.append(measured.get(s, s))
    return DETECTOR_BLOCK.system(block_parameters(detector), inputs=ins, name=name)
