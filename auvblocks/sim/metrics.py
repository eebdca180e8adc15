"""The paper's tracking metrics (Section 5.2): settling times, peaks and RMS errors."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ..exceptions import ParameterError

__all__ = [
    "DEPTH_BAND_M",
    "PITCH_BAND_DEG",
    "PaperMetrics",
    "settling_time",
    "rms",
    "peak_abs",
    "paper_metrics",
    "signal",
]

#: Settling bands of Section 5.2.
DEPTH_BAND_M = 0.3
PITCH_BAND_DEG = 0.5


def signal(response, name: str) -> np.ndarray:
    """One named output of a TimeResponseData as a 1-D array."""
    labels = list(response.output_labels)
    if name not in labels:
        raise ParameterError(f"response has no output {name!r}; it has {labels}")
    return np.asarray(response.outputs)[labels.index(name)]


def settling_time(t, e, band: float) -> float | None:
    """The last instant |e| is outside ``band``, linearly interpolated.

    Returns 0.0 if |e| never leaves the band and None if it is outside at the end.
    """
    t = np.asarray(t, dtype=float)
    a = np.abs(np.asarray(e, dtype=float))
    if t.shape != a.shape or t.ndim != 1 or t.size < 2:
        raise ParameterError(f"t and e must be 1-D of equal length >= 2, got {t.shape}, {a.shape}")
    if not band > 0:
        raise ParameterError(f"band must be > 0, got {band}")
    outside = a > band
    if outside[-1]:
        return None
    if not outside.any():
        return 0.0
    k = int(np.nonzero(outside)[0][-1])  # last sample outside; k + 1 is inside
    if t[k + 1] == t[k]:
        return float(t[k])
    frac = (a[k] - band) / (a[k] - a[k + 1])
    return float(t[k] + frac * (t[k + 1] - t[k]))


def rms(t, e, t0: float | None = None, t1: float | None = None) -> float:
    """Time-weighted RMS of e over [t0, t1] (trapezoidal)."""
    t = np.asarray(t, dtype=float)
    e = np.asarray(e, dtype=float)
    t0 = t[0] if t0 is None else t0
    t1 = t[-1] if t1 is None else t1
    m = (t >= t0) & (t <= t1)
    span = t[m][-1] - t[m][0]
    if span <= 0:
        raise ParameterError(f"rms needs a window of positive length, got [{t0}, {t1}]")
    return float(math.sqrt(np.trapezoid(e[m] ** 2, t[m]) / span))


def peak_abs(t, e, t0: float, t1: float, *, closed: bool = True) -> float | None:
    """max |e| over [t0, t1] (or [t0, t1) with closed=False); None for an empty window."""
    t = np.asarray(t, dtype=float)
    m = (t >= t0) & ((t <= t1) if closed else (t < t1))
    if not m.any():
        return None
    return float(np.abs(np.asarray(e)[m]).max())


@dataclass(frozen=True)
class PaperMetrics:
    """Tables 3-4 of the paper for one response (None where a value does not exist)."""

    depth_settling_s: float | None
    depth_rms_m: float
    pitch_pre_fault_peak_deg: float
    pitch_post_fault_peak_deg: float | None
    pitch_settling_s: float | None
    pitch_rms_deg: float

    def as_dict(self) -> dict:
        return asdict(self)

    def __str__(self) -> str:
        def f(v, unit):
            return "never" if v is None and "settl" in unit else ("-" if v is None else f"{v:.1f}")

        rows = [
            ("depth settling (s)", f(self.depth_settling_s, "settl")),
            ("depth RMS (m)", f(self.depth_rms_m, "")),
            ("pitch pre-fault peak (deg)", f(self.pitch_pre_fault_peak_deg, "")),
            ("pitch post-fault peak (deg)", f(self.pitch_post_fault_peak_deg, "")),
            ("pitch settling (s)", f(self.pitch_settling_s, "settl")),
            ("pitch RMS (deg)", f(self.pitch_rms_deg, "")),
        ]
        return "\n".join(f"{k:<28} {v:>8}" for k, v in rows)


def paper_metrics(response, fault_time: float | None = None) -> PaperMetrics:
    """The metrics of Section 5.2 from a response of :func:`auvblocks.simulate`.

    Depth error e_z = z - z_d [m]; pitch error e_theta = theta - theta_d [deg].
    Settling: last time outside 0.3 m / 0.5 deg. Pre-fault peak: max |e_theta|
    over [0, t_f) (the whole run without a fault); post-fault peak over [t_f, T]
    (None without a fault). RMS over the whole horizon.

    Parameters
    ----------
    response : ct.TimeResponseData
        Must have outputs ``z``, ``z_d``, ``theta``, ``theta_d``.
    fault_time : float, optional
        Default: from ``response.scenario`` when present (None if no fault).
    """
    if fault_time is None:
        sc = getattr(response, "scenario", None)
        fault_time = sc.fault_time if sc is not None and sc.fault is not None else None
    t = np.asarray(response.time, dtype=float)
    ez = signal(response, "z") - signal(response, "z_d")
    eth = np.degrees(signal(response, "theta") - signal(response, "theta_d"))
    T = float(t[-1])
    if fault_time is None:
        pre, post = peak_abs(t, eth, t[0], T), None
    else:
        # samples at t_f: the response holds one just before and one just after the fault
        pre = peak_abs(t, eth, t[0], fault_time, closed=False)
        post = peak_abs(t, eth, fault_time, T)
    return PaperMetrics(
        depth_settling_s=settling_time(t, ez, DEPTH_BAND_M),
        depth_rms_m=rms(t, ez),
        pitch_pre_fault_peak_deg=pre,
        pitch_post_fault_peak_deg=post,
        pitch_settling_s=settling_time(t, eth, PITCH_BAND_DEG),
        pitch_rms_deg=rms(t, eth),
    )
