"""``auvblocks simulate``: one run, written to a folder.

``auvblocks simulate [scenario options] --out DIR`` simulates one scenario and writes

``timeseries.csv``
    ``time`` [s] and every output of the closed loop, one row per sample (SI units,
    angles in rad). At an event time (a reference corner, a fault onset) there are
    two rows with the same time: the values just before and just after it.
``timeseries.parquet``
    The same table, when pyarrow is installed, with the scenario in the file's
    metadata (key ``auvblocks.scenario``, the JSON of ``scenario.json``).
``scenario.json``
    What was run: the scenario's parameters (the campaign vocabulary of
    :func:`auvblocks.campaign.parameter_names`; give the file back with
    ``--scenario``), the full :class:`~auvblocks.Scenario` as text and the version.
``metrics.json``
    The paper's metrics (:class:`~auvblocks.PaperMetrics`, with the settling times
    counted from the fault), saturation, detection and the run's cost.
``scope.png``
    Depth, pitch, actuator outputs and declared effectiveness against time, fault
    onsets marked.

The scenario comes from the options -- the scenario options of ``auvblocks sweep``,
one value each -- or from ``--scenario FILE`` (TOML or JSON: parameter names to
values; tables are dotted names, ``[vehicle] F_lim = 45`` is ``vehicle.F_lim``),
the options overriding the file. Constant-depth flight: ``--reference hold:10``
starts the vehicle at 10 m (``--initial z=...`` to start elsewhere). A declared
disturbance: ``--disturbance pulse:40:45:M=20`` (a 20 N m pitch moment from 40 to 45 s).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .. import __version__
from .._checks import writable_folder
from ..blocks.disturbance import DISTURBANCE_SPEC_SYNTAX
from ..blocks.faults import FAULT_SPEC_SYNTAX
from ..blocks.reference import REFERENCE_SPEC_SYNTAX, HoldReference
from ..blocks.sensors import SENSOR_PRESETS
from ..campaign.cases import build_scenario, check_name, normalise_case, split_faults
from ..campaign.cli import ascii_float, ascii_int
from ..exceptions import ParameterError
from ..model.allocation import ALLOCATION_METHODS
from ..sim.metrics import paper_metrics
from ..sim.simulate import X0_BOUNDS, simulate

#: What ``auvblocks simulate --help`` prints first (plain text).
DESCRIPTION = """\
Simulate one scenario and write its files to --out DIR:
  timeseries.csv      time [s] and every output (SI units, angles in rad; two rows
                      at an event time: just before and just after it)
  timeseries.parquet  the same, with the scenario in its metadata (needs pyarrow)
  scenario.json       the parameters (reusable with --scenario) and the full scenario
  metrics.json        the paper's metrics (settling from t = 0 as in its tables, and
                      *_after_fault_s from the fault), saturation, detection, cost
  scope.png           depth, pitch, actuator outputs, declared effectiveness

The scenario: the options below (one value each, as for auvblocks sweep), over a
--scenario FILE (TOML or JSON, NAME = VALUE; a [vehicle] table is vehicle.NAME).
Constant-depth flight: --reference hold:10 (starts at 10 m unless --initial z=...).
A disturbance: --disturbance pulse:40:45:M=20 (20 N m in pitch from 40 to 45 s).
"""

__all__ = [
    "DESCRIPTION",
    "FILES",
    "add_arguments",
    "case_from_args",
    "read_scenario_file",
    "run",
    "scope_figure",
]

#: What ``auvblocks simulate`` writes (``timeseries.parquet`` only with pyarrow).
FILES = ("timeseries.csv", "timeseries.parquet", "scenario.json", "metrics.json", "scope.png")
#: Output sampling of a single run unless the scenario sets ``dt`` [s] (the Scenario default).
SIMULATE_DT = 0.05


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``auvblocks simulate`` to a parser.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The sub-command's parser.
    """
    add = parser.add_argument
    add(
        "--scenario",
        metavar="FILE",
        help="a TOML or JSON file of scenario parameters (NAME = VALUE, as for --param); "
        "the options below override it",
    )
    add("--controller", choices=["baseline", "proposed"], help="controller (baseline)")
    add(
        "--fault",
        action="append",
        metavar="FAULT",
        help="a total loss at --fault-time (front, aft, surface, none) or a fault spec "
        f"({FAULT_SPEC_SYNTAX}) such as loss:aft@50 (repeatable; default none)",
    )
    add("--fault-time", type=ascii_float, metavar="SECONDS", help="onset of a --fault NAME [s]")
    add("--duration", type=ascii_float, metavar="SECONDS", help="horizon [s] (300)")
    add(
        "--actuator-model",
        choices=["filter_then_saturate", "saturate_then_filter"],
        help="actuator reading (filter_then_saturate)",
    )
    add("--allocation", choices=sorted(ALLOCATION_METHODS), help="allocation method")
    add(
        "--detector",
        choices=["ideal", "model-based"],
        help="fault detection: ideal (the paper's, from the true faults; the default) or "
        "model-based (an observer of the commands and the measurements, CUSUM decisions, "
        "isolation; it runs digitally at --controller-rate, 50 Hz unless set, which makes "
        "the whole controller digital at that rate); its parameters "
        "as --param detector.min_change=0.2, detector.confirm=0.5, detector.arm_time=0, "
        "detector.cusum_drift=0.5, detector.cusum_threshold=10, detector.threshold=0",
    )
    add(
        "--detection-delay",
        type=ascii_float,
        metavar="SECONDS",
        help="the ideal detector's delay [s] (0)",
    )
    add("--speed", type=ascii_float, metavar="M/S", help="surge speed [m/s] (0: hover)")
    add(
        "--controller-rate",
        type=ascii_float,
        metavar="HZ",
        help="run the controller and the allocation digitally at this rate [Hz] "
        "(default: the continuous controller)",
    )
    add(
        "--controller-delay",
        type=ascii_float,
        metavar="SECONDS",
        help="computation delay of the digital controller [s], 0 to 1/rate (0)",
    )
    add(
        "--actuator-feedback",
        choices=["true", "model", "measured"],
        help="what the saturation-aware law reads as F and F_dot (true)",
    )
    add(
        "--sensors",
        metavar="SUITE",
        help="what the controller measures: none (the exact state, the default) or a preset "
        f"({', '.join(SENSOR_PRESETS)}); sensor faults such as bias:depth:0.5@60 need it",
    )
    add(
        "--reference",
        metavar="SPEC",
        help=f"reference: {REFERENCE_SPEC_SYNTAX} (default the paper's ramp to 50 m in 5 s); "
        "a hold starts the vehicle at its depth unless --initial sets z",
    )
    add(
        "--disturbance",
        metavar="SPEC",
        help=f"a declared disturbance [N, N m]: {DISTURBANCE_SPEC_SYNTAX}",
    )
    add("--seed", type=ascii_int, metavar="N", help="the run's seed (sea, sensor noise; default 0)")
    add(
        "--initial",
        action="append",
        metavar="STATE=VALUE",
        help=f"initial plant state, e.g. z=10 (repeatable; {' '.join(X0_BOUNDS)}; "
        "m, rad, m/s, rad/s)",
    )
    add(
        "--param",
        action="append",
        metavar="NAME=VALUE",
        help="any other scenario parameter, e.g. vehicle.F_lim=45 or solver.rtol=1e-8 (repeatable)",
    )
    add(
        "--out",
        metavar="DIR",
        help="write timeseries.csv (and .parquet), scenario.json, metrics.json and scope.png "
        "here (required)",
    )


# ------------------------------------------------------------------------ the case


def _flatten(doc: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in doc.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(_flatten(value, f"{name}."))
        else:
            out[name] = value
    return out


def read_scenario_file(path: str | Path) -> dict[str, Any]:
    """The scenario parameters of a TOML or JSON file.

    Parameters
    ----------
    path : path
        A ``.toml`` file (``controller = "baseline"``, ``faults = ["loss:aft@50"]``,
        ``[vehicle]`` / ``F_lim = 45`` ...), or a ``.json`` file: the same mapping, or
        a ``scenario.json`` that ``auvblocks simulate`` wrote.

    Returns
    -------
    dict
        Parameter name -> value (dotted names), unchecked.

    Raises
    ------
    ParameterError
        The file cannot be read or parsed, or is not a mapping.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ParameterError(f"--scenario {str(path)!r} cannot be read: {exc}") from None
    try:
        if path.suffix.lower() == ".json":
            doc = json.loads(text)
            if isinstance(doc, dict) and "parameters" in doc and "format" in doc:
                doc = doc["parameters"]
        else:
            doc = tomllib.loads(text)
    except ValueError as exc:  # JSONDecodeError and TOMLDecodeError are ValueErrors
        raise ParameterError(f"--scenario {str(path)!r} is not valid: {exc}") from None
    if not isinstance(doc, dict):
        raise ParameterError(f"--scenario {str(path)!r} must hold a table of NAME = VALUE")
    return _flatten(doc)


def _pairs(values: list[str] | None, option: str) -> dict[str, str]:
    out = {}
    for text in values or []:
        if "=" not in text:
            raise ParameterError(f"{option} {text!r}: expected NAME=VALUE")
        name, value = text.split("=", 1)
        out[name.strip()] = value
    return out


def _one_value(name: str, text: str, option: str) -> Any:
    """A --param or --initial value: an ASCII number (an int if written as one) or a string."""
    for convert in (ascii_int, ascii_float):
        try:
            return convert(text)
        except argparse.ArgumentTypeError:
            pass
    if option == "--initial":
        raise ParameterError(f"--initial {name}={text!r}: not a number")
    return text.strip()  # a method, a model, a fault or reference spec: checked by the scenario


def case_from_args(args: argparse.Namespace) -> dict[str, Any]:
    """The scenario parameters that ``auvblocks simulate`` options describe, checked.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options (see :func:`add_arguments`).

    Returns
    -------
    dict
        Parameter name -> value, as :func:`auvblocks.campaign.cases.normalise_case`
        returns it (``dt`` is 0.05 s unless set).

    Raises
    ------
    ParameterError
        A malformed option, a bad file or an invalid scenario; the message names it.
    """
    case = {} if args.scenario is None else read_scenario_file(args.scenario)
    case = {check_name(k): v for k, v in case.items()}
    for name, text in _pairs(args.param, "--param").items():
        case[check_name(name)] = _one_value(name, text, "--param")
    direct = {
        "controller": args.controller,
        "duration": args.duration,
        "actuator_model": args.actuator_model,
        "allocation": args.allocation,
        "detector.kind": args.detector,
        "detector.delay": args.detection_delay,
        "speed": args.speed,
        "reference": args.reference,
        "sensors": args.sensors,
        "disturbance": args.disturbance,
        "seed": args.seed,
        "controller_rate": args.controller_rate,
        "controller_delay": args.controller_delay,
        "actuator_feedback": args.actuator_feedback,
    }
    case.update({k: v for k, v in direct.items() if v is not None})
    if args.fault:
        names, specs = split_faults(args.fault)
        if len([n for n in names if n != "none"]) > 1:
            raise ParameterError(
                "--fault: one actuator name per run (a total loss at --fault-time); give "
                "further faults as specs such as loss:front@60"
            )
        named = [n for n in names if n != "none"]
        case.pop("fault", None)
        if named:
            case["fault"] = named[0]
        if specs:
            case["faults"] = ";".join(specs)
    if args.fault_time is not None:
        if "fault" not in case:
            raise ParameterError(
                "--fault-time is the onset of a --fault NAME (front, aft, surface); a fault "
                "spec carries its own time (loss:aft@50)"
            )
        case["fault_time"] = args.fault_time
    elif "fault" in case and "fault_time" not in case:
        raise ParameterError(f"--fault {case['fault']} needs --fault-time (or a spec: loss:aft@50)")
    for name, text in _pairs(args.initial, "--initial").items():
        if name not in X0_BOUNDS:
            raise ParameterError(
                f"--initial {name}: not a plant state; expected one of {', '.join(X0_BOUNDS)}"
            )
        case[f"x0.{name}"] = _one_value(name, text, "--initial")
    case.setdefault("dt", SIMULATE_DT)
    scenario = build_scenario(case)  # names the bad parameter
    if isinstance(scenario.reference, HoldReference) and "x0.z" not in case:
        case["x0.z"] = scenario.reference.depth  # constant-depth flight from t = 0
    return normalise_case(case)


# -------------------------------------------------------------------------- outputs


def scope_figure(resp: Any) -> Any:
    """The scope of one run: depth, pitch, actuator outputs, declared effectiveness.

    Parameters
    ----------
    resp : ScenarioResponse
        A response of :func:`auvblocks.simulate`.

    Returns
    -------
    matplotlib.figure.Figure
        Four panels against time [s] (matplotlib's object API; pyplot is not touched),
        each fault onset a dotted vertical line.
    """
    import numpy as np
    from matplotlib.figure import Figure

    from ..sim.metrics import signal

    t = np.asarray(resp.time)
    fig = Figure(figsize=(10, 9), layout="constrained")
    axes = fig.subplots(4, 1, sharex=True)
    panels = [
        ("depth [m]", [("z", 1.0), ("z_d", 1.0)]),
        ("pitch [deg]", [("theta", 180 / np.pi), ("theta_d", 180 / np.pi)]),
        ("actuator output [N, N m]", [("F_f", 1.0), ("F_a", 1.0), ("M_y", 1.0)]),
        ("declared effectiveness [-]", [("k_hat_f", 1.0), ("k_hat_a", 1.0), ("k_hat_y", 1.0)]),
    ]
    labels = set(resp.output_labels)
    onsets = sorted({f.at for f in resp.scenario.all_faults})
    for ax, (ylabel, names) in zip(axes, panels, strict=True):
        for name, scale in names:
            if name in labels:
                ax.plot(t, scale * signal(resp, name), lw=1.2, label=name)
        for at in onsets:
            ax.axvline(at, color="0.3", ls=":", lw=1.2)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    axes[0].invert_yaxis()  # depth grows downwards
    axes[-1].set_xlabel("t [s]")
    faults = ", ".join(
        f"{type(f).__name__} {f.actuator} at {f.at:g} s" for f in resp.scenario.all_faults
    )
    fig.suptitle(f"auvblocks simulate: {resp.scenario.name} ({faults or 'no fault'})", fontsize=10)
    return fig


def _finite_or_none(value: Any) -> Any:
    import math

    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite_or_none(v) for k, v in value.items()}
    return value


def write_run(resp: Any, case: Mapping[str, Any], folder: Path) -> dict[str, Path]:
    """Write the files of one run (see the module docstring) into ``folder``.

    Parameters
    ----------
    resp : ScenarioResponse
        The run.
    case : mapping
        Its scenario parameters (``scenario.json``).
    folder : pathlib.Path
        An existing, writable folder.

    Returns
    -------
    dict
        File name -> path, for the files written.
    """
    import numpy as np

    written: dict[str, Path] = {}
    sc = resp.scenario
    meta = {
        "format": "auvblocks-simulate/1",
        "auvblocks": __version__,
        "parameters": dict(case),
        "scenario": repr(sc),
    }
    path = folder / "scenario.json"
    path.write_text(json.dumps(meta, indent=2) + "\n")
    written[path.name] = path

    columns = ["time", *resp.output_labels]
    data = np.column_stack([np.asarray(resp.time), np.asarray(resp.outputs).T])
    path = folder / "timeseries.csv"
    with path.open("w") as f:  # repr: the shortest text that reads back as the same float
        f.write(",".join(columns) + "\n")
        f.writelines(",".join(map(repr, row)) + "\n" for row in data.tolist())
    written[path.name] = path
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        pass
    else:
        table = pa.table({c: data[:, i] for i, c in enumerate(columns)})
        table = table.replace_schema_metadata({"auvblocks.scenario": json.dumps(meta)})
        path = folder / "timeseries.parquet"
        pq.write_table(table, path)
        written[path.name] = path

    metrics = {
        "paper": paper_metrics(resp).as_dict(),
        "saturation": resp.saturation.as_dict(),
        "detection": {
            "detector": "ideal" if getattr(sc.detector, "uses_truth", True) else "model-based",
            **resp.detection.as_dict(),
        },
        "run": {
            "nfev": int(resp.nfev),
            "wall_time_s": float(resp.wall_time),
            "solver": sc.solver.method,
            "rtol": sc.solver.rtol,
            "atol": sc.solver.atol,
            "samples": int(np.asarray(resp.time).size),
        },
        "notes": (
            "SI units (angles in the pitch metrics in deg); null: does not exist "
            "(no fault, never settled). depth_settling_s and pitch_settling_s count from "
            "t = 0 (the paper's Tables 3-4), the *_after_fault_s settling times from the "
            "first fault onset. detection: detection_time is when the declaration "
            "starts, reconfiguration_window_s the detection delay, isolated_actuator "
            "0 front, 1 aft, 2 surface, false_alarms the declarations before the "
            "first fault."
        ),
    }
    path = folder / "metrics.json"
    path.write_text(json.dumps(_finite_or_none(metrics), indent=2, allow_nan=False) + "\n")
    written[path.name] = path

    path = folder / "scope.png"
    scope_figure(resp).savefig(path, dpi=100)
    written[path.name] = path
    return written


def run(args: argparse.Namespace) -> int:
    """Body of ``auvblocks simulate``: check the options and the folder, run, write.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options (see :func:`add_arguments`).

    Returns
    -------
    int
        0. A bad option, scenario or folder raises an ``AuvblocksError`` (one line,
        exit code 2), before the folder is created.
    """
    if args.out is None:
        raise ParameterError("simulate needs --out DIR, the folder for the run's files")
    if not args.out.strip():
        raise ParameterError("--out is empty: name the folder (use '.' for the current one)")
    case = case_from_args(args)
    scenario = build_scenario(case)
    path = Path(args.out)
    existed = path.exists()
    folder = writable_folder(path, "--out")
    try:
        resp = simulate(scenario)
    except BaseException:
        if not existed:
            with contextlib.suppress(OSError):
                folder.rmdir()
        raise
    written = write_run(resp, case, folder)
    print(paper_metrics(resp))
    print(
        f"{scenario.name}: {resp.nfev} right-hand-side evaluations in {resp.wall_time:.2f} s; "
        f"wrote {', '.join(str(p) for p in written.values())}",
        file=sys.stdout,
    )
    return 0
