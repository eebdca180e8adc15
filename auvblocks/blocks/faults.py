"""Fault schedules (which actuator fails, when) and the ideal fault detector."""

from __future__ import annotations

from dataclasses import dataclass

import control as ct
import numpy as np

from .._checks import choice, real
from ..exceptions import ParameterError
from ..model import kernels as _k
from ..model.signals import DELTA_SIGNAL, FAULT_BY_NAME, FAULT_NAMES, HEALTH, fault_index
from ._kernel import BlockKernel, Kind, kernel_system

__all__ = ["FaultSchedule", "fault_schedule", "fault_detector", "detect"]


@dataclass(frozen=True)
class FaultSchedule:
    """One actuator failure: ``fault`` in {None, "aft", "surface"} at ``fault_time`` [s].

    From ``fault_time`` on the failed actuator's health is 0 (its output is
    zero); before, every actuator is healthy.

    Attributes
    ----------
    fault : {None, "aft", "surface"}
        The failing actuator (:data:`auvblocks.model.signals.FAULT_NAMES`).
    fault_time : float
        Onset [s]; >= 0.
    """

    fault: str | None = None
    fault_time: float = 0.0

    def __post_init__(self):
        choice(self.fault, "fault", FAULT_NAMES)
        object.__setattr__(self, "fault_time", real(self.fault_time, "fault_time", lo=0.0))

    @property
    def events(self) -> tuple[float, ...]:
        """The onset, if there is a fault [s]."""
        return () if self.fault is None else (self.fault_time,)

    @property
    def delta(self) -> int:
        """The fault state once the fault has happened (0, 1 or 2)."""
        return FAULT_BY_NAME[self.fault]

    def health(self, t: float) -> np.ndarray:
        """[health_f, health_a, health_y] at time t (1 healthy, 0 failed).

        Parameters
        ----------
        t : float
            Time [s].

        Returns
        -------
        (3,) array
        """
        h = np.ones(3)
        idx = fault_index(self.fault)
        if idx is not None and t >= self.fault_time:
            h[idx] = 0.0
        return h


def detect(health) -> int:
    """Ideal detection: delta = 1 if the aft thruster is dead, 2 if the surface is, else 0.

    Parameters
    ----------
    health : (3,) array
        [health_f, health_a, health_y].

    Returns
    -------
    int
    """
    return int(_detect(np.asarray(health, dtype=float)))


@_k.jit
def _detect(health):
    if health[1] < 0.5:
        return 1
    if health[2] < 0.5:
        return 2
    return 0


@_k.jit
def schedule_output(t, x, u, p, w, y):
    """health_* at time t; p = [index of the failed actuator or -1, fault time]."""
    y[0] = 1.0
    y[1] = 1.0
    y[2] = 1.0
    i = int(p[0])
    if i >= 0 and t >= p[1]:
        y[i] = 0.0


@_k.jit
def detector_output(t, x, u, p, w, y):
    """Ideal detection of the fault state from the health signals."""
    y[0] = float(_detect(u))


def fault_schedule(schedule: FaultSchedule, *, name: str = "faults") -> ct.NonlinearIOSystem:
    """Source block with outputs ``health_f``, ``health_a``, ``health_y``.

    Parameters
    ----------
    schedule : FaultSchedule
        Which actuator fails, and when.
    name : str
        Block name.

    Returns
    -------
    ct.NonlinearIOSystem
    """
    if not isinstance(schedule, FaultSchedule):
        raise ParameterError(f"schedule must be a FaultSchedule, got {type(schedule).__name__}")
    idx = fault_index(schedule.fault)
    params = [-1.0 if idx is None else float(idx), schedule.fault_time]
    kernel = BlockKernel(Kind.FAULTS, params, schedule_output, feedthrough=False)
    return kernel_system(kernel, inputs=(), outputs=HEALTH, name=name)


def fault_detector(*, name: str = "detector") -> ct.NonlinearIOSystem:
    """Ideal fault detector: ``health_*`` -> ``delta`` (0, 1 or 2), no delay.

    Parameters
    ----------
    name : str
        Block name.

    Returns
    -------
    ct.NonlinearIOSystem
    """
    kernel = BlockKernel(Kind.DETECTOR, [], detector_output)
    return kernel_system(kernel, inputs=HEALTH, outputs=[DELTA_SIGNAL], name=name)
