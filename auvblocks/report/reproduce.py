"""The paper reproduction: five scenarios, Tables 3-4 side by side, Figures 6-11.

``auvblocks reproduce [--out DIR]`` runs the five scenarios of Section 5 with
both actuator readings, prints the computed metrics beside the paper's Tables
3 and 4 with each difference, writes ``DIR/metrics.json`` and the figures.
Why the proposed controller's pitch numbers differ from the paper is written
up in ``analysis/proposed_pitch.md``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import control as ct

from .._checks import writable_folder
from ..blocks.actuators import ACTUATOR_MODELS
from ..sim.jit import EXPECTED_COMPILE_S, kernels_cold, warmup
from ..sim.metrics import PaperMetrics, paper_metrics, saturation_metrics
from ..sim.simulate import paper_scenarios, simulate

__all__ = [
    "PAPER_TABLES",
    "METRIC_LABELS",
    "run_scenarios",
    "format_tables",
    "reproduce",
    "compile_kernels",
    "add_arguments",
    "run",
    "REPORT",
]

REPORT = "analysis/proposed_pitch.md"

#: Tables 3 (aft-thruster failure at 50 s) and 4 (control-surface failure at 25 s)
#: of the paper; None where the paper prints "-" (never settles).
PAPER_TABLES = {
    "baseline_aft": dict(
        depth_settling_s=279.8,
        depth_rms_m=17.4,
        pitch_pre_fault_peak_deg=11.9,
        pitch_post_fault_peak_deg=18.7,
        pitch_settling_s=193.0,
        pitch_rms_deg=5.7,
    ),
    "proposed_aft": dict(
        depth_settling_s=226.4,
        depth_rms_m=17.1,
        pitch_pre_fault_peak_deg=28.4,
        pitch_post_fault_peak_deg=1.8,
        pitch_settling_s=52.0,
        pitch_rms_deg=3.5,
    ),
    "baseline_surface": dict(
        depth_settling_s=229.3,
        depth_rms_m=17.9,
        pitch_pre_fault_peak_deg=11.9,
        pitch_post_fault_peak_deg=35.5,
        pitch_settling_s=None,
        pitch_rms_deg=33.5,
    ),
    "proposed_surface": dict(
        depth_settling_s=221.4,
        depth_rms_m=16.9,
        pitch_pre_fault_peak_deg=28.4,
        pitch_post_fault_peak_deg=7.1,
        pitch_settling_s=37.7,
        pitch_rms_deg=3.6,
    ),
}

METRIC_LABELS = {
    "depth_settling_s": "depth settling time (s)",
    "depth_rms_m": "depth RMS (m)",
    "pitch_pre_fault_peak_deg": "pitch pre-fault peak (deg)",
    "pitch_post_fault_peak_deg": "pitch post-fault peak (deg)",
    "pitch_settling_s": "pitch settling time (s)",
    "pitch_rms_deg": "pitch RMS (deg)",
}


def run_scenarios(
    actuator_model: str = "filter_then_saturate",
    *,
    names: Sequence[str] | None = None,
    verbose: bool = False,
    **scenario_kwargs: Any,
) -> tuple[dict[str, ct.TimeResponseData], dict[str, PaperMetrics], dict[str, dict]]:
    """Simulate the paper's scenarios.

    Parameters
    ----------
    actuator_model : str
        Actuator reading of every scenario.
    names : sequence of str, optional
        Scenario names (default all five of :func:`auvblocks.paper_scenarios`).
    verbose : bool
        Print one line per scenario.
    **scenario_kwargs
        Passed to :func:`auvblocks.paper_scenarios`.

    Returns
    -------
    responses : dict
        Name -> response.
    metrics : dict
        Name -> :class:`~auvblocks.sim.metrics.PaperMetrics`.
    runs : dict
        Name -> wall time, right-hand-side evaluations, solver settings and the
        saturation metrics (:func:`~auvblocks.sim.metrics.saturation_metrics`).
    """
    scenarios = paper_scenarios(actuator_model, **scenario_kwargs)
    names = list(scenarios) if names is None else list(names)
    responses, metrics, runs = {}, {}, {}
    for name in names:
        resp = simulate(scenarios[name])
        responses[name] = resp
        metrics[name] = paper_metrics(resp)
        runs[name] = {
            "wall_time_s": round(resp.wall_time, 3),
            "rhs_evaluations": int(resp.nfev),
            "solver": scenarios[name].solver.method,
            "rtol": scenarios[name].solver.rtol,
            "saturation": saturation_metrics(resp).as_dict(),
        }
        if verbose:
            print(
                f"  {actuator_model:>20}  {name:<17} {resp.wall_time:6.2f} s  "
                f"{resp.nfev:7d} RHS evaluations",
                flush=True,
            )
    return responses, metrics, runs


def _fmt(v):
    return "never" if v is None else f"{v:.1f}"


def _diff(a, b):
    if a is None and b is None:
        return "="
    if a is None or b is None:
        return "n/a"
    return f"{a - b:+.1f}"


def format_tables(metrics: Mapping[str, PaperMetrics], actuator_model: str) -> str:
    """Tables 3 and 4 with computed values, the paper's and (computed - paper).

    Parameters
    ----------
    metrics : mapping of str to PaperMetrics
        Metrics by scenario name (missing scenarios print "never").
    actuator_model : str
        The reading, named in the table titles.

    Returns
    -------
    str
        The two tables as fixed-width text, and the fault-free baseline's metrics.
    """
    out = []
    for table, fault in (
        ("Table 3: aft-thruster failure at t = 50 s", "aft"),
        ("Table 4: control-surface failure at t = 25 s", "surface"),
    ):
        out.append(f"{table}   [actuator reading: {actuator_model}]")
        out.append(
            f"{'metric':<30}{'baseline':>10}{'paper':>8}{'diff':>8}"
            f"{'proposed':>11}{'paper':>8}{'diff':>8}"
        )
        for key, label in METRIC_LABELS.items():
            row = f"{label:<30}"
            for ctrl in ("baseline", "proposed"):
                name = f"{ctrl}_{fault}"
                ours = metrics[name].as_dict()[key] if name in metrics else None
                paper = PAPER_TABLES[name][key]
                row += f"{_fmt(ours):>{10 if ctrl == 'baseline' else 11}}{_fmt(paper):>8}"
                row += f"{_diff(ours, paper):>8}"
            out.append(row)
        out.append("")
    if "baseline_none" in metrics:
        out.append(f"No fault, baseline [{actuator_model}] (not tabulated in the paper):")
        out.append(str(metrics["baseline_none"]))
    return "\n".join(out)


def compile_kernels(*, verbose: bool = True) -> float:
    """Compile the numerical kernels before the scenarios run, if numba's cache is cold.

    Parameters
    ----------
    verbose : bool
        Say so on stderr (one line) when they compile.

    Returns
    -------
    float
        The compile time [s]; 0 when the cache was warm.
    """
    if not kernels_cold():
        return 0.0
    if verbose:
        print(
            "auvblocks: compiling the numerical kernels "
            f"(first run only, about {EXPECTED_COMPILE_S} s) ...",
            file=sys.stderr,
            flush=True,
        )
    return warmup()


def _write_figures(responses, outdir: Path, reading: str, main: bool) -> None:
    from .plotting import paper_figures

    suffix = "" if main else f"_{reading}"
    for key, fig in paper_figures(responses, suffix=f" [{reading}]").items():
        fig.savefig(outdir / f"{key}{suffix}.png", dpi=110)


def reproduce(
    out: str | Path | None = "out",
    *,
    readings: Sequence[str] = ACTUATOR_MODELS,
    figures: bool = True,
    verbose: bool = True,
    **scenario_kwargs: Any,
) -> dict:
    """Run the reproduction; print tables, write metrics.json and Figures 6-11 to ``out``.

    Parameters
    ----------
    out : str or Path or None
        Output folder (created); None writes nothing.
    readings : sequence of str
        Actuator readings to run; the first is the main one.
    figures : bool
        Write Figures 6-11 (PNG) for each reading.
    verbose : bool
        Print progress and the tables.
    **scenario_kwargs
        Passed to :func:`auvblocks.paper_scenarios`.

    Returns
    -------
    dict
        The JSON document written: the main reading's metrics under
        ``"scenarios"``, every reading's under ``"readings"``, the runs' costs
        under ``"runs"``, and ``"compile_time_s"``: the time spent compiling the
        kernels first when numba's cache was cold (0 when warm), so that the
        scenarios' wall times are run times only.

    Raises
    ------
    ParameterError
        If ``out`` cannot be created or written; checked before any work.
    """
    outdir = writable_folder(out, "out") if out is not None else None
    start = time.perf_counter()
    compile_time = compile_kernels(verbose=verbose)
    doc: dict = {
        "paper": "Macatangay et al., Electronics 2023, 12, 4495",
        "actuator_model": readings[0],
        "scenarios": {},
        "readings": {},
        "runs": {},
        "paper_tables": PAPER_TABLES,
        "report": REPORT,
        "compile_time_s": round(compile_time, 2),
    }
    for k, reading in enumerate(readings):
        responses, metrics, runs = run_scenarios(reading, verbose=verbose, **scenario_kwargs)
        table = {n: m.as_dict() for n, m in metrics.items()}
        doc["readings"][reading] = {"scenarios": table}
        doc["runs"][reading] = runs
        if k == 0:
            doc["scenarios"] = table
        if verbose:
            print(f"\n{format_tables(metrics, reading)}\n")
        if figures and outdir is not None:
            _write_figures(responses, outdir, reading, main=k == 0)
    doc["total_wall_time_s"] = round(time.perf_counter() - start, 2)
    if outdir is not None:
        (outdir / "metrics.json").write_text(json.dumps(doc, indent=2))
    if verbose:
        _print_summary(outdir, doc)
    return doc


def _print_summary(outdir: Path | None, doc: dict) -> None:
    print(
        f"The proposed controller's pitch metrics do not reproduce the paper's; "
        f"why is written up in {REPORT}."
    )
    if outdir is not None:
        print(
            f"Wrote {outdir / 'metrics.json'} and Figures 6-11 to {outdir}/ "
            f"in {doc['total_wall_time_s']:.1f} s."
        )


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``auvblocks reproduce`` to ``parser``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The sub-command's parser.
    """
    parser.add_argument("--out", default="out", help="output folder (default: out)")
    parser.add_argument(
        "--reading",
        action="append",
        choices=ACTUATOR_MODELS,
        help="actuator reading(s) to run (default: both, filter_then_saturate first)",
    )
    parser.add_argument("--no-figures", action="store_true", help="skip Figures 6-11")


def run(args: argparse.Namespace) -> int:
    """Run the reproduction with the parsed options.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options of :func:`add_arguments`.

    Returns
    -------
    int
        Exit status 0.
    """
    readings = tuple(args.reading) if args.reading else ACTUATOR_MODELS
    writable_folder(args.out, "--out")  # before any work
    reproduce(args.out, readings=readings, figures=not args.no_figures)
    return 0
