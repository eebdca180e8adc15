"""Blocks for operating-point analysis: the main thruster, a removed actuator, a held depth.

None of these is in the paper's simulations; each is off unless asked for, and
:func:`auvblocks.closed_loop` with its defaults is the paper's diagram.

* :func:`main_thruster` -- the surge thruster of the paper's Figure 3, closed in a
  simple surge-speed loop, so that level flight at a speed u_d is an equilibrium.
* :func:`removed_actuator` -- a failed actuator taken out of the diagram: it
  accepts its command and outputs zero force and rate, with no states (the
  frozen filter of a failed :func:`auvblocks.actuators.actuator` would leave two
  poles at zero in a linearisation).
* :class:`HoldReference` -- a constant depth reference, the time-invariant source
  that trimming and linearisation need.
"""

from __future__ import annotations

from dataclasses import dataclass

import control as ct
import numpy as np

from .._checks import choice, real
from ..blocks.reference import Trajectory
from ..model.params import Vehicle
from ..model.signals import MAIN_THRUST

__all__ = [
    "SurgeLoop",
    "surge_feedforward",
    "surge_force",
    "main_thruster",
    "removed_actuator",
    "HoldReference",
]


@dataclass(frozen=True)
class SurgeLoop:
    """Surge-speed loop of the main thruster (this toolkit's design, not the paper's).

    X_main = sat(X_ff(u_d) + kp (u_d - u) + I, X_lim), I_dot = ki (u_d - u),
    with the model-based feed-forward X_ff = (d_l,X + d_q,X |u_d|) u_d.

    Attributes
    ----------
    speed : float
        Desired surge speed u_d [m/s].
    kp : float
        Proportional gain [N s/m]; > 0.
    ki : float
        Integral gain [N/m]; >= 0.
    X_lim : float
        Thrust limit of the main thruster [N]; > 0. The paper gives none; 200 N
        lets the Table 2 hull fly at up to about 2.4 m/s.
    """

    speed: float = 1.0
    kp: float = 100.0
    ki: float = 20.0
    X_lim: float = 200.0

    def __post_init__(self):
        real(self.speed, "SurgeLoop.speed")
        real(self.kp, "SurgeLoop.kp", lo=0.0, lo_open=True)
        real(self.ki, "SurgeLoop.ki", lo=0.0)
        real(self.X_lim, "SurgeLoop.X_lim", lo=0.0, lo_open=True)


def surge_feedforward(vehicle: Vehicle, speed: float) -> float:
    """Surge force [N] that holds ``speed`` [m/s] against the hull's damping (Table 2)."""
    return float((vehicle.D_lin[0] + vehicle.D_quad[0] * abs(speed)) * speed)


def surge_force(u: float, integral: float, loop: SurgeLoop, feedforward: float) -> float:
    """The main thruster's surge force X_main [N] (see :class:`SurgeLoop`)."""
    raw = feedforward + loop.kp * (loop.speed - u) + integral
    return float(np.clip(raw, -loop.X_lim, loop.X_lim))


def main_thruster(
    vehicle: Vehicle, loop: SurgeLoop | None = None, *, name: str = "main_thruster"
) -> ct.NonlinearIOSystem:
    """The main (surge) thruster of Figure 3 in a surge-speed PI loop.

    Parameters
    ----------
    vehicle : Vehicle
        Supplies the surge damping for the feed-forward.
    loop : SurgeLoop, optional
        Speed set-point and gains; default ``SurgeLoop()`` (1 m/s).

    Returns
    -------
    ct.NonlinearIOSystem

    Notes
    -----
    ======== ====================================== =======
    inputs   ``u`` (surge speed)                    m/s
    states   ``surge_int`` (integral term I)        N
    outputs  ``X_main`` (surge force)               N
    ======== ====================================== =======

    The integral stops while the thrust is at its limit (no wind-up). The
    thruster itself is taken as fast against the surge dynamics (no lag).
    """
    loop = SurgeLoop() if loop is None else loop
    if not isinstance(loop, SurgeLoop):
        raise TypeError(f"loop must be a SurgeLoop, got {type(loop).__name__}")
    ff = surge_feedforward(vehicle, loop.speed)

    def updfcn(t, x, u, params):
        raw = ff + loop.kp * (loop.speed - u[0]) + x[0]
        if abs(raw) >= loop.X_lim and np.sign(raw) == np.sign(loop.speed - u[0]):
            return np.zeros(1)
        return np.array([loop.ki * (loop.speed - u[0])])

    def outfcn(t, x, u, params):
        return np.array([surge_force(u[0], x[0], loop, ff)])

    return ct.nlsys(
        updfcn, outfcn, inputs=["u"], outputs=[MAIN_THRUST], states=["surge_int"], name=name
    )


_REMOVED = {
    "f": ("u_f", "health_f", "F_f", "F_f_dot"),
    "a": ("u_a", "health_a", "F_a", "F_a_dot"),
    "y": ("u_y", "health_y", "M_y", "M_y_dot"),
}


def removed_actuator(which: str, *, name: str | None = None) -> ct.NonlinearIOSystem:
    """A failed actuator taken out of the diagram: zero output, no states.

    Parameters
    ----------
    which : {"f", "a", "y"}
        Front thruster, aft thruster or control surface.

    Notes
    -----
    Same ports as :func:`auvblocks.actuators.actuator` (inputs ``u_<which>``,
    ``health_<which>``; outputs the force and its rate), so it drops into the
    diagram in the actuator's place; both outputs are identically zero.
    """
    choice(which, "which", tuple(_REMOVED))
    cmd, health, out, rate = _REMOVED[which]

    def outfcn(t, x, u, params):
        return np.zeros(2)

    return ct.nlsys(
        None, outfcn, inputs=[cmd, health], outputs=[out, rate], name=name or f"act_{which}"
    )


@dataclass(frozen=True)
class HoldReference(Trajectory):
    """A constant depth reference: z_d = depth, every rate and other component zero.

    Time-invariant, so a diagram built with it has equilibria that
    ``ct.find_operating_point`` can find and ``ct.linearize`` can use.
    """

    depth: float = 50.0

    def __post_init__(self):
        real(self.depth, "depth", lo=0.0)

    @property
    def events(self) -> tuple[float, ...]:
        return ()

    def heave(self, t):
        return self.depth, 0.0, 0.0
