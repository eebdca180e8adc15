"""``auvblocks sweep``: fault campaigns and Monte Carlo studies from the command line.

``auvblocks sweep [case options] --out DIR`` starts a campaign in DIR (refused if DIR
already holds one); ``auvblocks sweep --resume DIR`` continues it, with the cases
recorded in ``DIR/campaign.json`` (case options are refused then; execution options
such as ``--workers``, ``--dask`` and ``--case-timeout`` may change). The folder is
checked -- created and written to -- before anything runs; a bad option or folder is
one line on stderr and exit code 2, an interrupted campaign exit code 130 with its
finished rows kept. With ``--detector``, the detection summary (``DIR/detection.json``)
and, when ``detector.cusum_threshold`` is an axis, the ROC (``DIR/roc.json``,
``DIR/roc.png``) are written next to the results (:mod:`auvblocks.campaign.detection`;
``auvblocks detection DIR`` recomputes them with other options).
"""

from __future__ import annotations

import argparse
import contextlib
import math
import re
import signal
import sys
from pathlib import Path
from typing import Any

from ..blocks.disturbance import DISTURBANCE_SPEC_SYNTAX
from ..blocks.reference import REFERENCE_SPEC_SYNTAX
from ..exceptions import AuvblocksError, ParameterError
from ..model.allocation import ALLOCATION_METHODS
from .cases import (
    DEFAULT_UNCERTAIN,
    MAX_CASES,
    check_name,
    grid,
    monte_carlo,
    parse_range,
    split_faults,
)
from .execution import check_workers, dask_executor, sweep
from .output import JOURNAL, prepare_out, read_manifest, summary_figure

__all__ = [
    "add_arguments",
    "ascii_float",
    "ascii_int",
    "cases_from_args",
    "integers_if_written_so",
    "run",
]

#: Options that describe the cases (refused with --resume, which reads them from DIR).
CASE_OPTIONS = (
    "fault",
    "fault_time",
    "controller",
    "duration",
    "actuator_model",
    "param",
    "monte_carlo",
    "seed",
    "spread",
    "uncertain",
    "max_cases",
    "detection_delay",
    "detector",
    "allocation",
    "reference",
    "sensors",
    "disturbance",
    "run_seeds",
)


#: An integer as an option or --param value (a --param integer stays an int:
#: solver.max_evaluations must be one).
_INTEGER = re.compile(r"\s*[+-]?\d+\s*", re.ASCII)
_FLOAT = re.compile(r"\s*[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?\s*", re.ASCII)


def ascii_float(text: str) -> float:
    """An option's number, ASCII only (``float`` also reads ``"١٢"`` and ``"1_000"``).

    Parameters
    ----------
    text : str
        The option's value.

    Returns
    -------
    float
        The number (finite: ``1e999`` is refused).

    Raises
    ------
    argparse.ArgumentTypeError
        Not an ASCII decimal number, or not finite.
    """
    if not _FLOAT.fullmatch(text):
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a number (ASCII digits, optional sign, point and exponent)"
        )
    value = float(text)
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not finite")
    return value


def ascii_int(text: str) -> int:
    """An option's integer, ASCII digits only (``int`` also reads ``"١٢"`` and ``"1_000"``).

    Parameters
    ----------
    text : str
        The option's value.

    Returns
    -------
    int

    Raises
    ------
    argparse.ArgumentTypeError
        Not an ASCII decimal integer.
    """
    if not _INTEGER.fullmatch(text):
        raise argparse.ArgumentTypeError(
            f"{text!r} is not an integer (ASCII digits, optional sign)"
        )
    return int(text)


def _add_case_options(parser: argparse.ArgumentParser) -> None:
    add = parser.add_argument
    add(
        "--fault",
        action="append",
        metavar="FAULT",
        help="a total loss at --fault-time (none, front, aft, surface) or a fault spec "
        "KIND:TARGET[:VALUE]@WHEN such as loss:aft:0.5@40 or stuck:surface@33 "
        "(repeatable; default aft and surface)",
    )
    add(
        "--detector",
        action="append",
        choices=["ideal", "model-based"],
        help="fault detection (repeatable: a grid axis): ideal (the paper's, the default) or "
        "model-based (observer, CUSUM, isolation from the commands and the measurements, "
        "at --param controller_rate, 50 Hz unless set); its parameters as grid axes, e.g. "
        "--param detector.cusum_threshold=5,10 (also detector.cusum_drift, "
        "detector.min_change, detector.confirm, detector.threshold); writes the detection "
        "summary DIR/detection.json and, with detector.cusum_threshold as an axis, the ROC "
        "DIR/roc.json and DIR/roc.png (auvblocks detection DIR recomputes them)",
    )
    add(
        "--detection-delay",
        action="append",
        metavar="SPEC",
        help="the ideal detector's delay [s]: start:stop:step, a,b or one number (repeatable)",
    )
    add(
        "--allocation",
        action="append",
        choices=sorted(ALLOCATION_METHODS),
        help="allocation method (repeatable; default: the paper's pairing)",
    )
    add(
        "--fault-time",
        action="append",
        metavar="SPEC",
        help="fault onset [s]: start:stop:step (stop included), a,b or one number "
        "(repeatable; default 25,50)",
    )
    add(
        "--controller",
        action="append",
        choices=["baseline", "proposed"],
        help="controller (repeatable; default both)",
    )
    add("--duration", type=ascii_float, help="horizon [s] (300)")
    add(
        "--actuator-model",
        choices=["filter_then_saturate", "saturate_then_filter"],
        help="actuator reading (filter_then_saturate)",
    )
    add(
        "--param",
        action="append",
        metavar="NAME=SPEC",
        help="another grid axis, e.g. vehicle.F_lim=40:60:10 or solver.method=Radau,LSODA "
        "(repeatable)",
    )
    add(
        "--monte-carlo",
        type=ascii_int,
        metavar="N",
        help="N seeded samples of +-spread uncertainty, crossed with the grid",
    )
    add(
        "--seed",
        type=ascii_int,
        help="Monte Carlo seed (0) of the plant perturbations; the runs' noise seed is the "
        "parameter seed (--param seed=0:99:1 gives 100 seeds)",
    )
    add(
        "--sensors",
        action="append",
        metavar="SUITE",
        help="what the controller measures: none (exact, the default) or a preset such as "
        "typical (repeatable: a grid axis)",
    )
    add(
        "--run-seeds",
        action="store_true",
        default=None,
        help="give every Monte Carlo sample its own run seed (its sea, current and noise; "
        "the same for every grid combination)",
    )
    add("--spread", type=ascii_float, help="Monte Carlo half-width (0.2)")
    add(
        "--uncertain",
        action="append",
        metavar="FIELD",
        help=f"field to perturb (repeatable; default {' '.join(DEFAULT_UNCERTAIN)})",
    )
    add(
        "--max-cases",
        type=ascii_int,
        metavar="N",
        help=f"refuse a campaign of more than N cases ({MAX_CASES})",
    )


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``auvblocks sweep`` to a parser.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The sub-command's parser.
    """
    _add_case_options(parser)
    add = parser.add_argument
    add("--dask", metavar="ADDRESS", help="run on this Dask scheduler")
    add("--workers", type=ascii_int, help="local processes (default: all cores)")
    add("--chunksize", type=ascii_int, help="cases per task")
    add(
        "--case-timeout",
        type=ascii_float,
        metavar="SECONDS",
        help="wall-time budget per case; a case past it is a 'timeout' row",
    )
    add("--no-progress", action="store_true", help="no progress bar")
    add(
        "--reference",
        action="append",
        metavar="SPEC",
        help=f"reference ({REFERENCE_SPEC_SYNTAX}; repeatable; default the paper's ramp to "
        "50 m in 5 s)",
    )
    add(
        "--disturbance",
        action="append",
        metavar="SPEC",
        help=f"declared disturbance ({DISTURBANCE_SPEC_SYNTAX}; repeatable: a grid axis)",
    )
    # not required= for argparse: it would report a missing --out before an unknown option
    where = parser.add_mutually_exclusive_group()
    where.add_argument(
        "--out",
        metavar="DIR",
        help=f"start a campaign in DIR: DIR/{JOURNAL} (row by row), DIR/results.csv, "
        "DIR/results.parquet, DIR/summary.png (with --detector also DIR/detection.json, and "
        "the ROC)",
    )
    where.add_argument(
        "--resume",
        metavar="DIR",
        help="continue the campaign in DIR: run only the cases without a row",
    )


def integers_if_written_so(spec: str, values: list[float]) -> list:
    """``values`` as ints when ``spec`` writes every number as an integer (``100000``, ``1:5:1``).

    Parameters
    ----------
    spec : str
        The text that :func:`parse_range` read.
    values : list of float
        What it returned.

    Returns
    -------
    list
        ``values`` as ints when every part of ``spec`` is an integer literal, else as is.
    """
    parts = spec.split(":") if ":" in spec else spec.split(",")
    if all(_INTEGER.fullmatch(p) for p in parts):
        return [int(v) for v in values]
    return values


def _param_axis(text: str) -> tuple[str, list]:
    if "=" not in text:
        raise ParameterError(f"--param {text!r}: expected NAME=SPEC")
    name, spec = text.split("=", 1)
    name = check_name(name.strip())
    try:
        return name, integers_if_written_so(spec, parse_range(spec, f"--param {name}"))
    except ParameterError:
        if ":" in spec or not spec.strip():
            raise
        return name, [s.strip() for s in spec.split(",")]  # strings: methods, models


def cases_from_args(args: argparse.Namespace) -> list[dict[str, Any]]:
    """The cases that ``auvblocks sweep`` options describe.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options (see :func:`add_arguments`).

    Returns
    -------
    list of dict
        The checked cases.

    Raises
    ------
    ParameterError
        A malformed or invalid option; the message names it.
    """
    times: list[float] = []
    for spec in args.fault_time or ["25,50"]:
        times += parse_range(spec, "--fault-time")
    names, specs = split_faults(args.fault or ["aft", "surface"])
    axes: dict[str, Any] = {
        "controller": args.controller or ["baseline", "proposed"],
        "fault": names,
        "fault_time": sorted(set(times)),
        "duration": 300.0 if args.duration is None else args.duration,
        "actuator_model": args.actuator_model or "filter_then_saturate",
    }
    if args.detection_delay:
        delays: list[float] = []
        for spec in args.detection_delay:
            delays += parse_range(spec, "--detection-delay")
        axes["detector.delay"] = sorted(set(delays))
    if args.detector:
        axes["detector.kind"] = list(dict.fromkeys(args.detector))
    if args.allocation:
        axes["allocation"] = list(args.allocation)
    if args.reference:
        axes["reference"] = list(args.reference)
    if args.sensors:
        axes["sensors"] = list(args.sensors)
    if args.disturbance:
        axes["disturbance"] = list(args.disturbance)
    if args.run_seeds and args.monte_carlo is None:
        raise ParameterError(
            "--run-seeds gives Monte Carlo samples their seeds: add --monte-carlo N"
        )
    for text in args.param or []:
        name, values = _param_axis(text)
        if name in axes and name not in ("duration", "actuator_model"):
            raise ParameterError(f"--param {name} duplicates a dedicated option")
        axes[name] = values
    limit = MAX_CASES if args.max_cases is None else args.max_cases
    # total losses by name (crossed with --fault-time) and fault specs are alternatives
    variants = []
    if names:
        variants.append(axes)
    if specs:
        spec_axes = {k: v for k, v in axes.items() if k not in ("fault", "fault_time")}
        variants.append({**spec_axes, "faults": specs})
    if args.monte_carlo is None:
        return [c for a in variants for c in grid(a, max_cases=limit)]
    return [c for a in variants for c in _monte_carlo_of(a, args, limit)]


def _monte_carlo_of(axes: dict[str, Any], args: argparse.Namespace, limit: int) -> list:
    return monte_carlo(
        args.monte_carlo,
        0 if args.seed is None else args.seed,
        spread=0.2 if args.spread is None else args.spread,
        uncertain=args.uncertain or DEFAULT_UNCERTAIN,
        params=axes,
        max_cases=limit,
        seeds=bool(args.run_seeds),
    )


def _check_execution_options(args: argparse.Namespace) -> None:
    """--workers, --chunksize, --case-timeout and --dask, checked before any folder exists."""
    for option, value in (("--workers", args.workers), ("--chunksize", args.chunksize)):
        if value is not None and value < 1:
            raise ParameterError(f"{option} must be an integer >= 1, got {value}")
    if args.workers is not None and args.dask is not None:
        raise ParameterError("--workers sets local processes; with --dask the cluster decides")
    if args.workers is not None:
        check_workers(args.workers)
    timeout = args.case_timeout
    if timeout is not None and not (math.isfinite(timeout) and timeout > 0):
        raise ParameterError(
            f"--case-timeout must be a finite number of seconds > 0, got {timeout}"
        )
    if args.dask is not None and not args.dask.strip():
        raise ParameterError("--dask is empty: give the scheduler's address, e.g. tcp://host:8786")


def _interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


def _campaign(args: argparse.Namespace, folder: Path) -> Any:
    """The cases (from the options or the folder), then the run; returns the table."""
    if args.resume:
        given = [f"--{o.replace('_', '-')}" for o in CASE_OPTIONS if getattr(args, o) is not None]
        if given:
            raise ParameterError(
                f"--resume reads the cases from {folder}/campaign.json; drop {', '.join(given)}"
            )
        cases = read_manifest(folder)
    else:
        cases = cases_from_args(args)
    client, executor = (None, None) if args.dask is None else dask_executor(args.dask)
    try:
        return sweep(
            cases,
            executor,
            progress=not args.no_progress,
            chunksize=args.chunksize,
            max_workers=args.workers,
            out=folder,
            resume=bool(args.resume),
            timeout=args.case_timeout,
        )
    finally:
        if client is not None:
            client.close()


def run(args: argparse.Namespace) -> int:
    """Body of ``auvblocks sweep``: check the folder and the options, run, save, plot.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options (see :func:`add_arguments`).

    Returns
    -------
    int
        0 when the campaign completed, 130 when it was interrupted (its finished rows
        stay in the folder). A bad option or folder raises an ``AuvblocksError``,
        which ``auvblocks`` prints as one line with exit code 2.
    """
    if args.out is None and args.resume is None:
        raise ParameterError("sweep needs --out DIR (a new campaign) or --resume DIR")
    _check_execution_options(args)
    path = Path(args.resume if args.resume is not None else args.out)
    if not str(args.resume if args.resume is not None else args.out).strip():
        raise ParameterError(
            f"{'--resume' if args.resume is not None else '--out'} is empty: name the folder"
        )
    existed = path.exists()
    folder = prepare_out(path, "--resume" if args.resume else "--out")
    previous = signal.signal(signal.SIGTERM, _interrupt)
    try:
        df = _campaign(args, folder)
    except AuvblocksError:
        if not existed:  # refused before anything ran: leave no empty folder behind
            with contextlib.suppress(OSError):
                folder.rmdir()
        raise
    except KeyboardInterrupt:
        print(
            f"auvblocks sweep: interrupted; the finished cases are in {folder / JOURNAL}; "
            f"continue with: auvblocks sweep --resume {folder}",
            file=sys.stderr,
        )
        return 130
    finally:
        signal.signal(signal.SIGTERM, previous)
    fig_path = folder / "summary.png"
    summary_figure(df, fig_path)
    counts = df["status"].value_counts()
    print(
        f"{len(df)} cases ({counts.get('error', 0)} failed, {counts.get('timeout', 0)} timed "
        f"out) in {df['wall_time_s'].sum():.1f} s of worker time; wrote {folder / JOURNAL}, "
        f"{folder / 'results.csv'}, {folder / 'results.parquet'}, {fig_path}"
    )
    if "detector.kind" in df.columns:  # --detector: the detection summary and the ROC
        from .detection import write_detection

        try:
            note = write_detection(df, folder)[2]
        except ParameterError as exc:  # e.g. every case failed: the campaign stands
            note = f"no detection summary: {exc}"
        print(f"detection: {note}")
    return 0
