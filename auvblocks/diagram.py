"""The Figure 5 block diagram, wired by signal name with ``ct.interconnect``.

::

    reference --eta_d..--> controller --tauc--> allocation --u--> actuators --F--> actuator_map --tau--> plant
                            ^    ^                   ^ delta        | F, F_dot                           |
                            |    +-------------------|--------------+                                    |
                            |                     detector <-- faults (health)                           |
                            +---------------------------- eta, nu (ideal sensors) -----------------------+
"""

from __future__ import annotations

import warnings

import control as ct

from ._checks import choice
from .actuators import ACTUATOR_MODELS, actuator
from .allocation import (actuator_map, fault_tolerant_allocation, nominal_allocation,
                         pseudo_inverse_allocation)
from .controllers import CONTROLLERS, model_based_pid, saturation_aware_pid
from .exceptions import SignalError
from .faults import FaultSchedule, fault_detector, fault_schedule
from .params import Gains, Vehicle, paper_gains, paper_vehicle
from .plant import fossen_plant
from .reference import Trajectory, ramp_reference, reference_block
from .signals import (COMMANDS, DELTA, DELTA_SIGNAL, ETA, ETA_D, ETA_D_DOT, HEALTH, NU,
                      OUTPUTS, RATES, TAU, TAUC)

__all__ = ["ALLOCATIONS", "DIAGRAM_OUTPUTS", "diagram_blocks", "closed_loop",
           "checked_interconnect", "default_allocation"]

ALLOCATIONS = ("nominal", "fault_tolerant", "pseudo_inverse")

#: Outputs of the closed loop, in this order.
DIAGRAM_OUTPUTS = (ETA + NU + ETA_D + ETA_D_DOT + TAUC + COMMANDS + OUTPUTS + RATES + TAU
                   + HEALTH + (DELTA_SIGNAL,))

_ALLOCATION_FACTORIES = {
    "nominal": nominal_allocation,
    "fault_tolerant": fault_tolerant_allocation,
    "pseudo_inverse": pseudo_inverse_allocation,
}


def default_allocation(controller: str) -> str:
    """The paper's pairing: baseline with Eq. 14 (fixed), proposed with Eq. 18 (switched)."""
    return "nominal" if controller == "baseline" else "fault_tolerant"


def diagram_blocks(*, controller: str = "baseline", allocation: str | None = None,
                   actuator_model: str = "filter_then_saturate", vehicle: Vehicle | None = None,
                   gains: Gains | None = None, reference: Trajectory | None = None,
                   faults: FaultSchedule | None = None, coriolis: str = "zero",
                   restoring: str = "zero") -> dict[str, ct.NonlinearIOSystem]:
    """The blocks of Figure 5, by name, before they are wired.

    Parameters are as for :func:`closed_loop`. Use this to swap or re-wire a
    block and pass the list to :func:`checked_interconnect`.
    """
    choice(controller, "controller", CONTROLLERS)
    allocation = default_allocation(controller) if allocation is None else allocation
    choice(allocation, "allocation", ALLOCATIONS)
    choice(actuator_model, "actuator_model", ACTUATOR_MODELS)
    vehicle = paper_vehicle() if vehicle is None else vehicle
    gains = paper_gains() if gains is None else gains
    reference = ramp_reference() if reference is None else reference
    faults = FaultSchedule() if faults is None else faults
    law = model_based_pid if controller == "baseline" else saturation_aware_pid
    return {
        "reference": reference_block(reference),
        "controller": law(vehicle, gains, coriolis=coriolis),
        "allocation": _ALLOCATION_FACTORIES[allocation](vehicle),
        "act_f": actuator("f", vehicle, model=actuator_model),
        "act_a": actuator("a", vehicle, model=actuator_model),
        "act_y": actuator("y", vehicle, model=actuator_model),
        "actuator_map": actuator_map(vehicle),
        "plant": fossen_plant(vehicle, coriolis=coriolis, restoring=restoring),
        "faults": fault_schedule(faults),
        "detector": fault_detector(),
    }


def checked_interconnect(blocks, *, inputs, outputs, name: str = "auv", **kwargs):
    """``ct.interconnect`` by signal name, with unused or unconnected signals as errors.

    python-control only warns when a subsystem input is left unconnected or a
    subsystem output is used nowhere; here that raises :class:`SignalError`
    listing the signals.
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sys = ct.interconnect(list(blocks), inputs=list(inputs), outputs=list(outputs),
                              name=name, **kwargs)
    problems = [str(w.message) for w in caught
                if "unused" in str(w.message).lower() or "unconnected" in str(w.message).lower()]
    if problems:
        raise SignalError("block diagram has unconnected or unused signals: "
                          + "; ".join(problems))
    for w in caught:  # anything else python-control had to say goes back out unchanged
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return sys


def closed_loop(*, controller: str = "baseline", allocation: str | None = None,
                actuator_model: str = "filter_then_saturate", vehicle: Vehicle | None = None,
                gains: Gains | None = None, reference: Trajectory | None = None,
                faults: FaultSchedule | None = None, coriolis: str = "zero",
                restoring: str = "zero", name: str = "auv") -> ct.InterconnectedSystem:
    """The closed loop of Figure 5 as one python-control system.

    Parameters
    ----------
    controller : {"baseline", "proposed"}
        Model-based PID (Eq. 3) or the saturation-aware law (Eq. 30).
    allocation : {"nominal", "fault_tolerant", "pseudo_inverse"}, optional
        Fixed B_bar(0) (Eq. 14), switched B_bar(delta) (Eq. 18) or the
        Moore-Penrose allocation. Default: nominal for the baseline,
        fault_tolerant for the proposed controller (the paper's pairing).
    actuator_model : {"filter_then_saturate", "saturate_then_filter"}
        Which reading of Eqs. 36-39 the actuators use.
    vehicle, gains : Vehicle, Gains, optional
        Default: Table 2.
    reference : Trajectory, optional
        Default: the paper's 50 m ramp in 5 s.
    faults : FaultSchedule, optional
        Default: no fault.
    coriolis, restoring : str
        Model options of :func:`auvblocks.plant.fossen_plant`.

    Returns
    -------
    ct.InterconnectedSystem
        Inputs: the disturbance ``Delta_X .. Delta_N`` [N, N m]. Outputs:
        :data:`DIAGRAM_OUTPUTS`. States: ``plant_*``, ``act_f_xi``, ...,
        ``controller_Delta_hat_*``.
    """
    blocks = diagram_blocks(controller=controller, allocation=allocation,
                            actuator_model=actuator_model, vehicle=vehicle, gains=gains,
                            reference=reference, faults=faults, coriolis=coriolis,
                            restoring=restoring)
    return checked_interconnect(blocks.values(), inputs=DELTA, outputs=DIAGRAM_OUTPUTS,
                                name=name)
