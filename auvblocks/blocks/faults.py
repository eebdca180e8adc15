"""Fault schedules (which actuator fails, when) and the ideal fault detector."""

from __future__ import annotations

from dataclasses import dataclass

import control as ct
import numpy as np

from .._checks import choice, real
from ..model.signals import DELTA_SIGNAL, HEALTH

__all__ = ["FAULTS", "FaultSchedule", "fault_schedule", "fault_detector", "detect"]

#: fault name -> (index of the failed actuator in [f, a, y], fault state delta)
FAULTS = {None: (None, 0), "aft": (1, 1), "surface": (2, 2)}


@dataclass(frozen=True)
class FaultSchedule:
    """One actuator failure: ``fault`` in {None, "aft", "surface"} at ``fault_time`` [s].

    From ``fault_time`` on the failed actuator's health is 0 (its output is
    zero); before, every actuator is healthy.
    """

    fault: str | None = None
    fault_time: float = 0.0

    def __post_init__(self):
        choice(self.fault, "fault", tuple(FAULTS))
        real(self.fault_time, "fault_time", lo=0.0)

    @property
    def events(self) -> tuple[float, ...]:
        return () if self.fault is None else (self.fault_time,)

    @property
    def delta(self) -> int:
        """The fault state once the fault has happened (0, 1 or 2)."""
        return FAULTS[self.fault][1]

    def health(self, t: float) -> np.ndarray:
        """[health_f, health_a, health_y] at time t (1 healthy, 0 failed)."""
        h = np.ones(3)
        idx = FAULTS[self.fault][0]
        if idx is not None and t >= self.fault_time:
            h[idx] = 0.0
        return h


def detect(health) -> int:
    """Ideal detection: delta = 1 if the aft thruster is dead, 2 if the surface is, else 0."""
    if health[1] < 0.5:
        return 1
    if health[2] < 0.5:
        return 2
    return 0


def fault_schedule(schedule: FaultSchedule, *, name: str = "faults") -> ct.NonlinearIOSystem:
    """Source block with outputs ``health_f``, ``health_a``, ``health_y``."""
    if not isinstance(schedule, FaultSchedule):
        raise TypeError(f"schedule must be a FaultSchedule, got {type(schedule).__name__}")

    def outfcn(t, x, u, params):
        return schedule.health(t)

    return ct.nlsys(None, outfcn, inputs=0, outputs=list(HEALTH), name=name)


def fault_detector(*, name: str = "detector") -> ct.NonlinearIOSystem:
    """Ideal fault detector: ``health_*`` -> ``delta`` (0, 1 or 2), no delay."""

    def outfcn(t, x, u, params):
        return np.array([float(detect(u))])

    return ct.nlsys(None, outfcn, inputs=list(HEALTH), outputs=[DELTA_SIGNAL], name=name)
