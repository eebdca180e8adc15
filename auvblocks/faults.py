"""The fault library: fault kinds, fault detection and fault schedules.

The public home of the names defined in :mod:`auvblocks.blocks.faults`::

    from auvblocks.faults import Loss, Stuck, Bias, Intermittent, Slowed, Detector
    sc = auvblocks.Scenario(
        controller="proposed",
        faults=[Loss("aft", at=40.0, effectiveness=0.5), Stuck("surface", at=80.0)],
        detector=Detector(delay=0.5),
    )

Each fault switches at exact times (its onset and end are integration events);
the plant sees the true faults (``health_*`` ...), the controller the detector's
declaration (``k_hat_*``, ``delta``).
"""

from .blocks.faults import (
    FAULT_SPEC_SYNTAX,
    MAX_FAULT_RECORDS,
    Bias,
    Detector,
    Fault,
    FaultSchedule,
    Intermittent,
    Loss,
    Slowed,
    Stuck,
    detect,
    fault_detector,
    fault_schedule,
    fault_spec,
    parse_fault,
)

__all__ = [
    "Fault",
    "Loss",
    "Stuck",
    "Bias",
    "Intermittent",
    "Slowed",
    "Detector",
    "FaultSchedule",
    "detect",
    "fault_schedule",
    "fault_detector",
    "MAX_FAULT_RECORDS",
    "parse_fault",
    "fault_spec",
    "FAULT_SPEC_SYNTAX",
]
