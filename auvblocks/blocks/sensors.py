"""Sensors: what the vehicle's computer measures of the state, sample by sample.

Four sensors, each a frozen dataclass that validates itself:

* :class:`DepthSensor`: the depth ``z`` [m], measured as ``z_m``;
* :class:`ImuSensor`: the attitude ``phi theta psi`` [rad] and rates ``p q r`` [rad/s],
  measured as ``phi_m`` .. ``psi_m`` and ``p_m`` .. ``r_m``;
* :class:`DvlSensor`: the body velocities ``u v w`` [m/s], measured as ``u_m v_m w_m``;
* :class:`ThrusterFeedback`: the actuator outputs ``F_f F_a`` [N] and ``M_y`` [N m],
  measured as ``F_f_m F_a_m M_y_m``;

gathered in a :class:`SensorSuite` (``SensorSuite(depth=DepthSensor(), imu=...)``);
:data:`SENSOR_PRESETS` holds the cited preset ``"typical"`` (:func:`typical_sensors`).

**The measurement model.** A sensor samples at its own rate f [Hz], at the ticks
``t_j = j / f`` of an integer clock (j = 0, 1, ...). For each channel with true signal s,
the sample j is

    g_0 = sigma_gm N_gm(0),   g_j = phi g_(j-1) + sigma_gm sqrt(1 - phi^2) N_gm(j),
    phi = exp(-1 / (f T_gm))                     (first-order Gauss-Markov bias, exact)

    r_j = s(t_j) + b + g_j + sigma N_w(j)        (constant bias b, white noise sigma)

    m_j = q round((k r_j + o) / q)               (sensor faults k, o at t_j; step q)

with ``N_w``, ``N_gm`` standard normal draws of :mod:`auvblocks.model.random`, keyed by
``stream_key(seed, "sensor", <sensor>, <channel>, "white" | "gauss_markov")`` at the
counter j: a run is a pure function of its seed, and two controllers given one seed see
the same noise. ``round`` is round-half-to-even (``numpy.rint``); q = 0 is no
quantisation. A sensor fault that holds the channel (:class:`~auvblocks.faults.Stuck`,
:class:`~auvblocks.faults.Dropout`) replaces m_j by the previous sample m_(j-1) (by m_0
at j = 0) or by the held value. The delivered output at tick k is the sample of d ticks
earlier (the delay is ``d / f + tau``, tau < 1/f; before the first delivery, m_0):

    y_k = m_max(k - d, 0),

and a message lost at random (probability ``dropout`` per tick, drawn from
``(..., <sensor>, "message", "dropout")`` at counter k; never at k = 0) leaves the
previous output y_(k-1). In the loop y_k appears at ``t_k + tau`` and is held until
the next one (zero-order hold; :mod:`auvblocks.blocks.sampling`).

:func:`reference_measurements` is this model in plain numpy (the specification the
compiled kernel :func:`sensor_sample` is tested against).

**Sensor faults.** Each channel is a fault target (:func:`auvblocks.faults.
register_fault_target`) with the channels ``scale``, ``hold``, ``hold_value`` and
``offset``: ``"depth"``, ``"imu_phi"`` .. ``"imu_r"``, ``"dvl_u"`` .. ``"dvl_w"``,
``"thrusters_F_f"`` .. ``"thrusters_M_y"`` (:data:`SENSOR_TARGETS`). So
``Bias("depth", at=60.0, value=0.5)``, ``Drift("imu_theta", at=30.0, rate=1e-3)``,
``Stuck("dvl_w", at=40.0)``, ``Loss("depth", at=10.0, effectiveness=0.9)`` (a scale
error) and ``Dropout("dvl_u", windows=[(20, 25)])`` act on the sensor, evaluated at the
sample times; a fault on a sensor the suite lacks is refused.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field, fields
from typing import ClassVar

import control as ct
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._checks import real, shown
from ..exceptions import ParameterError
from ..model import kernels as _k
from ..model import random as _rng
from . import faults as _faults
from .faults import (
    CHANNELS,
    COMBINE_ADD,
    COMBINE_MAX,
    COMBINE_MIN,
    COMBINE_MULTIPLY,
    COMBINE_SET,
    HOLD_LAST,
    HOLD_VALUE,
    FaultTarget,
    register_fault_target,
    schedule_output,
)
from .registry import REST, register_block, view
from .registry import fields as block_fields
from .sampling import MAX_RATE, Sampling, sampled

__all__ = [
    "MAX_SENSOR_RATE",
    "MAX_DELAY_SAMPLES",
    "SENSOR_CHANNELS",
    "SENSOR_TARGETS",
    "SENSOR_PRESETS",
    "Noise",
    "Sensor",
    "DepthSensor",
    "ImuSensor",
    "DvlSensor",
    "ThrusterFeedback",
    "SensorSuite",
    "typical_sensors",
    "sensor_suite",
    "measured_name",
    "sensor_parameters",
    "sensor_sample",
    "reference_measurements",
    "sensors_table",
    "sensor_block",
    "sensor_blocks",
    "SENSOR_PARAMS",
    "SENSOR_WORK",
    "FEEDBACK_BANDWIDTH",
    "FEEDBACK_DAMPING",
    "MAX_FEEDBACK_BANDWIDTH",
    "MAX_FEEDBACK_DAMPING",
    "feedback_filter",
]

#: Highest sensor rate accepted [Hz]: the limit of a sampled block of the compiled loop
#: (:data:`auvblocks.blocks.sampling.MAX_RATE`; the integrator lands a step on every tick).
MAX_SENSOR_RATE = MAX_RATE

#: Longest delay, in samples of the sensor (the compiled block's buffer).
MAX_DELAY_SAMPLES = 50

#: Most channels a sensor may have (the IMU's six).
MAX_CHANNELS = 6

#: The fault channels a sensor channel carries (a subset of :data:`auvblocks.faults.CHANNELS`).
SENSOR_CHANNELS = ("scale", "hold", "hold_value", "offset")

_SENSOR_NAMES = ("depth", "imu", "dvl", "thrusters")


def measured_name(signal: str) -> str:
    """The name of a signal's measurement: ``z`` -> ``z_m``.

    Parameters
    ----------
    signal : str
        A true signal (``z``, ``theta``, ``F_f`` ...).

    Returns
    -------
    str
    """
    return f"{signal}_m"


# ------------------------------------------------------------------ noise
def _optional_positive(value, name: str) -> float | None:
    if value is None:
        return None
    return real(value, name, lo=0.0, lo_open=True)


@dataclass(frozen=True)
class Noise:
    """The errors of one sensor channel: white noise, biases, quantisation.

    Attributes
    ----------
    sigma : float
        Standard deviation of the white noise per sample [unit of the channel]; >= 0.
    bias : float
        Constant bias [unit].
    gm_sigma : float
        Stationary standard deviation of a first-order Gauss-Markov bias [unit]; >= 0
        (0: none). It starts in its stationary distribution.
    gm_time : float, optional
        Its correlation time [s], > 0; required when ``gm_sigma > 0``.
    resolution : float, optional
        Quantisation step [unit], > 0; or give ``bits`` and ``span``. None: none.
    bits : int, optional
        Bits of the converter (>= 1, <= 32), with ``span``: the step is
        ``span / 2**bits``.
    span : float, optional
        The converter's full range [unit], > 0 (with ``bits``).
    """

    sigma: float = 0.0
    bias: float = 0.0
    gm_sigma: float = 0.0
    gm_time: float | None = None
    resolution: float | None = None
    bits: int | None = None
    span: float | None = None

    def __post_init__(self):
        object.__setattr__(self, "sigma", real(self.sigma, "Noise.sigma", lo=0.0))
        object.__setattr__(self, "bias", real(self.bias, "Noise.bias"))
        object.__setattr__(self, "gm_sigma", real(self.gm_sigma, "Noise.gm_sigma", lo=0.0))
        object.__setattr__(self, "gm_time", _optional_positive(self.gm_time, "Noise.gm_time"))
        if self.gm_sigma > 0.0 and self.gm_time is None:
            raise ParameterError(
                f"Noise.gm_time (the Gauss-Markov correlation time [s]) is required with "
                f"gm_sigma = {self.gm_sigma} > 0"
            )
        res = _optional_positive(self.resolution, "Noise.resolution")
        object.__setattr__(self, "resolution", res)
        if self.bits is not None:
            if isinstance(self.bits, bool) or not isinstance(self.bits, (int, np.integer)):
                raise ParameterError(f"Noise.bits must be an int, got {shown(self.bits)}")
            if not 1 <= int(self.bits) <= 32:
                raise ParameterError(f"Noise.bits must be in [1, 32], got {int(self.bits)}")
            object.__setattr__(self, "bits", int(self.bits))
            if self.span is None:
                raise ParameterError("Noise.bits needs Noise.span (the converter's full range)")
            if res is not None:
                raise ParameterError("give Noise.resolution or Noise.bits (with span), not both")
        object.__setattr__(self, "span", _optional_positive(self.span, "Noise.span"))
        if self.span is not None and self.bits is None:
            raise ParameterError("Noise.span needs Noise.bits (the converter's resolution)")

    @property
    def quantum(self) -> float:
        """The quantisation step [unit]; 0 for none."""
        if self.resolution is not None:
            return self.resolution
        if self.bits is not None:
            return self.span / 2.0**self.bits
        return 0.0

    @property
    def ideal(self) -> bool:
        """True if the channel adds no error at all."""
        return (
            self.sigma == 0.0 and self.bias == 0.0 and self.gm_sigma == 0.0 and self.quantum == 0.0
        )


def _noise(value, name: str) -> Noise:
    if not isinstance(value, Noise):
        raise ParameterError(f"{name} must be a Noise, got {shown(value)}")
    return value


# ------------------------------------------------------------------ sensors
@dataclass(frozen=True)
class Sensor:
    """Base of the sensors: a rate, a delay and random message dropouts.

    Subclasses add their channels' :class:`Noise` fields and :meth:`channels`.

    Attributes
    ----------
    rate : float
        Sampling rate [Hz], in (0, :data:`MAX_SENSOR_RATE`].
    delay : float
        Transport delay [s], >= 0: ``d / rate + tau`` with d whole samples
        (0 <= d <= :data:`MAX_DELAY_SAMPLES`, :attr:`delay_samples`) and tau in
        [0, 1/rate) (:attr:`delay_fraction`): the sample taken at tick j is delivered
        at tick j + d and appears in the loop tau after that tick.
    dropout : float
        Probability that a tick's message is lost (the previous output is kept),
        in [0, 1).
    """

    rate: float
    delay: float = 0.0
    dropout: float = 0.0

    #: The sensor's name (its streams' and its fault targets' prefix).
    name: ClassVar[str] = ""
    #: (channel, true signal) pairs, in the order of its outputs.
    signals: ClassVar[tuple[tuple[str, str], ...]] = ()

    def __post_init__(self):
        kind = type(self).__name__
        rate = real(self.rate, f"{kind}.rate", lo=0.0, lo_open=True)
        if rate > MAX_SENSOR_RATE:
            raise ParameterError(
                f"{kind}.rate must be <= {MAX_SENSOR_RATE:g} Hz (the integrator lands a step "
                f"on every sample), got {rate:g} Hz"
            )
        object.__setattr__(self, "rate", rate)
        delay = real(self.delay, f"{kind}.delay", lo=0.0)
        if _whole_samples(delay, rate) > MAX_DELAY_SAMPLES:
            raise ParameterError(
                f"{kind}.delay must be under {MAX_DELAY_SAMPLES + 1} samples "
                f"({(MAX_DELAY_SAMPLES + 1) / rate:g} s at {rate:g} Hz), got {delay:g} s"
            )
        object.__setattr__(self, "delay", delay)
        p = real(self.dropout, f"{kind}.dropout", lo=0.0)
        if p >= 1.0:
            raise ParameterError(f"{kind}.dropout must be a probability in [0, 1), got {p}")
        object.__setattr__(self, "dropout", p)
        for f in fields(self):
            if f.name not in ("rate", "delay", "dropout"):
                _noise(getattr(self, f.name), f"{kind}.{f.name}")

    @property
    def delay_samples(self) -> int:
        """The whole samples d of the delay."""
        return _whole_samples(self.delay, self.rate)

    @property
    def delay_fraction(self) -> float:
        """The rest tau of the delay, in [0, 1/rate) [s]."""
        return max(self.delay - self.delay_samples / self.rate, 0.0)

    def noises(self) -> tuple[Noise, ...]:
        """The :class:`Noise` of each channel, in the order of :attr:`signals`.

        Returns
        -------
        tuple of Noise
        """
        raise NotImplementedError

    def channels(self) -> tuple[tuple[str, str, Noise], ...]:
        """(channel, true signal, noise) of each channel.

        Returns
        -------
        tuple of (str, str, Noise)
        """
        return tuple((c, s, n) for (c, s), n in zip(self.signals, self.noises(), strict=True))

    def targets(self) -> tuple[str, ...]:
        """The fault targets of its channels (``"depth"``, ``"imu_theta"`` ...).

        Returns
        -------
        tuple of str
        """
        return tuple(_target_name(self.name, c) for c, _ in self.signals)


def _whole_samples(delay: float, rate: float) -> int:
    """Whole samples in a delay (a delay within 1e-9 of a multiple of 1/rate is one)."""
    return math.floor(delay * rate + 1e-9)


def _target_name(sensor: str, channel: str) -> str:
    return sensor if sensor == "depth" else f"{sensor}_{channel}"


@dataclass(frozen=True)
class DepthSensor(Sensor):
    """A pressure (depth) sensor measuring z [m].

    Attributes
    ----------
    rate, delay, dropout : float
        See :class:`Sensor`; default 20 Hz, no delay, no dropouts.
    noise : Noise
        The depth channel's errors [m].
    """

    rate: float = 20.0
    noise: Noise = field(default_factory=Noise)

    name: ClassVar[str] = "depth"
    signals: ClassVar[tuple[tuple[str, str], ...]] = (("z", "z"),)

    def noises(self) -> tuple[Noise, ...]:
        """The depth channel's noise.

        Returns
        -------
        tuple of Noise
        """
        return (self.noise,)


@dataclass(frozen=True)
class ImuSensor(Sensor):
    """An IMU/AHRS measuring the attitude phi, theta, psi [rad] and rates p, q, r [rad/s].

    Attributes
    ----------
    rate, delay, dropout : float
        See :class:`Sensor`; default 200 Hz.
    roll_pitch : Noise
        Errors of phi and theta [rad].
    yaw : Noise
        Errors of psi [rad].
    gyro : Noise
        Errors of p, q, r [rad/s].
    """

    rate: float = 200.0
    roll_pitch: Noise = field(default_factory=Noise)
    yaw: Noise = field(default_factory=Noise)
    gyro: Noise = field(default_factory=Noise)

    name: ClassVar[str] = "imu"
    signals: ClassVar[tuple[tuple[str, str], ...]] = tuple(
        (s, s) for s in ("phi", "theta", "psi", "p", "q", "r")
    )

    def noises(self) -> tuple[Noise, ...]:
        """The six channels' noises.

        Returns
        -------
        tuple of Noise
        """
        return (self.roll_pitch, self.roll_pitch, self.yaw, self.gyro, self.gyro, self.gyro)


@dataclass(frozen=True)
class DvlSensor(Sensor):
    """A Doppler velocity log measuring u, v, w [m/s] (bottom lock).

    Attributes
    ----------
    rate, delay, dropout : float
        See :class:`Sensor`; default 8 Hz.
    horizontal : Noise
        Errors of u and v [m/s].
    vertical : Noise
        Errors of w [m/s].
    """

    rate: float = 8.0
    horizontal: Noise = field(default_factory=Noise)
    vertical: Noise = field(default_factory=Noise)

    name: ClassVar[str] = "dvl"
    signals: ClassVar[tuple[tuple[str, str], ...]] = (("u", "u"), ("v", "v"), ("w", "w"))

    def noises(self) -> tuple[Noise, ...]:
        """The three channels' noises.

        Returns
        -------
        tuple of Noise
        """
        return (self.horizontal, self.horizontal, self.vertical)


@dataclass(frozen=True)
class ThrusterFeedback(Sensor):
    """Feedback of the actuators' outputs F_f, F_a [N] and M_y [N m].

    Attributes
    ----------
    rate, delay, dropout : float
        See :class:`Sensor`; default 50 Hz.
    force : Noise
        Errors of F_f and F_a [N].
    moment : Noise
        Errors of M_y [N m].
    """

    rate: float = 50.0
    force: Noise = field(default_factory=Noise)
    moment: Noise = field(default_factory=Noise)

    name: ClassVar[str] = "thrusters"
    signals: ClassVar[tuple[tuple[str, str], ...]] = (
        ("F_f", "F_f"),
        ("F_a", "F_a"),
        ("M_y", "M_y"),
    )

    def noises(self) -> tuple[Noise, ...]:
        """The three channels' noises.

        Returns
        -------
        tuple of Noise
        """
        return (self.force, self.force, self.moment)


_SENSOR_CLASSES = {
    "depth": DepthSensor,
    "imu": ImuSensor,
    "dvl": DvlSensor,
    "thrusters": ThrusterFeedback,
}


@dataclass(frozen=True)
class SensorSuite:
    """The sensors of a loop; a channel without a sensor is measured exactly.

    Attributes
    ----------
    depth : DepthSensor, optional
    imu : ImuSensor, optional
    dvl : DvlSensor, optional
    thrusters : ThrusterFeedback, optional
        None: that sensor is absent (the controller reads the true signal).
    """

    depth: DepthSensor | None = None
    imu: ImuSensor | None = None
    dvl: DvlSensor | None = None
    thrusters: ThrusterFeedback | None = None

    def __post_init__(self):
        for name, cls in _SENSOR_CLASSES.items():
            value = getattr(self, name)
            if value is not None and not isinstance(value, cls):
                raise ParameterError(
                    f"SensorSuite.{name} must be a {cls.__name__} or None, got {shown(value)}"
                )

    def sensors(self) -> tuple[Sensor, ...]:
        """The sensors present, in the order depth, imu, dvl, thrusters.

        Returns
        -------
        tuple of Sensor
        """
        return tuple(s for s in (self.depth, self.imu, self.dvl, self.thrusters) if s is not None)

    def targets(self) -> tuple[str, ...]:
        """The fault targets of every channel present.

        Returns
        -------
        tuple of str
        """
        return tuple(t for s in self.sensors() for t in s.targets())

    def measured(self) -> dict[str, str]:
        """True signal -> measured signal, for every channel present.

        Returns
        -------
        dict of str to str
        """
        return {sig: measured_name(sig) for s in self.sensors() for _, sig in s.signals}

    def noise_variances(self, sample_time: float | None = None) -> dict[str, float]:
        """The variance of each measured signal's error, for an estimator's R.

        Per channel: the white noise's ``sigma**2`` plus the quantisation's
        ``quantum**2 / 12``. Biases (constant or Gauss-Markov) are not in it: they are
        slow, not white, and a filter that took them as white noise would be told the
        wrong thing. An estimator that ticks faster than the sensor reads each sample
        ``ceil(sensor period / sample_time)`` times; the variance is multiplied by that
        count, so the repeated copies carry together the information of one sample
        rather than that of independent ones.

        Parameters
        ----------
        sample_time : float, optional
            The estimator's tick period [s] (> 0); None: no repetition correction.

        Returns
        -------
        dict of str to float
            True signal (``u``, ``theta``, ``F_a`` ...) -> variance [unit^2]; only
            channels with a nonzero variance.
        """
        if sample_time is not None:
            sample_time = real(sample_time, "sample_time", lo=0.0, lo_open=True)
        out: dict[str, float] = {}
        for sensor in self.sensors():
            repeat = 1.0
            if sample_time is not None:
                repeat = max(1.0, math.ceil(1.0 / (sensor.rate * sample_time) - 1e-9))
            for _, signal, noise in sensor.channels():
                var = noise.sigma**2 + noise.quantum**2 / 12.0
                if var > 0.0:
                    out[signal] = repeat * var
        return out

    def check_faults(self, faults: Iterable[_faults.Fault]) -> None:
        """Refuse a sensor fault on a channel this suite does not have.

        Parameters
        ----------
        faults : iterable of Fault
            The loop's faults.

        Raises
        ------
        ParameterError
            Naming the fault and the sensors present.
        """
        have = set(self.targets())
        for f in faults:
            if f.target in SENSOR_TARGETS and f.target not in have:
                raise ParameterError(
                    f"fault {_faults.fault_spec(f)} acts on sensor channel {f.target!r}, "
                    f"which the sensor suite lacks (sensors: "
                    f"{', '.join(s.name for s in self.sensors()) or 'none'})"
                )


# ------------------------------------------------------------------ preset
def typical_sensors() -> SensorSuite:
    """The preset suite ``"typical"``, with published or simulator figures.

    The sources, per figure (the Sensors page of the docs has the table):

    * depth: TE Connectivity MS5837-30BA pressure sensor (the Blue Robotics Bar30):
      0-30 bar, "resolution" (RMS noise) 0.2 mbar at the highest oversampling, which is
      about 2 mm of sea water; compensated output in steps of 0.25 mbar (2.5 mm); a
      conversion takes about 18 ms at that oversampling, hence 20 Hz here.
    * IMU/AHRS: rates from the HoloOcean simulator's IMU example (200 Hz, angular
      velocity sigma 0.00123 rad/s); attitude from the Xsens MTi-300 AHRS user manual
      (roll/pitch 0.3 deg RMS dynamic, yaw 1.0 deg).
    * DVL: the HoloOcean DVL example (20 Hz, per-beam sigma 0.02626 m/s), mapped to
      the vehicle's axes for a four-beam Janus array at 30 deg from the vertical (the
      Teledyne RDI layout): sigma_u = sigma_v = sigma_beam / (sqrt(2) sin 30 deg),
      sigma_w = sigma_beam / (2 cos 30 deg); output in mm/s.
    * thruster feedback: no datasheet; an assumption of 1 % of the 50 N limit at
      50 Hz (a motor controller's speed report turned into force).

    Returns
    -------
    SensorSuite
    """
    beam = 0.02626  # [m/s] per beam
    tilt = math.radians(30.0)
    deg = math.pi / 180.0
    return SensorSuite(
        depth=DepthSensor(
            rate=20.0, noise=Noise(sigma=0.002, resolution=0.25e2 / (1025.0 * 9.80665))
        ),
        imu=ImuSensor(
            rate=200.0,
            roll_pitch=Noise(sigma=0.3 * deg),
            yaw=Noise(sigma=1.0 * deg),
            gyro=Noise(sigma=0.00123),
        ),
        dvl=DvlSensor(
            rate=20.0,
            horizontal=Noise(sigma=beam / (math.sqrt(2.0) * math.sin(tilt)), resolution=1e-3),
            vertical=Noise(sigma=beam / (2.0 * math.cos(tilt)), resolution=1e-3),
        ),
        thrusters=ThrusterFeedback(rate=50.0, force=Noise(sigma=0.5), moment=Noise(sigma=0.5)),
    )


#: Name -> the preset suite's factory (``Scenario(sensors="typical")``).
SENSOR_PRESETS = {"typical": typical_sensors}


def sensor_suite(value: object, name: str = "sensors") -> SensorSuite | None:
    """A loop's sensors from None, a preset's name or a :class:`SensorSuite`.

    Parameters
    ----------
    value : None, str or SensorSuite
        None: exact measurements (today's loop); a key of :data:`SENSOR_PRESETS`.
    name : str
        The parameter's name in messages.

    Returns
    -------
    SensorSuite or None
        None also for a suite without any sensor.
    """
    if value is None:
        return None
    if isinstance(value, str):
        if value not in SENSOR_PRESETS:
            raise ParameterError(
                f"{name} must be None (the command line's 'none': exact measurements), a "
                f"SensorSuite or a preset: {', '.join(repr(k) for k in SENSOR_PRESETS)} "
                f"(lower case), got {value!r}"
            )
        return SENSOR_PRESETS[value]()
    if not isinstance(value, SensorSuite):
        raise ParameterError(
            f"{name} must be None, a SensorSuite or one of "
            f"{', '.join(repr(k) for k in SENSOR_PRESETS)}, got {shown(value)}"
        )
    return value if value.sensors() else None


# ------------------------------------------------------------------ fault targets
#: The sensor channels' fault targets, by name.
SENSOR_TARGETS: dict[str, FaultTarget] = {}

for _name, _cls in _SENSOR_CLASSES.items():
    for _channel, _ in _cls.signals:
        _t = _target_name(_name, _channel)
        SENSOR_TARGETS[_t] = register_fault_target(
            FaultTarget(_t, tuple((c, f"{_t}:{c}") for c in SENSOR_CHANNELS), None, kind="sensor")
        )


def _fault_records(sensor: Sensor, faults) -> list[tuple[int, float, float, float, float, float]]:
    """The records of the faults on ``sensor``'s channels, indexed into its 4 n outputs."""
    outputs = [s for t in sensor.targets() for _, s in SENSOR_TARGETS[t].signals]
    mine = set(sensor.targets())
    return [r for f in faults if f.target in mine for r in f.records(outputs)]


# ------------------------------------------------------------------ parameters
# Per channel: sigma, bias, gm_sigma, gm_phi, gm_drive, quantum and the two keys in
# 32-bit halves (a 64-bit key does not fit a float64 exactly; two halves do).
_CH = 10
_SIGMA, _BIAS, _GMS, _PHI, _DRIVE, _Q, _WHI, _WLO, _GHI, _GLO = range(_CH)


def _halves(key: int) -> tuple[float, float]:
    return float(key >> 32), float(key & 0xFFFFFFFF)


def sensor_parameters(
    sensor: Sensor, *, seed: int | None, faults: Iterable[_faults.Fault] = ()
) -> NDArray[np.float64]:
    """The packed parameters of one sensor's compiled sampling (:func:`sensor_sample`).

    Parameters
    ----------
    sensor : Sensor
        The sensor.
    seed : int or None
        The run's seed (None: 0).
    faults : iterable of Fault
        The loop's faults; those on this sensor's channels are kept.

    Returns
    -------
    (n,) array
        ``[n, rate, d, dropout, drop_hi, drop_lo, faults_at]``, then 10 entries per
        channel, then the fault table ``[4 n, neutral values, records]`` of
        :func:`auvblocks.faults.schedule_output`.
    """
    if not isinstance(sensor, Sensor):
        raise ParameterError(f"sensor must be a Sensor, got {shown(sensor)}")
    seed = 0 if seed is None else _rng.check_seed(seed)
    chans = sensor.channels()
    n = len(chans)
    drop = _halves(_rng.stream_key(seed, "sensor", sensor.name, "message", "dropout"))
    head = [float(n), sensor.rate, float(sensor.delay_samples), sensor.dropout, *drop, 0.0]
    table = []
    dt = 1.0 / sensor.rate
    for channel, _, noise in chans:
        if noise.gm_sigma > 0.0:
            phi = math.exp(-dt / noise.gm_time)
            drive = noise.gm_sigma * math.sqrt(-math.expm1(-2.0 * dt / noise.gm_time))
        else:
            phi, drive = 0.0, 0.0
        white = _halves(_rng.stream_key(seed, "sensor", sensor.name, channel, "white"))
        gm = _halves(_rng.stream_key(seed, "sensor", sensor.name, channel, "gauss_markov"))
        table += [noise.sigma, noise.bias, noise.gm_sigma, phi, drive, noise.quantum, *white, *gm]
    head[6] = float(len(head) + len(table))
    neutral = [CHANNELS[c].neutral for _ in range(n) for c in SENSOR_CHANNELS]
    recs = _fault_records(sensor, faults)
    ftab = [float(4 * n), *neutral, *(float(v) for r in recs for v in r)]
    return np.array(head + table + ftab, dtype=float)


_HEAD = 7
#: Work layout: per channel (MAX_CHANNELS each) the Gauss-Markov state, the last sample,
#: the last output, the 4 fault signals; then the delay ring (MAX_DELAY_SAMPLES + 1 rows).
_W_GM = 0
_W_LAST = MAX_CHANNELS
_W_OUT = 2 * MAX_CHANNELS
_W_FAULT = 3 * MAX_CHANNELS
_W_RING = 7 * MAX_CHANNELS
SENSOR_WORK_SIZE = _W_RING + (MAX_DELAY_SAMPLES + 1) * MAX_CHANNELS


@_k.jit
def _key(hi, lo):
    return (np.uint64(hi) << np.uint64(32)) | np.uint64(lo)


@_k.jit
def sensor_sample(
    k: int,
    truth: NDArray[np.float64],
    p: NDArray[np.float64],
    w: NDArray[np.float64],
    y: NDArray[np.float64],
) -> None:
    """One tick k of a sensor: sample the true values, deliver the output y.

    Parameters
    ----------
    k : int
        The sensor's tick index (>= 0); ticks must come in order 0, 1, 2, ...
    truth : (n,) array
        The true signals at t_k = k / rate.
    p : array
        :func:`sensor_parameters`.
    w : (SENSOR_WORK_SIZE,) array
        The sensor's memory (zeros before tick 0; updated in place).
    y : (n,) array
        The output at tick k (written).
    """
    n = int(p[0])
    rate = p[1]
    d = int(p[2])
    ftab = int(p[6])
    t = k / rate
    fs = _k.sub(w, _W_FAULT, _W_FAULT + 4 * n)
    schedule_output(t, w[0:0], w[0:0], _k.sub(p, ftab, p.shape[0]), w[0:0], fs)
    ring = (k % (MAX_DELAY_SAMPLES + 1)) * MAX_CHANNELS + _W_RING
    for i in range(n):
        c = _HEAD + _CH * i
        gm = 0.0
        if p[c + _GMS] > 0.0:
            gkey = _key(p[c + _GHI], p[c + _GLO])
            if k == 0:
                gm = p[c + _GMS] * _rng.normal(gkey, 0)
            else:
                gm = p[c + _PHI] * w[_W_GM + i] + p[c + _DRIVE] * _rng.normal(gkey, k)
            w[_W_GM + i] = gm
        r = truth[i] + p[c + _BIAS] + gm
        if p[c + _SIGMA] > 0.0:
            r += p[c + _SIGMA] * _rng.normal(_key(p[c + _WHI], p[c + _WLO]), k)
        hold = fs[4 * i + 1]
        if hold == HOLD_VALUE:
            m = fs[4 * i + 2]
        elif hold == HOLD_LAST and k > 0:
            m = w[_W_LAST + i]
        else:
            m = fs[4 * i] * r + fs[4 * i + 3]
            q = p[c + _Q]
            if q > 0.0:
                m = q * np.rint(m / q)
        w[_W_LAST + i] = m
        w[ring + i] = m
    lost = False
    if k > 0 and p[3] > 0.0:
        lost = _rng.uniform(_key(p[4], p[5]), k) < p[3]
    src = (max(k - d, 0) % (MAX_DELAY_SAMPLES + 1)) * MAX_CHANNELS + _W_RING
    for i in range(n):
        if not lost:
            w[_W_OUT + i] = w[src + i]
        y[i] = w[_W_OUT + i]


# ------------------------------------------------------------------ reference
def reference_measurements(
    sensor: Sensor,
    truth: ArrayLike,
    *,
    seed: int | None = None,
    faults: Iterable[_faults.Fault] = (),
) -> NDArray[np.float64]:
    """The measurement model in plain numpy: the outputs at ticks 0 .. K-1.

    The specification of :func:`sensor_sample` (the module docstring gives the
    equations), written independently of it: vectorised over the ticks where the
    model allows, loops only for the Gauss-Markov recursion and the holds.

    Parameters
    ----------
    sensor : Sensor
        The sensor.
    truth : (K, n) array_like
        The true signals at the ticks t_k = k / rate, one column per channel.
    seed : int, optional
        The run's seed (None: 0).
    faults : iterable of Fault
        Faults; those on this sensor's channels act.

    Returns
    -------
    (K, n) array
        The delivered outputs y_k.
    """
    if not isinstance(sensor, Sensor):
        raise ParameterError(f"sensor must be a Sensor, got {shown(sensor)}")
    seed = 0 if seed is None else _rng.check_seed(seed)
    chans = sensor.channels()
    s = np.asarray(truth, dtype=float)
    if s.ndim != 2 or s.shape[1] != len(chans):
        raise ParameterError(f"truth must have shape (K, {len(chans)}), got {s.shape}")
    K = s.shape[0]
    ks = np.arange(K)
    t = ks / sensor.rate
    dt = 1.0 / sensor.rate
    # the fault signals at each tick, channel by channel, from the faults' own effects
    outputs = [sig for tname in sensor.targets() for _, sig in SENSOR_TARGETS[tname].signals]
    fsig = np.array([[CHANNELS[c].neutral for c in SENSOR_CHANNELS] * len(chans)] * K, dtype=float)
    for j, a, b, combine, v, rate in _fault_records(sensor, faults):
        on = (t >= a) & (t < b)
        val = v + rate * (t - a) if rate != 0.0 else np.full(K, v)
        col = fsig[:, j]
        if combine == COMBINE_MULTIPLY:
            col[on] *= val[on]
        elif combine == COMBINE_ADD:
            col[on] += val[on]
        elif combine == COMBINE_MAX:
            col[on] = np.maximum(col[on], val[on])
        elif combine == COMBINE_SET:
            col[on] = val[on]
        elif combine == COMBINE_MIN:
            col[on] = np.minimum(col[on], val[on])
    del outputs
    m = np.empty((K, len(chans)))
    for i, (channel, _, noise) in enumerate(chans):
        r = s[:, i] + noise.bias
        if noise.gm_sigma > 0.0:
            z = _rng.normals(
                _rng.stream_key(seed, "sensor", sensor.name, channel, "gauss_markov"), ks
            )
            phi = math.exp(-dt / noise.gm_time)
            drive = noise.gm_sigma * math.sqrt(-math.expm1(-2.0 * dt / noise.gm_time))
            g = np.empty(K)
            for k in range(K):
                g[k] = noise.gm_sigma * z[0] if k == 0 else phi * g[k - 1] + drive * z[k]
            r = r + g
        if noise.sigma > 0.0:
            z = _rng.normals(_rng.stream_key(seed, "sensor", sensor.name, channel, "white"), ks)
            r = r + noise.sigma * z
        scale, hold, value, offset = (fsig[:, 4 * i + c] for c in range(4))
        free = scale * r + offset
        if noise.quantum > 0.0:
            free = noise.quantum * np.rint(free / noise.quantum)
        for k in range(K):
            if hold[k] == HOLD_VALUE:
                m[k, i] = value[k]
            elif hold[k] == HOLD_LAST and k > 0:
                m[k, i] = m[k - 1, i]
            else:
                m[k, i] = free[k]
    delivered = m[np.maximum(ks - sensor.delay_samples, 0)]
    if sensor.dropout > 0.0:
        key = _rng.stream_key(seed, "sensor", sensor.name, "message", "dropout")
        lost = _rng.uniforms(key, ks) < sensor.dropout
        lost[0] = False
        for k in range(1, K):
            if lost[k]:
                delivered[k] = delivered[k - 1]
    return delivered


# ------------------------------------------------------------------ docs
def sensors_table(suite: SensorSuite | None = None) -> str:
    """A Markdown table of a suite's figures (default the ``"typical"`` preset).

    Parameters
    ----------
    suite : SensorSuite, optional
        The suite.

    Returns
    -------
    str
    """
    suite = typical_sensors() if suite is None else suite
    if not isinstance(suite, SensorSuite):
        raise ParameterError(f"suite must be a SensorSuite, got {shown(suite)}")
    lines = [
        "| sensor | channel | rate [Hz] | delay [s] | dropout | sigma | bias "
        "| GM sigma, time | step |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for s in suite.sensors():
        for channel, _, n in s.channels():
            gm = f"{n.gm_sigma:.3g}, {n.gm_time:g} s" if n.gm_sigma > 0 else "-"
            lines.append(
                f"| {s.name} | {channel} | {s.rate:g} | {s.delay:g} | {s.dropout:g} | "
                f"{n.sigma:.3g} | {n.bias:.3g} | {gm} | {n.quantum:.3g} |"
            )
    return "\n".join(lines)


# ------------------------------------------------------------------ the block
#: The sensor block's parameters: the head of :func:`sensor_parameters` and its table.
SENSOR_PARAMS = block_fields(
    channels=1, rate=1, delay=1, dropout=1, drop_hi=1, drop_lo=1, faults_at=1, table=REST
)
#: Its work: the tick index the loop writes before each tick, the tick already done
#: (plus one: a repeated call at one tick changes nothing) and the sensor's memory.
SENSOR_WORK = block_fields(k=1, done=1, memory=SENSOR_WORK_SIZE)


@_k.jit
def sensor_output(t, x, u, p, w, y):
    """The sensor's outputs at its tick k (work field ``k``): :func:`sensor_sample`."""
    k = int(w[SENSOR_WORK.k])
    memory = view(w, SENSOR_WORK.memory)
    if w[SENSOR_WORK.done] == k + 1.0:
        for i in range(y.shape[0]):
            y[i] = memory[_W_OUT + i]
        return
    sensor_sample(k, u, p, memory, y)
    w[SENSOR_WORK.done] = k + 1.0


SENSOR = register_block(
    "sensor",
    output=sensor_output,
    params=SENSOR_PARAMS,
    work=SENSOR_WORK,
    feedthrough=True,
    tick="k",
    fixed=SENSOR_PARAMS._fields,
)


def sensor_block(
    sensor: Sensor, *, seed: int | None = None, faults: Iterable[_faults.Fault] = ()
) -> ct.NonlinearIOSystem:
    """A sensor as a sampled block of the loop: true signals in, measurements out.

    Parameters
    ----------
    sensor : Sensor
        The sensor (its rate is the block's).
    seed : int, optional
        The run's seed (None: 0).
    faults : iterable of Fault
        The loop's faults; those on this sensor's channels act.

    Returns
    -------
    ct.NonlinearIOSystem
        Named ``sensor_<name>`` (``sensor_depth`` ...), sampled at ``sensor.rate``
        (:func:`auvblocks.blocks.sampling.sampled`): inputs the true signals (``z``;
        ``phi .. r``; ``u v w``; ``F_f F_a M_y``), outputs their measurements
        (:func:`measured_name`: ``z_m`` ...), no states. Its outputs change only at its
        ticks; the compiled loop runs it (python-control's interconnect, which runs
        every block continuously, cannot).
    """
    p = sensor_parameters(sensor, seed=seed, faults=faults)
    true = [sig for _, sig in sensor.signals]
    block = SENSOR.system(
        p, name=f"sensor_{sensor.name}", inputs=true, outputs=[measured_name(s) for s in true]
    )
    return sampled(block, Sampling(sensor.rate, delay=sensor.delay_fraction))


def sensor_blocks(
    suite: SensorSuite, *, seed: int | None = None, faults: Iterable[_faults.Fault] = ()
) -> dict[str, ct.NonlinearIOSystem]:
    """The blocks of a suite's sensors, by name (:func:`sensor_block`).

    Parameters
    ----------
    suite : SensorSuite
        The sensors.
    seed : int, optional
        The run's seed (None: 0).
    faults : iterable of Fault
        The loop's faults.

    Returns
    -------
    dict of str to ct.NonlinearIOSystem
    """
    if not isinstance(suite, SensorSuite):
        raise ParameterError(f"suite must be a SensorSuite, got {shown(suite)}")
    faults = tuple(faults)
    suite.check_faults(faults)
    out = {}
    for s in suite.sensors():
        b = sensor_block(s, seed=seed, faults=faults)
        out[b.name] = b
    return out


# ------------------------------------------------------------------ feedback filter
#: Default natural frequency w [rad/s] of the thruster-feedback filter: five times the
#: thrusters' faster lag pole (Table 2: 0.0125 s^2 + 0.3 s + 1 has poles at 4 and
#: 20 rad/s), well under the Nyquist frequency of the preset's 50 Hz feedback (157 rad/s).
FEEDBACK_BANDWIDTH = 20.0
#: Default damping ratio zeta of the filter (Butterworth: no resonance peak).
FEEDBACK_DAMPING = math.sqrt(0.5)
#: Largest natural frequency accepted [rad/s]: pi times the largest rate of a sampled
#: block (:data:`MAX_RATE`), the Nyquist frequency of the fastest feedback.
MAX_FEEDBACK_BANDWIDTH = math.pi * MAX_RATE
#: Largest damping ratio accepted.
MAX_FEEDBACK_DAMPING = 10.0

#: The filter's parameters: natural frequency and damping ratio.
FEEDBACK_FILTER_PARAMS = block_fields(omega=1, zeta=1)

#: The actuator outputs the filter estimates, and their measured and estimated names.
_FILTERED = ("F_f", "F_a", "M_y")


@_k.jit
def feedback_filter_output(t, x, u, p, w, y):
    """(F_hat, F_dot_hat) of the three channels: the filter's states."""
    for i in range(6):
        y[i] = x[i]


@_k.jit
def feedback_filter_update(t, x, u, p, w, dx):
    """F_hat'' = w^2 (F_m - F_hat) - 2 zeta w F_hat', per channel."""
    om = p[FEEDBACK_FILTER_PARAMS.omega]
    ze = p[FEEDBACK_FILTER_PARAMS.zeta]
    for i in range(3):
        dx[i] = x[3 + i]
        dx[3 + i] = om * om * (u[i] - x[i]) - 2.0 * ze * om * x[3 + i]


FEEDBACK_FILTER = register_block(
    "feedback_filter",
    output=feedback_filter_output,
    update=feedback_filter_update,
    params=FEEDBACK_FILTER_PARAMS,
    states=(*(f"{s}_hat" for s in _FILTERED), *(f"{s}_dot_hat" for s in _FILTERED)),
    feedthrough=False,
)


def feedback_filter(
    bandwidth: float = FEEDBACK_BANDWIDTH,
    damping: float = FEEDBACK_DAMPING,
    *,
    name: str = "feedback_filter",
) -> ct.NonlinearIOSystem:
    """The state-variable filter on the measured thruster feedback.

    What the saturation-aware law reads as F and F_dot with
    ``actuator_feedback="measured"``: per channel the second-order low-pass

        F_hat'' = w^2 (F_m - F_hat) - 2 zeta w F_hat',

    whose two states are the estimates F_hat and F_dot_hat = F_hat' (unit DC gain: a
    constant F_m is reproduced with zero rate). It runs continuously on the held
    measurement, so between the sensor's samples its rate estimate decays instead of
    being the finite difference of two noisy samples.

    Parameters
    ----------
    bandwidth : float
        Natural frequency w [rad/s], in (0, :data:`MAX_FEEDBACK_BANDWIDTH`].
    damping : float
        Damping ratio zeta, in (0, :data:`MAX_FEEDBACK_DAMPING`].
    name : str
        Block name.

    Returns
    -------
    ct.NonlinearIOSystem
        Inputs ``F_f_m F_a_m M_y_m``; outputs ``F_f_hat F_a_hat M_y_hat`` then
        ``F_f_dot_hat F_a_dot_hat M_y_dot_hat``; six states (the same names, the
        block's prefix added by the diagram), starting from zero like the actuators.
    """
    omega = real(bandwidth, "feedback_bandwidth", lo=0.0, lo_open=True, hi=MAX_FEEDBACK_BANDWIDTH)
    zeta = real(damping, "feedback_damping", lo=0.0, lo_open=True, hi=MAX_FEEDBACK_DAMPING)
    return FEEDBACK_FILTER.system(
        {"omega": omega, "zeta": zeta},
        inputs=[measured_name(s) for s in _FILTERED],
        outputs=[*(f"{s}_hat" for s in _FILTERED), *(f"{s}_dot_hat" for s in _FILTERED)],
        name=name,
    )
