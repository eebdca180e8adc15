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

from .._checks import real
from ..exceptions import ParameterError
from ..model import kernels as _k
from ..model.params import Vehicle
from ..model.signals import MAIN_THRUST
from ._kernel import BlockKernel, Kind, kernel_system

__all__ = [
    "SurgeLoop",
    "surge_feedforward",
    "surge_force",
    "main_thruster",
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
    """Surge force [N] that holds ``speed`` [m/s] against the hull's damping (Table 2).

    Parameters
    ----------
    vehicle : Vehicle
        Supplies the surge damping D_lin[0], D_quad[0].
    speed : float
        Surge speed [m/s].

    Returns
    -------
    float
        Feed-forward surge force [N].
    """
    return float((vehicle.D_lin[0] + vehicle.D_quad[0] * abs(speed)) * speed)


def surge_force(u: float, integral: float, loop: SurgeLoop, feedforward: float) -> float:
    """The main thruster's surge force X_main [N] (see :class:`SurgeLoop`).

    Parameters
    ----------
    u : float
        Surge speed [m/s].
    integral : float
        Integral term I of the PI loop [N].
    loop : SurgeLoop
        Speed set-point, gain and limit.
    feedforward : float
        Feed-forward force of :func:`surge_feedforward` [N].

    Returns
    -------
    float
        X_main, clipped to [-X_lim, X_lim] [N].
    """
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
    name : str
        Block name.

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
        raise ParameterError(f"loop must be a SurgeLoop, got {type(loop).__name__}")
    ff = surge_feedforward(vehicle, loop.speed)
    params = [loop.speed, loop.kp, loop.ki, loop.X_lim, ff]
    kernel = BlockKernel(Kind.MAIN_THRUSTER, params, main_thruster_output, main_thruster_update)
    return kernel_system(
        kernel, inputs=["u"], outputs=[MAIN_THRUST], states=["surge_int"], name=name
    )


@_k.jit
def main_thruster_output(t, x, u, p, w, y):
    """X_main = sat(X_ff + kp (u_d - u) + I); p = [u_d, kp, ki, X_lim, X_ff]."""
    raw = p[4] + p[1] * (p[0] - u[0]) + x[0]
    y[0] = min(max(raw, -p[3]), p[3])


@_k.jit
def main_thruster_update(t, x, u, p, w, dx):
    """I_dot = ki (u_d - u), held while the thrust is at its limit and would grow."""
    err = p[0] - u[0]
    raw = p[4] + p[1] * err + x[0]
    if abs(raw) >= p[3] and np.sign(raw) == np.sign(err):
        dx[0] = 0.0
    else:
        dx[0] = p[2] * err
