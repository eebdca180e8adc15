"""The Figure 5 block diagram, wired by signal name with ``ct.interconnect``.

::

    reference --eta_d--> controller --tauc--> allocation --u--> actuators --F--> map --tau--> plant
                          ^    ^                 ^ delta         | F, F_dot                  |
                          |    +-----------------|---------------+                           |
                          |                  detector <-- faults (health)                    |
                          +------------------------ eta, nu (ideal sensors) -----------------+
"""

from __future__ import annotations

import warnings

import control as ct

from .._checks import choice
from ..blocks.actuators import ACTUATOR_MODELS, actuator
from ..blocks.allocation import (
    SURFACE_AUTHORITY_OPTIONS,
    actuator_map,
    fault_tolerant_allocation,
    nominal_allocation,
    pseudo_inverse_allocation,
)
from ..blocks.controllers import CONTROLLERS, model_based_pid, saturation_aware_pid
from ..blocks.faults import FAULTS, FaultSchedule, fault_detector, fault_schedule
from ..blocks.main_thruster import SurgeLoop, removed_actuator
from ..blocks.main_thruster import main_thruster as _main_thruster_block
from ..blocks.plant import fossen_plant
from ..blocks.reference import Trajectory, ramp_reference, reference_block
from ..exceptions import ParameterError, SignalError
from ..model.params import Gains, Vehicle, paper_gains, paper_vehicle
from ..model.signals import (
    ACTUATORS,
    COMMANDS,
    DELTA,
    DELTA_SIGNAL,
    ETA,
    ETA_D,
    ETA_D_DOT,
    HEALTH,
    MAIN_THRUST,
    NU,
    OUTPUTS,
    RATES,
    TAU,
    TAUC,
)

__all__ = [
    "ALLOCATIONS",
    "DIAGRAM_OUTPUTS",
    "LOOP_SIGNALS",
    "diagram_blocks",
    "closed_loop",
    "checked_interconnect",
    "default_allocation",
    "break_loop",
    "cut_input_name",
]

#: Signals at which :func:`break_loop` can cut the diagram: the actuator commands
#: and the heave and pitch controller outputs.
LOOP_SIGNALS = ("u_f", "u_a", "u_y", "tauc_Z", "tauc_M")

ALLOCATIONS = ("nominal", "fault_tolerant", "pseudo_inverse")

#: Outputs of the closed loop, in this order.
DIAGRAM_OUTPUTS = (
    ETA
    + NU
    + ETA_D
    + ETA_D_DOT
    + TAUC
    + COMMANDS
    + OUTPUTS
    + RATES
    + TAU
    + HEALTH
    + (DELTA_SIGNAL,)
)

_ALLOCATION_FACTORIES = {
    "nominal": nominal_allocation,
    "fault_tolerant": fault_tolerant_allocation,
    "pseudo_inverse": pseudo_inverse_allocation,
}


def default_allocation(controller: str) -> str:
    """The paper's pairing: baseline with Eq. 14 (fixed), proposed with Eq. 18 (switched)."""
    return "nominal" if controller == "baseline" else "fault_tolerant"


def resolve_options(
    controller: str,
    allocation: str | None,
    actuator_model: str,
    vehicle: Vehicle | None,
    gains: Gains | None,
    reference: Trajectory | None,
    faults: FaultSchedule | None,
):
    """Check the closed loop's options and fill in the paper's defaults.

    Returns (allocation, vehicle, gains, reference, faults). Shared by
    :func:`diagram_blocks` and :func:`auvblocks.fused.fused_closed_loop`, so the
    two build the same loop from the same arguments.
    """
    choice(controller, "controller", CONTROLLERS)
    allocation = default_allocation(controller) if allocation is None else allocation
    choice(allocation, "allocation", ALLOCATIONS)
    choice(actuator_model, "actuator_model", ACTUATOR_MODELS)
    vehicle = paper_vehicle() if vehicle is None else vehicle
    gains = paper_gains() if gains is None else gains
    reference = ramp_reference() if reference is None else reference
    faults = FaultSchedule() if faults is None else faults
    return allocation, vehicle, gains, reference, faults


def diagram_blocks(
    *,
    controller: str = "baseline",
    allocation: str | None = None,
    actuator_model: str = "filter_then_saturate",
    vehicle: Vehicle | None = None,
    gains: Gains | None = None,
    reference: Trajectory | None = None,
    faults: FaultSchedule | None = None,
    coriolis: str = "zero",
    restoring: str = "zero",
    main_thruster: SurgeLoop | None = None,
    surface_authority: str = "constant",
    remove_failed: bool = False,
) -> dict[str, ct.NonlinearIOSystem]:
    """The blocks of Figure 5, by name, before they are wired.

    Parameters are as for :func:`closed_loop`. Use this to swap or re-wire a
    block and pass the list to :func:`checked_interconnect`.
    """
    allocation, vehicle, gains, reference, faults = resolve_options(
        controller, allocation, actuator_model, vehicle, gains, reference, faults
    )
    choice(surface_authority, "surface_authority", SURFACE_AUTHORITY_OPTIONS)
    if main_thruster is not None and not isinstance(main_thruster, SurgeLoop):
        raise ParameterError(f"main_thruster must be a SurgeLoop or None, got {main_thruster!r}")
    failed = FAULTS[faults.fault][0]
    if remove_failed and failed is not None and faults.fault_time > 0:
        raise ParameterError(
            "remove_failed=True takes the failed actuator out of the diagram, so it must "
            f"have failed from t = 0; got fault {faults.fault!r} at fault_time = "
            f"{faults.fault_time} s"
        )
    law = model_based_pid if controller == "baseline" else saturation_aware_pid
    blocks = {
        "reference": reference_block(reference),
        "controller": law(vehicle, gains, coriolis=coriolis),
        "allocation": _ALLOCATION_FACTORIES[allocation](vehicle),
    }
    for k, which in enumerate(ACTUATORS):
        if remove_failed and failed == k:
            blocks[f"act_{which}"] = removed_actuator(which)
        else:
            blocks[f"act_{which}"] = actuator(which, vehicle, model=actuator_model)
    blocks["actuator_map"] = actuator_map(
        vehicle, main_thruster=main_thruster is not None, surface_authority=surface_authority
    )
    if main_thruster is not None:
        blocks["main_thruster"] = _main_thruster_block(vehicle, main_thruster)
    blocks["plant"] = fossen_plant(vehicle, coriolis=coriolis, restoring=restoring)
    blocks["faults"] = fault_schedule(faults)
    blocks["detector"] = fault_detector()
    return blocks


def checked_interconnect(blocks, *, inputs, outputs, name: str = "auv", **kwargs):
    """``ct.interconnect`` by signal name, with unused or unconnected signals as errors.

    python-control only warns when a subsystem input is left unconnected or a
    subsystem output is used nowhere; here that raises :class:`SignalError`
    listing the signals.
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sys = ct.interconnect(
            list(blocks), inputs=list(inputs), outputs=list(outputs), name=name, **kwargs
        )
    problems = [
        str(w.message)
        for w in caught
        if "unused" in str(w.message).lower() or "unconnected" in str(w.message).lower()
    ]
    if problems:
        raise SignalError("block diagram has unconnected or unused signals: " + "; ".join(problems))
    for w in caught:  # anything else python-control had to say goes back out unchanged
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return sys


def closed_loop(
    *,
    controller: str = "baseline",
    allocation: str | None = None,
    actuator_model: str = "filter_then_saturate",
    vehicle: Vehicle | None = None,
    gains: Gains | None = None,
    reference: Trajectory | None = None,
    faults: FaultSchedule | None = None,
    coriolis: str = "zero",
    restoring: str = "zero",
    main_thruster: SurgeLoop | None = None,
    surface_authority: str = "constant",
    remove_failed: bool = False,
    name: str = "auv",
) -> ct.InterconnectedSystem:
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
    main_thruster : SurgeLoop, optional
        Add the main (surge) thruster of Figure 3 in a surge-speed loop
        (:func:`auvblocks.analysis_blocks.main_thruster`); its force ``X_main``
        becomes tau_X. Default None: no surge force, as in the paper.
    surface_authority : {"constant", "speed_squared"}
        The control surface's moment is M_y (the paper) or (u / u_ref)^2 M_y
        (:func:`auvblocks.allocation.actuator_map`).
    remove_failed : bool
        Replace the actuator that ``faults`` fails (at t = 0) by
        :func:`auvblocks.analysis_blocks.removed_actuator` (for linear analysis).

    Returns
    -------
    ct.InterconnectedSystem
        Inputs: the disturbance ``Delta_X .. Delta_N`` [N, N m]. Outputs:
        :data:`DIAGRAM_OUTPUTS` (and ``X_main`` with a main thruster). States:
        ``plant_*``, ``act_f_xi``, ..., ``controller_Delta_hat_*`` (and
        ``main_thruster_surge_int``).
    """
    blocks = diagram_blocks(
        controller=controller,
        allocation=allocation,
        actuator_model=actuator_model,
        vehicle=vehicle,
        gains=gains,
        reference=reference,
        faults=faults,
        coriolis=coriolis,
        restoring=restoring,
        main_thruster=main_thruster,
        surface_authority=surface_authority,
        remove_failed=remove_failed,
    )
    outputs = DIAGRAM_OUTPUTS + ((MAIN_THRUST,) if main_thruster is not None else ())
    return checked_interconnect(blocks.values(), inputs=DELTA, outputs=outputs, name=name)


def cut_input_name(signal: str) -> str:
    """Name of the input that :func:`break_loop` adds where ``signal`` is cut."""
    return f"{signal}_in"


def break_loop(
    diagram: ct.InterconnectedSystem, at, *, name: str | None = None
) -> ct.InterconnectedSystem:
    """The same diagram with the connection at one or more named signals cut.

    Every block that reads ``signal`` reads a new external input
    ``<signal>_in`` instead (see :func:`cut_input_name`); the block that makes
    ``signal`` still makes it, and it stays (or becomes) an output. Everything
    else -- blocks, their order, the states -- is unchanged, so an operating
    point of ``diagram`` is one of the cut diagram with ``<signal>_in`` set to
    the signal's value there.

    Parameters
    ----------
    diagram : ct.InterconnectedSystem
        A diagram built by :func:`closed_loop` (or :func:`checked_interconnect`).
    at : str or sequence of str
        Signals to cut, from :data:`LOOP_SIGNALS`.

    Returns
    -------
    ct.InterconnectedSystem
        Inputs: those of ``diagram`` followed by ``<signal>_in`` for each cut.

    Raises
    ------
    SignalError
        If a name is not in :data:`LOOP_SIGNALS` (the message lists them) or no
        block of ``diagram`` reads it.
    """
    at = (at,) if isinstance(at, str) else tuple(at)
    if not at:
        raise SignalError("at must name at least one signal to cut, got an empty list")
    for sig in at:
        if sig not in LOOP_SIGNALS:
            raise SignalError(
                f"cannot cut the loop at {sig!r}: valid loop signals are {', '.join(LOOP_SIGNALS)}"
            )
    syslist = getattr(diagram, "syslist", None)
    if syslist is None:
        raise SignalError(f"diagram must be an interconnected system, got {type(diagram).__name__}")
    blocks, readers = [], {sig: 0 for sig in at}
    for blk in syslist:
        labels = list(blk.input_labels)
        if any(sig in labels for sig in at):
            for sig in at:
                readers[sig] += sig in labels
            blk = blk.copy(name=blk.name, use_prefix_suffix=False)
            blk.update_names(inputs=[cut_input_name(lab) if lab in at else lab for lab in labels])
        blocks.append(blk)
    unread = [sig for sig, n in readers.items() if n == 0]
    if unread:
        raise SignalError(f"no block of diagram {diagram.name!r} reads {unread}: nothing to cut")
    outputs = list(diagram.output_labels) + [s for s in at if s not in diagram.output_labels]
    inputs = list(diagram.input_labels) + [cut_input_name(s) for s in at]
    return checked_interconnect(
        blocks, inputs=inputs, outputs=outputs, name=name or f"{diagram.name}_cut"
    )
