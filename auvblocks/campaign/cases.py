"""Campaign cases: parameter names, stable case keys, grids and seeded Monte Carlo.

A *case* is a flat mapping from parameter names to values, e.g.::

    {"controller": "proposed", "fault": "aft", "fault_time": 40.0,
     "vehicle.F_lim": 45.0, "vehicle.M.scale": 1.1}

Parameter names (see :func:`parameter_names`):

- a :class:`~auvblocks.Scenario` field listed in :data:`SCENARIO_PARAMS` (``controller``,
  ``fault`` -- ``"none"`` or None for no fault --, ``fault_time``, ``duration``, ...);
- where the run starts and what it tracks: ``reference`` (``"hold:10"``,
  ``"ramp:50:5"``, ...) and ``x0.<state>`` (``x0.z``, ``x0.u``, ...);
- a solver option: ``solver.method``, ``solver.rtol``, ``solver.atol``, ``solver.max_step``;
- a vehicle or gain field, set to a value: ``vehicle.F_lim``, ``gains.k_f``, ...;
- a numeric vehicle or gain field, multiplied by a factor: ``vehicle.M.scale``,
  ``gains.Kp.scale``, ... (this is what :func:`monte_carlo` draws);
- the run's ``seed`` (of the sea and every other random part; :attr:`auvblocks.Scenario.seed`);
- the sea (:data:`SEA_PARAMS`): ``sea.state`` (0 to 6, the ``waves.Hs`` and ``waves.Tp``
  of :func:`auvblocks.sea.sea_state`), ``waves.<field>`` of :class:`auvblocks.sea.Waves`
  (``waves.Hs``, ``waves.Tp``, ``waves.heading``, ...), ``current.<field>`` of
  :class:`auvblocks.sea.Current` (``current.speed``, ``current.speed_sigma``, ...) and
  ``disturbance``, a declared disturbance as a spec such as ``"pulse:40:45:M=20"``
  (:data:`auvblocks.blocks.disturbance.DISTURBANCE_SPEC_SYNTAX`);
- bookkeeping, carried into the results unchanged: ``sample``.

:func:`grid` and :func:`monte_carlo` build lists of cases and check every one (names and
values) before returning. :func:`case_key` names a case by a hash of its canonical
description, so a campaign on disk can be resumed case by case.
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import itertools
import json
import math
import re
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from .._checks import shown
from ..blocks.disturbance import disturbance_from_spec
from ..blocks.faults import FAULT_SPEC_SYNTAX, Detector, parse_fault
from ..blocks.reference import reference_from_spec
from ..exceptions import ParameterError
from ..model.params import Gains, Vehicle, paper_gains, paper_vehicle
from ..model.random import stream_key
from ..model.signals import ACTUATOR_BY_NAME
from ..sea import Current, Waves, sea_state
from ..sim.simulate import X0_BOUNDS, Scenario, SolverOptions

__all__ = [
    "CAMPAIGN_DT",
    "DEFAULT_UNCERTAIN",
    "MAX_CASES",
    "MAX_RANGE_VALUES",
    "SCENARIO_PARAMS",
    "SEA_PARAMS",
    "WAVE_FIELDS",
    "CURRENT_FIELDS",
    "FAULT_PARAMS",
    "DETECTOR_KINDS",
    "DETECTOR_PARAMS",
    "case_detector",
    "START_PARAMS",
    "build_scenario",
    "case_key",
    "check_cases",
    "check_name",
    "grid",
    "monte_carlo",
    "normalise_case",
    "parameter_names",
    "parse_range",
    "run_seed",
    "split_faults",
]

#: The Scenario fields a case may set directly: the one list to extend when Scenario
#: gains a field that campaigns should vary (everything else follows from it).
SCENARIO_PARAMS: tuple[str, ...] = (
    "controller",
    "fault",
    "fault_time",
    "duration",
    "actuator_model",
    "allocation",
    "coriolis",
    "restoring",
    "dt",
    "speed",
    "surface_authority",
    "seed",
    "sensors",
    "controller_rate",
    "controller_delay",
    "controller_jitter",
    "dac_bits",
    "reference_rate",
    "actuator_feedback",
)
#: Fault and detection parameters: ``faults`` (fault specs such as ``"loss:aft:0.5@40"``,
#: several joined by ``;``, see :data:`auvblocks.faults.FAULT_SPEC_SYNTAX`); the
#: detection: ``detector.kind`` (``"ideal"``, the default: the paper's
#: :class:`~auvblocks.faults.Detector`, or ``"model-based"``: a
#: :class:`~auvblocks.faults.ModelBasedDetector` on the commands and the measurements,
#: see :data:`DETECTOR_PARAMS`), ``detector.threshold`` (both kinds: a declared
#: effectiveness below it is a total loss), ``detector.delay`` [s] (ideal only);
#: and ``model_vehicle``: ``"nominal"`` (the default: a perturbed ``vehicle.*`` changes
#: the plant only, the controller keeps the Table 2 model) or ``"same"`` (the
#: controller's model is perturbed with the plant).
FAULT_PARAMS = (
    "faults",
    "detector.kind",
    "detector.delay",
    "detector.threshold",
    "detector.min_change",
    "detector.confirm",
    "detector.arm_time",
    "detector.cusum_drift",
    "detector.cusum_threshold",
    "model_vehicle",
)
#: The kinds of ``detector.kind``.
DETECTOR_KINDS = ("ideal", "model-based")
#: The model-based detector's case parameters and their defaults: ``detector.min_change``
#: (the physical gate, in [0, 1]), ``detector.confirm`` (isolation confirmation [s]),
#: ``detector.arm_time`` (how long after the start it arms [s]),
#: ``detector.cusum_drift`` and ``detector.cusum_threshold`` (its one-sided CUSUM on each
#: normalised residual). Its observer ticks at ``controller_rate`` (50 Hz unless the case
#: sets it) and models the loop's ``coriolis`` and ``restoring``.
DETECTOR_PARAMS = {
    "min_change": 0.2,
    "confirm": 0.5,
    "arm_time": 0.0,
    "cusum_drift": 0.5,
    "cusum_threshold": 10.0,
}
#: Where a run starts and what it tracks: ``reference``, a reference spec such as
#: ``"hold:10"`` (see :data:`auvblocks.blocks.reference.REFERENCE_SPEC_SYNTAX`), and
#: ``x0.<state>``, an initial plant state (``x0.z`` [m], ``x0.theta`` [rad], ``x0.u``
#: [m/s], ...; see :attr:`auvblocks.Scenario.x0`).
START_PARAMS = ("reference", *(f"x0.{n}" for n in X0_BOUNDS))
#: The waves' parameters a case may set, as ``waves.<name>`` (:class:`auvblocks.sea.Waves`).
WAVE_FIELDS = ("Hs", "Tp", "spectrum", "heading", "components", "gamma", "sigma_a", "sigma_b")
#: The current's parameters a case may set, as ``current.<name>`` (its numbers; the
#: depth profile is not a case parameter).
CURRENT_FIELDS = tuple(f.name for f in dataclasses.fields(Current) if f.name != "profile")
#: What the vehicle meets at sea: ``sea.state`` (an integer 0 to 6, which sets
#: ``waves.Hs`` and ``waves.Tp`` from :func:`auvblocks.sea.sea_state`; sea state 0 and
#: any ``waves.Hs = 0`` are calm water, no waves), ``waves.<field>``
#: (:data:`WAVE_FIELDS`; waves need ``waves.Hs`` and ``waves.Tp``, or ``sea.state``),
#: ``current.<field>`` (:data:`CURRENT_FIELDS`: ``current.speed`` [m/s] the mean,
#: ``current.speed_sigma`` [m/s] its Gauss-Markov spread, ...) and ``disturbance``, a
#: declared disturbance as a spec string (:func:`auvblocks.disturbance_from_spec`, e.g.
#: ``"pulse:40:45:M=20"``). A case at sea records its ``seed`` (0 unless given) and, with
#: ``sea.state``, the ``waves.Hs`` and ``waves.Tp`` it stands for, so every results row
#: carries the sea it was run in.
SEA_PARAMS: tuple[str, ...] = (
    "sea.state",
    *(f"waves.{f}" for f in WAVE_FIELDS),
    *(f"current.{f}" for f in CURRENT_FIELDS),
    "disturbance",
)
#: Solver options, as ``solver.<field>``.
SOLVER_PARAMS = tuple(f"solver.{f.name}" for f in dataclasses.fields(SolverOptions))
#: Columns carried through unchanged.
META_PARAMS = ("sample",)
#: Fields of Vehicle/Gains that a ``.scale`` factor may multiply (numeric ones).
_SCALABLE = {
    "vehicle": (
        "M",
        "D_lin",
        "D_quad",
        "L_f",
        "L_a",
        "F_lim",
        "M_lim",
        "thruster_tf",
        "surface_tf",
        "W",
        "B",
        "surface_ref_speed",
    ),
    "gains": ("Kp", "Lambda", "Kd", "gamma", "k_f", "k_a", "k_y", "lam", "eps"),
}
_FIELDS = {
    "vehicle": tuple(f.name for f in dataclasses.fields(Vehicle)),
    "gains": tuple(f.name for f in dataclasses.fields(Gains)),
}

#: What :func:`monte_carlo` perturbs by default: the mass and damping (M, D_lin, D_quad).
#: The actuator limits (``vehicle.F_lim``, ``vehicle.M_lim``) can be added; note that the
#: saturation-aware law fails (step-size underflow at once) when the plant's limit is well
#: above the limit in the controller's model, because its barrier term then explodes.
DEFAULT_UNCERTAIN = (
    "vehicle.M",
    "vehicle.D_lin",
    "vehicle.D_quad",
)

#: Output sampling of a campaign case [s] unless the case sets ``dt``. Campaign rows keep
#: metrics, not trajectories; against the Scenario default of 0.05 s it changes the five
#: paper scenarios' metrics by at most 0.03 deg and 0.003 s (below the printed 0.1) and
#: cuts the cost of a baseline case by about a third (analysis/campaign_throughput.md).
CAMPAIGN_DT = 0.2

#: Default ceiling on the number of cases :func:`grid` and :func:`monte_carlo` build
#: (about 30 min of baseline cases on 2 cores, a few hundred MB of case dicts). Pass
#: ``max_cases=`` to go beyond it on purpose.
MAX_CASES = 100_000


# --------------------------------------------------------------------------- names


def parameter_names() -> tuple[str, ...]:
    """Every parameter name a case may use.

    Returns
    -------
    tuple of str
        Scenario fields, fault and detector parameters, ``reference`` and
        ``x0.<state>``, the sea (:data:`SEA_PARAMS`), solver options, ``sample``,
        ``vehicle.<field>``, ``gains.<field>`` and their ``.scale`` forms.
    """
    names = [
        *SCENARIO_PARAMS,
        *FAULT_PARAMS,
        *START_PARAMS,
        *SEA_PARAMS,
        *SOLVER_PARAMS,
        *META_PARAMS,
    ]
    for group, fields in _FIELDS.items():
        names += [f"{group}.{f}" for f in fields]
        names += [f"{group}.{f}.scale" for f in _SCALABLE[group]]
    return tuple(names)


_KNOWN = frozenset(parameter_names())


def _canonical(name: str) -> str:
    """``vehicle__F_lim`` (keyword-argument spelling) -> ``vehicle.F_lim``."""
    return name.replace("__", ".")


def check_name(name: str) -> str:
    """The campaign parameter ``name`` in its dotted spelling, checked.

    Shared by the command-line tools (``auvblocks sweep``, ``auvblocks simulate``) and
    the case builders of this module.

    Parameters
    ----------
    name : str
        A name of :func:`parameter_names`, dotted (``vehicle.F_lim``) or in the
        keyword-argument spelling (``vehicle__F_lim``).

    Returns
    -------
    str
        The dotted name.

    Raises
    ------
    ParameterError
        ``name`` is no campaign parameter; the message suggests close names.
    """
    canon = _canonical(str(name))
    if canon not in _KNOWN:
        close = difflib.get_close_matches(canon, sorted(_KNOWN), n=3)
        hint = f"; did you mean {', '.join(map(repr, close))}?" if close else ""
        raise ParameterError(
            f"unknown parameter {name!r}{hint} (see auvblocks.campaign.parameter_names())"
        )
    return canon


def split_faults(values: Sequence[str], option: str = "--fault") -> tuple[list[str], list[str]]:
    """Fault values as the command line spells them: actuator names and fault specs.

    Shared by ``auvblocks sweep`` and ``auvblocks simulate``.

    Parameters
    ----------
    values : sequence of str
        Each one ``none``, an actuator name (``front``, ``aft``, ``surface``: a total
        loss at the fault time) or a fault spec of
        :func:`auvblocks.blocks.faults.parse_fault` (``kind:actuator@time...``).
    option : str
        The option's name, for the messages.

    Returns
    -------
    names, specs : list of str
        The actuator names (and ``none``) and the fault specs, each in the given order.

    Raises
    ------
    ParameterError
        A value that is neither; a malformed spec (the message names the bad part).
    """
    names, specs = [], []
    for v in values:
        if "@" in v or ":" in v:
            parse_fault(v)  # checked now: the message names the bad part
            specs.append(v)
        elif v in ("none", *ACTUATOR_BY_NAME):
            names.append(v)
        else:
            raise ParameterError(
                f"{option} {v!r}: expected none, front, aft, surface or a fault spec "
                f"({FAULT_SPEC_SYNTAX})"
            )
    return names, specs


def _check_count(value: Any, name: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ParameterError(f"{name} must be an integer, got {value!r}")
    if value < minimum:
        raise ParameterError(f"{name} must be >= {minimum}, got {value}")
    return int(value)


# ----------------------------------------------------------------------- scenarios


def _fault_specs(value: Any) -> tuple:
    """Faults from a spec string (several joined by ``;``) or a list of specs."""
    if isinstance(value, str):
        specs = value.split(";")
    elif isinstance(value, (list, tuple)) and all(isinstance(v, str) for v in value):
        specs = list(value)
    else:
        raise ParameterError(
            "faults must be a fault spec string (several joined by ';') or a list of spec "
            f"strings such as 'loss:aft:0.5@40', got {shown(value)}"
        )
    return tuple(parse_fault(s.strip()) for s in specs if s.strip())


def _fault_value(v: Any) -> Any:
    return None if v is None or (isinstance(v, str) and v.lower() == "none") else v


def _scale_factor(name: str, value: Any) -> float:
    try:
        factor = float(value)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"{name} must be a real factor, got {value!r}") from exc
    if not (math.isfinite(factor) and factor > 0):
        raise ParameterError(f"{name} must be a finite factor > 0, got {value!r}")
    return factor


def _scaled(base: Any, values: dict[str, Any], scales: dict[str, float]) -> Any:
    """``base.replace(...)`` with fields set by ``values``, then multiplied by ``scales``."""
    changes = dict(values)
    for field, factor in scales.items():
        current = changes.get(field, getattr(base, field))
        if isinstance(current, tuple):
            changes[field] = tuple(float(c) * factor for c in current)
        else:
            changes[field] = np.asarray(current, dtype=float) * factor
    return base.replace(**changes)


def build_scenario(case: Mapping[str, Any]) -> Scenario:
    """The :class:`~auvblocks.Scenario` a case describes.

    Parameters
    ----------
    case : mapping
        Parameter name -> value (see the module docstring). Unset fields keep the
        Scenario defaults (Table 2 vehicle and gains, 300 s horizon), except the output
        sampling ``dt``, which defaults to :data:`CAMPAIGN_DT`.

    Returns
    -------
    Scenario
        The scenario, validated by its own constructor.

    Raises
    ------
    ParameterError
        For an unknown name or an invalid value; the message names both.
    """
    scen: dict[str, Any] = {}
    solver: dict[str, Any] = {}
    detector: dict[str, Any] = {}
    x0: dict[str, Any] = {}
    sea: dict[str, Any] = {}
    model = "nominal"
    groups: dict[str, dict[str, Any]] = {"vehicle": {}, "gains": {}}
    scales: dict[str, dict[str, float]] = {"vehicle": {}, "gains": {}}
    for raw, value in case.items():
        name = check_name(raw)
        if name in META_PARAMS:
            continue
        if name in SCENARIO_PARAMS:
            # "none" is the command line's spelling of no fault, of exact sensors
            scen[name] = _fault_value(value) if name in ("fault", "sensors") else value
        elif name == "faults":
            scen["faults"] = _fault_specs(value)
        elif name == "reference":
            scen["reference"] = reference_from_spec(value)
        elif name == "disturbance":
            scen["disturbance"] = None if value in (None, "none") else disturbance_from_spec(value)
        elif name.startswith(("waves.", "current.", "sea.")):
            sea[name] = value
        elif name.startswith("x0."):
            x0[name.split(".", 1)[1]] = value
        elif name.startswith("detector."):
            detector[name.split(".", 1)[1]] = value
        elif name == "model_vehicle":
            if value not in ("nominal", "same"):
                raise ParameterError(f"model_vehicle must be 'nominal' or 'same', got {value!r}")
            model = value
        elif name.startswith("solver."):
            solver[name.split(".", 1)[1]] = value
        else:
            parts = name.split(".")
            if len(parts) == 3:
                scales[parts[0]][parts[1]] = _scale_factor(name, value)
            else:
                groups[parts[0]][parts[1]] = value
    bases = {"vehicle": paper_vehicle, "gains": paper_gains}
    for group, make in bases.items():
        if groups[group] or scales[group]:
            scen[group] = _scaled(make(), groups[group], scales[group])
    if "vehicle" in scen and model == "nominal":
        scen["model_vehicle"] = paper_vehicle()  # plant/model mismatch: the plant varies
    if x0:
        scen["x0"] = x0
    scen.update(_sea(sea))
    if detector:
        scen["detector"] = case_detector(detector, scen)
    if solver:
        scen["solver"] = SolverOptions(**solver)
    if scen.get("fault") is None:
        scen.pop("fault_time", None)  # a fault time means nothing without a fault
    scen.setdefault("dt", CAMPAIGN_DT)
    return Scenario(**scen)


def case_detector(params: Mapping[str, Any], scenario: dict[str, Any]) -> Any:
    """The detector a case's ``detector.*`` parameters describe.

    Parameters
    ----------
    params : mapping
        The ``detector.*`` values without the prefix (``kind``, ``delay``, ...).
    scenario : dict
        The Scenario fields built so far; a model-based detector sets
        ``controller_rate`` there (50 Hz) when the case does not.

    Returns
    -------
    Detector or ModelBasedDetector

    Raises
    ------
    ParameterError
        An unknown kind, or a parameter the kind does not have.
    """
    from ..blocks.detection import ModelBasedDetector
    from ..model.decisions import Cusum
    from ..model.observer import EffectivenessObserver

    params = dict(params)
    kind = params.pop("kind", "ideal")
    if kind not in DETECTOR_KINDS:
        raise ParameterError(
            f"detector.kind must be one of {', '.join(DETECTOR_KINDS)}, got {shown(kind)}"
        )
    if kind == "ideal":
        extra = sorted(set(params) & set(DETECTOR_PARAMS))
        if extra:
            raise ParameterError(
                f"detector.{extra[0]} is a parameter of detector.kind = 'model-based', "
                "not of the ideal detector"
            )
        return Detector(**params)
    if "delay" in params:
        raise ParameterError(
            "detector.delay is the ideal detector's; a model-based detector's delay is "
            "what it measures (drop detector.delay or use detector.kind = 'ideal')"
        )
    values = {**DETECTOR_PARAMS, **{k: v for k, v in params.items() if k in DETECTOR_PARAMS}}
    rate = scenario.setdefault("controller_rate", 50.0)
    if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not rate > 0:
        raise ParameterError(f"controller_rate must be a positive rate [Hz], got {shown(rate)}")
    observer = EffectivenessObserver(
        coriolis=scenario.get("coriolis", "zero"),
        restoring=scenario.get("restoring", "zero"),
        sample_time=1.0 / float(rate),
    )
    return ModelBasedDetector(
        observer=observer,
        decision=Cusum(values["cusum_drift"], values["cusum_threshold"], two_sided=False),
        min_change=values["min_change"],
        threshold=params.get("threshold", 0.0),
        confirm=values["confirm"],
        arm_time=values["arm_time"],
    )


def _sea_state_waves(sea: Mapping[str, Any]) -> dict[str, Any]:
    """``waves.Hs`` and ``waves.Tp`` of a case's ``sea.state`` (empty without one)."""
    if "sea.state" not in sea:
        return {}
    height, period = sea_state(sea["sea.state"])
    out = {"waves.Hs": height, "waves.Tp": period}
    for name, value in out.items():
        given = sea.get(name)
        if given is not None and not (
            isinstance(given, (int, float)) and not isinstance(given, bool) and given == value
        ):
            raise ParameterError(
                f"sea.state = {sea['sea.state']} sets {name} = {value:g}; the case also gives "
                f"{name} = {given!r} (give one or the other)"
            )
    return out


def _sea(sea: Mapping[str, Any]) -> dict[str, Any]:
    """The Scenario fields ``current`` and ``waves`` of a case's sea parameters."""
    out: dict[str, Any] = {}
    waves = {**{k: v for k, v in sea.items() if k.startswith("waves.")}, **_sea_state_waves(sea)}
    if waves:
        kw = {k.split(".", 1)[1]: v for k, v in waves.items()}
        missing = [f"waves.{k}" for k in ("Hs", "Tp") if k not in kw]
        if missing:
            raise ParameterError(
                f"waves need waves.Hs and waves.Tp (or sea.state); {', '.join(missing)} missing"
            )
        if not (isinstance(kw["Hs"], (int, float)) and kw["Hs"] == 0):
            out["waves"] = Waves(**kw)  # Hs = 0 is calm water: no waves
    current = {k.split(".", 1)[1]: v for k, v in sea.items() if k.startswith("current.")}
    if current:
        out["current"] = Current(**current)
    return out


# ------------------------------------------------------------------------ case keys


def _plain(value: Any, name: str) -> Any:
    """A JSON-able copy of a case value: numbers, strings, None and lists of those."""
    if value is None or isinstance(value, (bool, np.bool_, str)):
        return value.item() if isinstance(value, np.bool_) else value
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value)
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_plain(v, name) for v in np.asarray(value, dtype=object).tolist()]
    raise ParameterError(
        f"case value of {name} must be a number, a string, None or a sequence of those "
        f"(it goes into the results table), got {type(value).__name__}"
    )


def _key_form(value: Any) -> Any:
    """Numbers as floats (40 and 40.0 are one case), -0.0 as 0.0, lists recursively."""
    if isinstance(value, list):
        return [_key_form(v) for v in value]
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value) + 0.0
    return value


def case_key(case: Mapping[str, Any]) -> str:
    """A stable name of a case: a hash of its canonical description.

    Parameters
    ----------
    case : mapping
        A case as :func:`normalise_case` returns it (canonical names).

    Returns
    -------
    str
        16 hex digits of the SHA-256 of the case as canonical JSON (sorted names,
        numbers as floats): the same on every machine, Python version and run, and
        independent of the order of the names and of ``40`` versus ``40.0``.
    """
    canon = {str(k): _key_form(_plain(v, str(k))) for k, v in case.items()}
    text = json.dumps(canon, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(("auvblocks-case/1:" + text).encode()).hexdigest()[:16]


def normalise_case(case: Mapping[str, Any], index: int | None = None) -> dict[str, Any]:
    """A case with canonical names and values, checked by building its scenario.

    Parameters
    ----------
    case : mapping
        Parameter name -> value; ``__`` may stand for ``.`` in a name.
    index : int, optional
        Position of the case in its campaign, for the error message.

    Returns
    -------
    dict
        Dotted names; ``fault`` ``"none"`` for no fault (with ``fault_time`` 0.0); at
        sea, ``seed`` (0 unless given) and the ``waves.Hs``, ``waves.Tp`` of a
        ``sea.state``; values as given otherwise.

    Raises
    ------
    ParameterError
        An unknown name, a value the scenario refuses, or a value that cannot go
        into the results table; the message names the case.
    """
    where = f"case {index}" if index is not None else "case"
    if not isinstance(case, Mapping):
        raise ParameterError(f"{where} must be a mapping of parameter names to values")
    out = {check_name(k): v for k, v in case.items()}
    if "fault" in out:
        out["fault"] = _fault_value(out["fault"]) or "none"
        if out["fault"] == "none":
            out["fault_time"] = 0.0
    try:
        if any(k.startswith(("waves.", "current.", "sea.")) for k in out):
            out.update(_sea_state_waves(out))  # the row carries the sea it stands for
            out.setdefault("seed", 0)  # what a run at sea without a seed uses
        if out.get("sensors") not in (None, "none") or out.get("controller_jitter"):
            out.setdefault("seed", 0)  # the row carries the seed of its noise
        for k, v in out.items():
            _plain(v, k)
        build_scenario(out)
    except ParameterError as exc:
        raise ParameterError(f"{where} {out}: {exc}") from exc
    return out


def check_cases(cases: Iterable[Mapping[str, Any]]) -> tuple[list[dict[str, Any]], list[str]]:
    """Normalise every case and name it; refuse a case given twice.

    Parameters
    ----------
    cases : iterable of mapping
        The campaign, as from :func:`grid` or :func:`monte_carlo`, or hand-made.

    Returns
    -------
    cases : list of dict
        As :func:`normalise_case` returns them, in the order given.
    keys : list of str
        Their :func:`case_key`.

    Raises
    ------
    ParameterError
        An invalid case, or two cases with the same key (the same scenario twice).
    """
    out = [normalise_case(c, i) for i, c in enumerate(cases)]
    keys = [case_key(c) for c in out]
    first: dict[str, int] = {}
    for i, k in enumerate(keys):
        if k in first:
            raise ParameterError(
                f"cases {first[k]} and {i} are the same case ({out[i]}); a campaign runs "
                "each case once (give Monte Carlo repeats a distinct 'sample')"
            )
        first[k] = i
    return out, keys


# ---------------------------------------------------------------- grid, Monte Carlo


def _axis(name: str, values: Any) -> list:
    if isinstance(values, str) or not isinstance(values, Iterable):
        values = [values]
    values = list(values)
    if not values:
        raise ParameterError(f"{name} must have at least one value, got an empty list")
    return values


def _refuse_above(count: int, max_cases: int, what: str) -> None:
    if count > max_cases:
        raise ParameterError(
            f"{what} would make {count} cases, more than max_cases={max_cases}; pass a "
            f"larger max_cases= to run a campaign that size on purpose"
        )


def grid(
    params: Mapping[str, Any] | None = None, *, max_cases: int = MAX_CASES, **axes: Any
) -> list[dict[str, Any]]:
    """Every combination of the given parameter values (a full factorial design).

    Parameters
    ----------
    params : mapping, optional
        Parameter name -> value or sequence of values; use this for dotted names
        (``{"vehicle.F_lim": [40, 50]}``).
    max_cases : int
        Ceiling on the product of the axis lengths (default :data:`MAX_CASES`).
    **axes
        The same as keywords; ``__`` stands for ``.`` (``vehicle__F_lim=[40, 50]``).
        A string or scalar is a one-value axis.

    Returns
    -------
    list of dict
        The cases, in the order of ``itertools.product`` over the axes as given.
        Cases without a fault ignore ``fault_time``, so duplicates are dropped.

    Raises
    ------
    ParameterError
        Unknown name, empty axis, more than ``max_cases`` combinations, or a
        combination that is not a valid Scenario (e.g. ``fault_time >= duration``);
        raised before anything runs.

    Examples
    --------
    >>> cases = grid(fault=["aft", "surface"], fault_time=[25.0, 50.0],
    ...              controller=["baseline", "proposed"])
    >>> len(cases)
    8
    """
    max_cases = _check_count(max_cases, "max_cases", 1)
    merged = {**(params or {}), **axes}
    names = [check_name(k) for k in merged]
    if len(set(names)) != len(names):
        raise ParameterError(f"a parameter is given twice: {list(merged)}")
    values = [_axis(n, v) for n, v in zip(names, merged.values(), strict=True)]
    _refuse_above(math.prod(len(v) for v in values), max_cases, "grid")
    cases, seen = [], set()
    for combo in itertools.product(*values):
        case = normalise_case(dict(zip(names, combo, strict=True)), len(cases))
        key = case_key(case)
        if key not in seen:
            seen.add(key)
            cases.append(case)
    return cases


def _scale_names(uncertain: Sequence[str]) -> list[str]:
    if isinstance(uncertain, str):
        uncertain = [uncertain]
    names = []
    for u in uncertain:
        canon = _canonical(str(u))
        parts = canon.split(".")
        if len(parts) != 2 or parts[0] not in _SCALABLE or parts[1] not in _SCALABLE[parts[0]]:
            raise ParameterError(
                f"uncertain field {u!r} is not a numeric vehicle.<field> or gains.<field>; "
                f"choose from {[f'{g}.{f}' for g, fs in _SCALABLE.items() for f in fs]}"
            )
        names.append(f"{canon}.scale")
    if len(set(names)) != len(names):
        raise ParameterError(f"an uncertain field is given twice: {list(uncertain)}")
    return names


def _check_spread(spread: Any) -> float:
    try:
        value = float(spread)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"spread must be a real number in [0, 1), got {spread!r}") from exc
    if not 0.0 <= value < 1.0:
        raise ParameterError(f"spread must be in [0, 1), got {value}")
    return value


def monte_carlo(
    n: int,
    seed: int = 0,
    *,
    spread: float = 0.2,
    uncertain: Sequence[str] = DEFAULT_UNCERTAIN,
    params: Mapping[str, Any] | None = None,
    max_cases: int = MAX_CASES,
    seeds: bool = False,
    **axes: Any,
) -> list[dict[str, Any]]:
    """Seeded random perturbations of the vehicle (and optionally gains), crossed with a grid.

    Sample ``i`` multiplies each field in ``uncertain`` by its own factor drawn
    uniformly from [1 - spread, 1 + spread] (one factor per field: a scaled M
    stays symmetric positive definite). Every sample is run for every
    combination of ``axes``, so the controllers are compared on the same
    vehicles (a paired design). With ``seeds=True`` sample ``i`` also gets its own
    run seed (:func:`run_seed`): its sea, current and noise, again the same for every
    combination (common random numbers); ``uncertain=()`` then varies the sea alone.

    Parameters
    ----------
    n : int
        Number of samples (>= 0).
    seed : int
        Seed of ``numpy.random.default_rng``; the same seed gives the same cases.
    spread : float
        Half-width of the uniform factor distribution, 0 <= spread < 1 (0.2: +-20 %).
    uncertain : sequence of str
        Fields to perturb, as ``vehicle.<field>`` or ``gains.<field>``.
    params : mapping, optional
        Grid axes with dotted names, as for :func:`grid`.
    max_cases : int
        Ceiling on ``n`` times the number of grid combinations (default
        :data:`MAX_CASES`); checked before anything is drawn.
    seeds : bool
        Give each sample the run seed :func:`run_seed` ``(seed, i)`` (a ``seed``
        column); refused when ``seed`` is also a grid axis.
    **axes
        Grid axes as keywords, as for :func:`grid`.

    Returns
    -------
    list of dict
        ``n * len(grid(...))`` cases, each with a ``sample`` number, a
        ``<field>.scale`` factor for every uncertain field and, with ``seeds``, a
        ``seed``.

    Raises
    ------
    ParameterError
        A bad count, seed, spread or field, more than ``max_cases`` cases, or an
        invalid grid; the message names the argument.
    """
    n = _check_count(n, "Monte Carlo count n", 0)
    max_cases = _check_count(max_cases, "max_cases", 1)
    _refuse_above(n, max_cases, f"monte_carlo(n={n})")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ParameterError(f"seed must be a non-negative integer, got {seed!r}")
    spread = _check_spread(spread)
    scale_names = _scale_names(uncertain)
    base = grid(params, max_cases=max_cases, **axes)
    _refuse_above(n * len(base), max_cases, f"monte_carlo(n={n}) x {len(base)} grid cases")
    if not isinstance(seeds, bool):
        raise ParameterError(f"seeds must be True or False, got {seeds!r}")
    clash = [s for s in scale_names if any(s in c for c in base)]
    given = {_canonical(str(k)) for k in {**(params or {}), **axes}}
    clash += ["seed"] if seeds and "seed" in given else []
    if clash:
        raise ParameterError(f"{clash} are both grid axes and uncertain fields")
    rng = np.random.default_rng(int(seed))
    factors = rng.uniform(1.0 - spread, 1.0 + spread, size=(n, len(scale_names)))
    cases = []
    for i in range(n):
        draw = {s: float(f) for s, f in zip(scale_names, factors[i], strict=True)}
        if seeds:
            draw["seed"] = run_seed(seed, i)
        for case in base:
            cases.append(normalise_case({"sample": i, **case, **draw}, len(cases)))
    return cases


def run_seed(seed: int, sample: int) -> int:
    """The run seed of Monte Carlo sample ``sample`` of a campaign seeded ``seed``.

    A hash of both (:func:`auvblocks.model.random.stream_key` of ``(seed,
    "monte_carlo", sample)``) cut to 52 bits, so it is exact as a float too (the case
    key reads numbers as floats): samples get unrelated seeds, and the same
    ``(seed, sample)`` the same seed on every machine.

    Parameters
    ----------
    seed : int
        The campaign's Monte Carlo seed (>= 0).
    sample : int
        The sample number (>= 0).

    Returns
    -------
    int
        In [0, 2**52).
    """
    sample = _check_count(sample, "sample", 0)
    return stream_key(seed, "monte_carlo", sample) >> 12


# ---------------------------------------------------------------------------- ranges


#: A number as ``parse_range`` reads it: ASCII digits, an optional sign, point and
#: exponent. Python's ``float`` also takes other scripts' digits (``"١٢"``) and
#: underscores (``"1_000"``); a command line must not read those silently.
_NUMBER = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?", re.ASCII)


def _number(text: str, spec: str, name: str) -> float:
    text = text.strip()
    if not _NUMBER.fullmatch(text):
        raise ParameterError(
            f"{name} {spec!r}: {text!r} is not a number (ASCII digits with an optional sign, "
            f"point and exponent; expected start:stop:step, a,b,c or one number)"
        )
    v = float(text)
    if not math.isfinite(v):
        raise ParameterError(f"{name} {spec!r}: {text!r} is not finite")
    return v


#: Most values :func:`parse_range` returns.
MAX_RANGE_VALUES = 10_000


def parse_range(spec: str, name: str = "value") -> list[float]:
    """Parse ``start:stop:step`` (stop included), ``a,b,c`` or a single number.

    Parameters
    ----------
    spec : str
        ``"10:150:10"`` -> 10, 20, ..., 150; ``"25,50"`` -> 25, 50; ``"40"`` -> 40.
    name : str
        The option being parsed, for error messages.

    Returns
    -------
    list of float
        The values, in order.

    Raises
    ------
    ParameterError
        Not numbers (only ASCII digits are numbers here: no other scripts' digits,
        no ``_`` separators), a step <= 0, stop < start, or more than
        :data:`MAX_RANGE_VALUES` values.
    """
    text = str(spec).strip()
    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise ParameterError(
                f"{name} {spec!r}: a range is start:stop:step (three numbers), got "
                f"{len(parts)} part(s)"
            )
        start, stop, step = (_number(p, spec, name) for p in parts)
        if step <= 0:
            raise ParameterError(f"{name} {spec!r}: step must be > 0, got {step}")
        if stop < start:
            raise ParameterError(f"{name} {spec!r}: stop {stop} is before start {start}")
        span = (stop - start) / step  # inf for 0:1e300:1e-300
        if not span < MAX_RANGE_VALUES:
            raise ParameterError(
                f"{name} {spec!r}: {span + 1:.3g} values (more than {MAX_RANGE_VALUES:,})"
            )
        count = int(math.floor(span + 1e-9)) + 1
        values = [float(round(start + k * step, 12)) for k in range(count)]
        if len(set(values)) < count:
            raise ParameterError(
                f"{name} {spec!r}: the step {step:g} is below the resolution of the values"
            )
        return values
    if not text:
        raise ParameterError(f"{name}: empty value")
    return [_number(p, spec, name) for p in text.split(",")]
