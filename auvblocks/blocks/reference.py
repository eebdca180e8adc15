"""Reference trajectories: the paper's depth ramp (Section 5.2) and a smooth alternative.

Each reference is a :class:`Trajectory` (pure, evaluated at time t) and a block
made from it by :func:`reference_block`, with outputs ``x_d .. psi_d``,
``x_d_dot ..``, ``x_d_ddot ..``. A trajectory lists its ``events``: the times
where it is not smooth, which :func:`auvblocks.simulate` integrates up to exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import control as ct
import numpy as np

from .._checks import choice, real
from ..model.signals import ETA_D, ETA_D_DDOT, ETA_D_DOT

__all__ = [
    "Trajectory",
    "RampReference",
    "MinimumJerkReference",
    "ramp_reference",
    "smooth_reference",
    "reference_block",
    "CORNER_OPTIONS",
]

CORNER_OPTIONS = ("pulse", "none")


class Trajectory:
    """A heave trajectory z_d(t); all other components of eta_d are zero."""

    events: tuple[float, ...] = ()

    def heave(self, t: float) -> tuple[float, float, float]:  # pragma: no cover - abstract
        """(z_d, z_d_dot, z_d_ddot) at time t [m, m/s, m/s^2]."""
        raise NotImplementedError

    def __call__(self, t: float) -> np.ndarray:
        """[eta_d, eta_d_dot, eta_d_ddot] (18,) at time t."""
        out = np.zeros(18)
        out[2], out[8], out[14] = self.heave(t)
        return out


@dataclass(frozen=True)
class RampReference(Trajectory):
    """The paper's ramp: z_d = depth t / ramp_time until ramp_time, then depth.

    The desired heave rate steps up at t = 0 and down at t = ramp_time, so
    z_d_ddot holds impulses of area +-depth/ramp_time there. With
    ``corner="pulse"`` each impulse is a rectangle of width ``pulse_width``
    [s] and the same area, starting at the corner; ``corner="none"`` drops them.
    """

    depth: float = 50.0
    ramp_time: float = 5.0
    corner: str = "pulse"
    pulse_width: float = 0.01

    def __post_init__(self):
        real(self.depth, "depth", lo=0.0, lo_open=True)
        real(self.ramp_time, "ramp_time", lo=0.0, lo_open=True)
        choice(self.corner, "corner", CORNER_OPTIONS)
        real(self.pulse_width, "pulse_width", lo=0.0, lo_open=True, hi=self.ramp_time / 2)

    @property
    def events(self) -> tuple[float, ...]:
        T, w = self.ramp_time, self.pulse_width
        return (0.0, w, T, T + w) if self.corner == "pulse" else (0.0, T)

    def heave(self, t):
        T, w = self.ramp_time, self.pulse_width
        rate = self.depth / T
        if t < 0:
            return 0.0, 0.0, 0.0
        z, zd = (rate * t, rate) if t < T else (self.depth, 0.0)
        zdd = 0.0
        if self.corner == "pulse":
            if t < w:
                zdd = rate / w
            elif T <= t < T + w:
                zdd = -rate / w
        return z, zd, zdd


@dataclass(frozen=True)
class MinimumJerkReference(Trajectory):
    """Minimum-jerk dive to ``depth`` in ``duration``: z_d = depth (10 s^3 - 15 s^4 + 6 s^5).

    Position, rate and acceleration are continuous; no impulses.
    """

    depth: float = 50.0
    duration: float = 5.0

    def __post_init__(self):
        real(self.depth, "depth", lo=0.0, lo_open=True)
        real(self.duration, "duration", lo=0.0, lo_open=True)

    @property
    def events(self) -> tuple[float, ...]:
        return (0.0, self.duration)

    def heave(self, t):
        T = self.duration
        if t <= 0:
            return 0.0, 0.0, 0.0
        if t >= T:
            return self.depth, 0.0, 0.0
        s = t / T
        z = self.depth * (10 * s**3 - 15 * s**4 + 6 * s**5)
        zd = self.depth * (30 * s**2 - 60 * s**3 + 30 * s**4) / T
        zdd = self.depth * (60 * s - 180 * s**2 + 120 * s**3) / T**2
        return z, zd, zdd


def ramp_reference(
    depth: float = 50.0, ramp_time: float = 5.0, *, corner: str = "pulse", pulse_width: float = 0.01
) -> RampReference:
    """The paper's ramp (see :class:`RampReference`)."""
    return RampReference(depth, ramp_time, corner, pulse_width)


def smooth_reference(depth: float = 50.0, duration: float = 5.0) -> MinimumJerkReference:
    """A minimum-jerk dive of the same depth and duration as the paper's ramp."""
    return MinimumJerkReference(depth, duration)


def reference_block(trajectory: Trajectory, *, name: str = "reference") -> ct.NonlinearIOSystem:
    """A source block (no inputs) with outputs eta_d, eta_d_dot, eta_d_ddot (18)."""
    if not isinstance(trajectory, Trajectory):
        raise TypeError(f"trajectory must be a Trajectory, got {type(trajectory).__name__}")

    def outfcn(t, x, u, params):
        return trajectory(t)

    return ct.nlsys(None, outfcn, inputs=0, outputs=list(ETA_D + ETA_D_DOT + ETA_D_DDOT), name=name)
