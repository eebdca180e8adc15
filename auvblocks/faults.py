"""The fault library: fault kinds, their effects, fault detection and fault schedules.

The public home of the names defined in :mod:`auvblocks.blocks.faults`::

    from auvblocks.faults import Loss, Stuck, Bias, Drift, Intermittent, Slowed, Detector
    sc = auvblocks.Scenario(
        controller="proposed",
        faults=[Loss("aft", at=40.0, effectiveness=0.5), Drift("surface", at=80.0, rate=0.2)],
        detector=Detector(delay=0.5),
    )

Fault detection from measurements and commands (the detection interface
:class:`FaultDetection`, the :class:`ModelBasedDetector` and its parts: the
:class:`EffectivenessObserver`, the decisions :class:`Threshold`, :class:`Cusum`,
:class:`Glr`, isolation by a :class:`SignatureMatrix`; :func:`detect_offline` runs it on
a recorded response and :func:`campaign_metrics` / :func:`roc_curve` measure it; over a
campaign's results table, :func:`campaign_detection` and :func:`campaign_roc`)::

    from auvblocks.faults import ModelBasedDetector, detect_offline, run_outcome
    record = detect_offline(ModelBasedDetector(), response)
    outcome = run_outcome(record, fault="aft", onset=40.0)

A fault kind composes effects (:class:`Scale`, :class:`Hold`, :class:`HoldAt`,
:class:`Offset`, :class:`LagScale`: a value and an optional rate [per s]) over its
windows; every onset and end is an integration event. The plant sees the true
faults (``health_*`` ...), the controller the detector's declaration (``k_hat_*``,
``delta``). The kinds are registered (:data:`FAULT_KINDS`,
:func:`register_fault_kind`): the command line's spec syntax
(:data:`FAULT_SPEC_SYNTAX`, :func:`parse_fault`, :func:`fault_spec`) and the table
of kinds (:func:`fault_kinds_table`) are derived from the registry.
"""

from .blocks.detection import (
    DetectionRecord,
    FaultDetection,
    ModelBasedDetector,
    default_signature,
    detect_offline,
)
from .blocks.faults import (
    FAULT_KINDS,
    FAULT_SPEC_SYNTAX,
    FAULT_TARGETS,
    MAX_FAULT_RECORDS,
    Bias,
    Detector,
    Drift,
    Dropout,
    Effect,
    Fault,
    FaultKind,
    FaultSchedule,
    FaultTarget,
    Hold,
    HoldAt,
    Intermittent,
    LagScale,
    Loss,
    Offset,
    Scale,
    Slowed,
    Stuck,
    detect,
    fault_detector,
    fault_kinds_table,
    fault_schedule,
    fault_spec,
    fault_spec_syntax,
    parse_fault,
    register_fault_kind,
    register_fault_target,
)
from .model.decisions import Cusum, Glr, SignatureMatrix, Threshold, siegmund_arl
from .model.observer import EffectivenessObserver
from .sim.fdi_metrics import (
    CampaignDetection,
    CampaignMetrics,
    CampaignRoc,
    RunOutcome,
    auc,
    campaign_detection,
    campaign_metrics,
    campaign_roc,
    censored_percentile,
    roc_curve,
    run_outcome,
)

__all__ = [
    "Fault",
    "Loss",
    "Stuck",
    "Bias",
    "Drift",
    "Dropout",
    "Intermittent",
    "Slowed",
    "Effect",
    "Scale",
    "Hold",
    "HoldAt",
    "Offset",
    "LagScale",
    "Detector",
    "FaultDetection",
    "ModelBasedDetector",
    "EffectivenessObserver",
    "Threshold",
    "Cusum",
    "Glr",
    "SignatureMatrix",
    "default_signature",
    "siegmund_arl",
    "detect_offline",
    "DetectionRecord",
    "RunOutcome",
    "run_outcome",
    "CampaignMetrics",
    "campaign_metrics",
    "roc_curve",
    "auc",
    "CampaignDetection",
    "campaign_detection",
    "CampaignRoc",
    "campaign_roc",
    "censored_percentile",
    "FaultSchedule",
    "FaultKind",
    "FAULT_KINDS",
    "register_fault_kind",
    "FaultTarget",
    "FAULT_TARGETS",
    "register_fault_target",
    "detect",
    "fault_schedule",
    "fault_detector",
    "MAX_FAULT_RECORDS",
    "parse_fault",
    "fault_spec",
    "fault_spec_syntax",
    "fault_kinds_table",
    "FAULT_SPEC_SYNTAX",
]
