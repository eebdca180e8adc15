"""Actuator models: symmetric limits (Eq. 36) and second-order lags (Eqs. 37-39).

Two readings of the paper are offered, chosen by ``model``:

``"saturate_then_filter"`` (Eqs. 36-39 as printed)
    u* = sat(u); a2 xi_ddot + a1 xi_dot + xi = u*; F = xi, F_dot = xi_dot.
``"filter_then_saturate"`` (matches the published tables)
    a2 xi_ddot + a1 xi_dot + xi = u; F = sat(xi); F_dot = xi_dot while
    |xi| < limit, else 0.

A failed actuator (``health`` input 0) produces F = F_dot = 0 and its filter is
frozen.
"""

from __future__ import annotations

import control as ct
import numpy as np

from .._checks import choice
from ..model import kernels as _k
from ..model.params import Vehicle

__all__ = [
    "ACTUATOR_MODELS",
    "saturate",
    "actuator_rhs",
    "actuator_output",
    "actuator",
    "thruster",
    "control_surface",
    "actuator_blocks",
]

ACTUATOR_MODELS = ("filter_then_saturate", "saturate_then_filter")


def saturate(u, limit):
    """Symmetric saturation sign(u) min(|u|, limit) (Eq. 36)."""
    return np.clip(u, -limit, limit)


def actuator_rhs(
    xi: float,
    xi_dot: float,
    u: float,
    healthy: float,
    a1: float,
    a2: float,
    limit: float,
    model: str,
):
    """Derivatives (xi_dot, xi_ddot) of the actuator lag 1/(1 + a1 s + a2 s^2)."""
    return _k.actuator_rhs(
        float(xi),
        float(xi_dot),
        float(u),
        float(healthy),
        float(a1),
        float(a2),
        float(limit),
        model != "saturate_then_filter",
    )


def actuator_output(xi: float, xi_dot: float, healthy: float, limit: float, model: str):
    """Physical output and its rate (F, F_dot) of one actuator."""
    return _k.actuator_output(
        float(xi), float(xi_dot), float(healthy), float(limit), model != "saturate_then_filter"
    )


_KINDS = {
    # which: (command, output, rate, health, kind)
    "f": ("u_f", "F_f", "F_f_dot", "health_f", "thruster"),
    "a": ("u_a", "F_a", "F_a_dot", "health_a", "thruster"),
    "y": ("u_y", "M_y", "M_y_dot", "health_y", "surface"),
}


def actuator(
    which: str, vehicle: Vehicle, *, model: str = "filter_then_saturate", name: str | None = None
) -> ct.NonlinearIOSystem:
    """One actuator block: front thruster ``"f"``, aft thruster ``"a"`` or surface ``"y"``.

    Parameters
    ----------
    which : {"f", "a", "y"}
    vehicle : Vehicle
        Supplies the limit (F_lim or M_lim) and the lag coefficients.
    model : {"filter_then_saturate", "saturate_then_filter"}
        Which reading of Eqs. 36-39 (see the module docstring).

    Notes
    -----
    For ``which="f"``: inputs ``u_f`` [N], ``health_f`` [-]; states ``xi``,
    ``xi_dot``; outputs ``F_f`` [N], ``F_f_dot`` [N/s]. Likewise ``a`` and
    ``y`` (``M_y`` [N m]). Poles: -4, -20 rad/s (thrusters), -2, -10 (surface).
    """
    choice(which, "which", tuple(_KINDS))
    choice(model, "actuator_model", ACTUATOR_MODELS)
    cmd, out, rate, health, kind = _KINDS[which]
    a1, a2 = vehicle.thruster_tf if kind == "thruster" else vehicle.surface_tf
    limit = vehicle.F_lim if kind == "thruster" else vehicle.M_lim

    def updfcn(t, x, u, params):
        return np.array(actuator_rhs(x[0], x[1], u[0], u[1], a1, a2, limit, model))

    def outfcn(t, x, u, params):
        return np.array(actuator_output(x[0], x[1], u[1], limit, model))

    return ct.nlsys(
        updfcn,
        outfcn,
        inputs=[cmd, health],
        outputs=[out, rate],
        states=["xi", "xi_dot"],
        name=name or f"act_{which}",
    )


def thruster(which: str, vehicle: Vehicle, **kwargs) -> ct.NonlinearIOSystem:
    """A vertical tunnel thruster, ``which`` in {"f", "a"} (Eqs. 37-38)."""
    choice(which, "which", ("f", "a"))
    return actuator(which, vehicle, **kwargs)


def control_surface(vehicle: Vehicle, **kwargs) -> ct.NonlinearIOSystem:
    """The pitch control surface (Eq. 39)."""
    return actuator("y", vehicle, **kwargs)


def actuator_blocks(vehicle: Vehicle, model: str = "filter_then_saturate"):
    """The three actuator blocks [front, aft, surface]."""
    return [actuator(w, vehicle, model=model) for w in ("f", "a", "y")]
