"""A campaign's detection metrics on disk, and ``auvblocks detection DIR``.

``auvblocks sweep`` with ``--detector`` (the ideal or the model-based detector as an
axis) writes, next to the results,

``detection.json``
    :func:`~auvblocks.sim.fdi_metrics.campaign_detection` of the finished runs, one
    group per combination of the campaign's axes (:func:`detection_axes`): runs,
    detected and missed runs, the detection delay's median and 95th percentile (a
    missed run counting as an infinite delay, and over the detected runs alone), false
    alarms per hour of fault-free monitored time, the isolation rate and the
    confusion matrix (the definitions are those of
    :func:`~auvblocks.sim.fdi_metrics.campaign_detection`);
``roc.json``, ``roc.png``
    when the detector's threshold (``detector.cusum_threshold``) is an axis of the
    campaign and each of its values has runs with and without a fault:
    :func:`~auvblocks.sim.fdi_metrics.campaign_roc`, the fraction of fault-free runs
    with a false alarm against the fraction of faulty runs detected within 2 s of the
    onset, one curve per combination of the other axes, with its area.

``auvblocks detection DIR`` computes the same from a campaign folder, finished or
not (the rows written so far), with a chosen grouping (``--by``), detection window
(``--window``, ``--roc-window``) and threshold column (``--threshold``); it prints the
summary and writes the files to ``--out`` (default DIR).
"""

from __future__ import annotations

import argparse
import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .._checks import shown
from ..exceptions import ParameterError
from ..sim.fdi_metrics import CampaignDetection, CampaignRoc, campaign_detection, campaign_roc
from .output import METRIC_COLUMNS, RUN_COLUMNS, prepare_out, read_results

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

__all__ = [
    "DESCRIPTION",
    "DETECTION_FILE",
    "REPLICATE_COLUMNS",
    "ROC_FILES",
    "add_arguments",
    "detection_axes",
    "roc_figure",
    "run",
    "write_detection",
]

#: The summary's file in a campaign folder.
DETECTION_FILE = "detection.json"
#: The ROC's files in a campaign folder.
ROC_FILES = ("roc.json", "roc.png")
#: Case parameters that draw the runs a group pools rather than define a group: the
#: fault and its onset, the noise seed, the Monte Carlo sample (and every ``*.scale``
#: perturbation).
REPLICATE_COLUMNS = ("fault", "fault_time", "faults", "seed", "sample")
_THRESHOLD = "detector.cusum_threshold"

#: What ``auvblocks detection --help`` prints first (plain text).
DESCRIPTION = """\
Detection metrics of a campaign folder (auvblocks sweep --out DIR), finished or not:
  detection.json  per group of runs (default: per combination of the campaign's axes
                  other than the fault, its time, the seed and the Monte Carlo sample):
                  detected and missed runs (a run that declared before the onset is
                  missed), detection delay median and 95th percentile (the delay within
                  which 50 % and 95 % of the faulty runs were detected, infinite past the
                  missed share; and over the detected runs alone), false alarms per
                  hour of fault-free time (fault-free runs plus the time before the
                  onset), isolation rate and confusion matrix
  roc.json        when the threshold (--threshold, detector.cusum_threshold) is an axis
  roc.png         with runs with and without a fault at each value: the fraction of
                  fault-free runs with a false alarm against the fraction of faulty runs
                  detected within --roc-window of the onset, and the area under the curve
auvblocks sweep --detector ... writes the same files with the defaults."""


def detection_axes(df: pd.DataFrame) -> list[str]:
    """The columns of a results table that define a campaign's groups of runs.

    Every case-parameter column that takes more than one value among the runs with
    status "ok", except :data:`REPLICATE_COLUMNS` and the Monte Carlo perturbations
    (``*.scale``), which draw the runs a group pools.

    Parameters
    ----------
    df : pandas.DataFrame
        A campaign's results (:func:`~auvblocks.campaign.sweep`,
        :func:`~auvblocks.campaign.read_results`).

    Returns
    -------
    list of str
        In the table's column order (empty: one group of every run).

    Raises
    ------
    ParameterError
        ``df`` is not a results table (no ``status`` column).
    """
    if not hasattr(df, "columns") or "status" not in df.columns:
        raise ParameterError(
            f"df must be a campaign's results table with a status column, got {shown(df)}"
        )
    ok = df[df["status"] == "ok"]
    skip = {"case_key", *METRIC_COLUMNS, *RUN_COLUMNS, *REPLICATE_COLUMNS}
    axes = []
    for col in df.columns:
        if col in skip or col.endswith(".scale"):
            continue
        try:
            distinct = ok[col].nunique(dropna=False)
        except TypeError:  # unhashable values (lists): compare their text
            distinct = ok[col].astype(str).nunique()
        if distinct > 1:
            axes.append(col)
    return axes


def roc_figure(roc: CampaignRoc, path: str | os.PathLike | None = None) -> Figure:
    """The ROC curves of a campaign (matplotlib's object API; no pyplot).

    Parameters
    ----------
    roc : CampaignRoc
        From :func:`~auvblocks.sim.fdi_metrics.campaign_roc`.
    path : path, optional
        Write the figure there (the format from the extension).

    Returns
    -------
    matplotlib.figure.Figure
        Detection rate against false-alarm rate, one curve per group, each point
        labelled with its threshold; the dashed segments close each curve to (0, 0)
        and (1, 1), as its area does.

    Raises
    ------
    ParameterError
        ``roc`` is not a :class:`~auvblocks.sim.fdi_metrics.CampaignRoc`.
    """
    from matplotlib.figure import Figure

    if not isinstance(roc, CampaignRoc):
        raise ParameterError(f"roc must be a CampaignRoc (campaign_roc), got {shown(roc)}")
    fig = Figure(figsize=(5.0, 4.2), layout="constrained")
    ax = fig.subplots()
    ax.plot([0, 1], [0, 1], color="0.8", lw=0.8)
    for g in range(len(roc.areas)):
        pts = roc.points[roc.points["group"] == g].sort_values("threshold", ascending=False)
        x, y = pts["false_alarm_rate"].to_numpy(), pts["detection_rate"].to_numpy()
        name = ", ".join(f"{n}={roc.areas[n].iloc[g]}" for n in roc.by)
        label = f"{name + ': ' if name else ''}AUC {roc.areas['auc'].iloc[g]:.3f}"
        (line,) = ax.plot(x, y, marker="o", ms=4, label=label)
        ax.plot([0, x[0]], [0, y[0]], ls="--", lw=0.8, color=line.get_color())
        ax.plot([x[-1], 1], [y[-1], 1], ls="--", lw=0.8, color=line.get_color())
        labels: dict[tuple[float, float], list[str]] = {}  # coincident points: one label
        for h, xi, yi in zip(pts["threshold"], x, y, strict=True):
            labels.setdefault((float(xi), float(yi)), []).append(f"{h:g}")
        for (xi, yi), hs in labels.items():
            text = ", ".join(hs)
            ax.annotate(text, (xi, yi), textcoords="offset points", xytext=(4, -10), fontsize=7)
    window = "any time" if roc.window is None else f"{roc.window:g} s"
    ax.set_xlabel("fault-free runs with a false alarm")
    ax.set_ylabel(f"faulty runs detected within {window}")
    ax.set_xlim(-0.02, 1.02)
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower right")
    ax.set_title(f"ROC over {roc.threshold}", fontsize=9)
    if path is not None:
        fig.savefig(path, dpi=110)
    return fig


def _dump(doc: dict[str, Any], path: Path) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(doc, indent=1, allow_nan=True) + "\n")
    os.replace(tmp, path)


def write_detection(
    df: pd.DataFrame,
    out: str | os.PathLike,
    *,
    by: Sequence[str] | None = None,
    window: float | None = None,
    threshold: str = _THRESHOLD,
    roc_window: float | None = 2.0,
) -> tuple[CampaignDetection, CampaignRoc | None, str]:
    """Write ``detection.json`` and, when the threshold is an axis, ``roc.json`` and ``roc.png``.

    Parameters
    ----------
    df : pandas.DataFrame
        A campaign's results.
    out : path
        The folder (created if needed).
    by : sequence of str, optional
        The groups (default: :func:`detection_axes`; the ROC's groups are these without
        ``threshold``).
    window : float, optional
        The summary's detection window [s] (None: any detection counts).
    threshold : str
        The ROC's threshold column.
    roc_window : float or None
        The ROC's detection window [s] (default 2 s).

    Returns
    -------
    summary : CampaignDetection
    roc : CampaignRoc or None
        None when ``threshold`` takes fewer than two values among the runs, or a
        value lacks runs with or without a fault.
    note : str
        What was written, or why there is no ROC (one line, for the command line).

    Raises
    ------
    ParameterError
        As :func:`~auvblocks.sim.fdi_metrics.campaign_detection` (e.g. no run with
        status "ok").
    """
    folder = prepare_out(out)
    groups = detection_axes(df) if by is None else list(by)
    summary = campaign_detection(df, by=groups, window=window)
    _dump(summary.as_dict(), folder / DETECTION_FILE)
    written = [folder / DETECTION_FILE]
    roc, why = None, ""
    values = df.loc[df["status"] == "ok", threshold].nunique() if threshold in df.columns else 0
    if values < 2:
        why = f"no ROC: {threshold} is not an axis of the campaign"
    else:
        try:
            roc = campaign_roc(df, threshold, roc_window, by=[g for g in groups if g != threshold])
        except ParameterError as exc:
            why = f"no ROC: {exc}"
    if roc is not None:
        _dump(roc.as_dict(), folder / ROC_FILES[0])
        roc_figure(roc, folder / ROC_FILES[1])
        written += [folder / f for f in ROC_FILES]
    note = "wrote " + ", ".join(map(str, written)) + (f"; {why}" if why else "")
    return summary, roc, note


def _fmt(v: Any, unit: str = "") -> str:
    if isinstance(v, float):
        if math.isnan(v):
            return "-"
        if math.isinf(v):
            return "inf"
        return f"{v:.3g}{unit}"
    return f"{v}{unit}"


def _report(summary: CampaignDetection, roc: CampaignRoc | None) -> str:
    """The summary and the areas as a plain-text table."""
    t = summary.table
    head = ["group", "runs", "failed", "detected", "missed", "delay med/p95 [s]",
            "detected p95 [s]", "FA", "FA/h", "isolation"]  # fmt: skip
    rows = []
    for i in range(len(t)):
        r = {c: t[c].iloc[i].item() if hasattr(t[c].iloc[i], "item") else t[c].iloc[i]
             for c in t.columns}  # fmt: skip
        name = ", ".join(f"{n}={r[n]}" for n in summary.by) or "all runs"
        rows.append(
            [name, _fmt(r["runs"]), _fmt(r["failed"]), f"{r['detected']}/{r['faulty_runs']}",
             _fmt(r["missed"]), f"{_fmt(r['delay_median_s'])}/{_fmt(r['delay_p95_s'])}",
             _fmt(r["detected_delay_p95_s"]), _fmt(r["false_alarms"]),
             _fmt(r["false_alarms_per_hour"]), _fmt(r["isolation_rate"])]
        )  # fmt: skip
    widths = [max(len(str(x)) for x in col) for col in zip(head, *rows, strict=True)]
    lines = ["  ".join(str(x).ljust(w) for x, w in zip(line, widths, strict=True)).rstrip()
             for line in (head, *rows)]  # fmt: skip
    if roc is not None:
        for g in range(len(roc.areas)):
            name = ", ".join(f"{n}={roc.areas[n].iloc[g]}" for n in roc.by) or "all runs"
            lines.append(f"ROC over {roc.threshold} ({name}): AUC {roc.areas['auc'].iloc[g]:.3f}")
    return "\n".join(lines)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``auvblocks detection`` to a parser.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The sub-command's parser.
    """
    from .cli import ascii_float

    add = parser.add_argument
    # optional for argparse: a missing DIR would be reported before an unknown option
    add("folder", metavar="DIR", nargs="?", help="a campaign folder (auvblocks sweep --out DIR)")
    add(
        "--by",
        action="append",
        metavar="COLUMN",
        help="group the runs by this column (repeatable; default: the campaign's axes other "
        "than the fault, its time, the seed and the Monte Carlo sample)",
    )
    add(
        "--window",
        type=ascii_float,
        metavar="SECONDS",
        help="count a detection later than this after the onset as missed (default: any)",
    )
    add(
        "--roc-window",
        type=ascii_float,
        metavar="SECONDS",
        help="the ROC's detection window after the onset (2)",
    )
    add(
        "--threshold",
        metavar="COLUMN",
        help=f"the ROC's threshold column ({_THRESHOLD})",
    )
    add("--out", metavar="OUT", help=f"write {DETECTION_FILE} and the ROC there (default DIR)")


def run(args: argparse.Namespace) -> int:
    """Body of ``auvblocks detection``: read the folder, print the summary, write the files.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options (see :func:`add_arguments`).

    Returns
    -------
    int
        0. A bad option, folder or table raises an ``AuvblocksError``, which
        ``auvblocks`` prints as one line with exit code 2.
    """
    if args.folder is None or not args.folder.strip():
        raise ParameterError("detection needs DIR, a campaign folder (auvblocks sweep --out DIR)")
    for option, value in (("--window", args.window), ("--roc-window", args.roc_window)):
        if value is not None and not value > 0:
            raise ParameterError(f"{option} must be a number of seconds > 0, got {value:g}")
    out = prepare_out(args.folder if args.out is None else args.out, "--out")
    df = read_results(args.folder)
    if df.empty:
        raise ParameterError(f"{args.folder}: the campaign has no finished run yet")
    threshold = args.threshold or _THRESHOLD
    if args.threshold is not None and args.threshold not in df.columns:
        raise ParameterError(f"--threshold {args.threshold!r}: the campaign has no such column")
    summary, roc, note = write_detection(
        df,
        out,
        by=args.by,
        window=args.window,
        threshold=threshold,
        roc_window=2.0 if args.roc_window is None else args.roc_window,
    )
    print(_report(summary, roc))
    print(note)
    return 0
