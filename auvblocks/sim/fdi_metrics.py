"""Detection metrics: per run, and over a campaign of runs.

A run's detection is summarised by a :class:`RunOutcome` -- the true fault (or none)
and its onset, the alarm onsets the detector raised, the fault it isolated -- made
from a :class:`~auvblocks.blocks.detection.DetectionRecord` by :func:`run_outcome`
or given directly. Definitions:

* an alarm onset before the fault's onset (any alarm onset in a fault-free run) is a
  **false alarm**; the monitored fault-free time is the run's duration, or the time
  before the onset in a faulty run, and the false-alarm rate is false alarms per hour
  of it;
* the **detection delay** is the time from the onset to the first alarm at or after
  it; a faulty run with no alarm after the onset (within ``horizon`` when given) is a
  **missed detection**;
* the **isolation** is the fault isolated at or after the onset; the confusion matrix
  counts (true fault, isolated fault) pairs, with ``"none"`` for a run where nothing
  was isolated.

:func:`campaign_metrics` aggregates outcomes into a :class:`CampaignMetrics` (median
and 95th percentile of the delays, false alarms per hour, missed detections, the
confusion matrix); :func:`roc_curve` and :func:`auc` give the trade-off over the
threshold from each run's largest statistic.

A campaign's results table (:func:`auvblocks.campaign.sweep`,
:func:`auvblocks.campaign.read_results`) carries every run's detection as columns
(:class:`~auvblocks.sim.metrics.DetectionMetrics` without ``fault_time``);
:func:`campaign_detection` aggregates them per group of runs into a
:class:`CampaignDetection`, and :func:`campaign_roc` gives the false-alarm and detection
fractions at each value of a threshold swept as a campaign axis, with the area under
that curve (:class:`CampaignRoc`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._checks import real, shown
from ..exceptions import MissingExtraError, ParameterError

if TYPE_CHECKING:  # pandas (the campaign extra) is imported when used
    import pandas as pd

__all__ = [
    "RunOutcome",
    "run_outcome",
    "CampaignMetrics",
    "campaign_metrics",
    "roc_curve",
    "auc",
    "DETECTION_COLUMNS",
    "CampaignDetection",
    "campaign_detection",
    "CampaignRoc",
    "campaign_roc",
    "censored_percentile",
]


@dataclass(frozen=True)
class RunOutcome:
    """The detection outcome of one run.

    Attributes
    ----------
    duration : float
        The run's monitored length [s]; > 0.
    alarms : tuple of float
        The times of the alarm onsets [s].
    fault : str or None
        The true fault (a signature column's name, e.g. ``"aft"``), None if fault-free.
    onset : float or None
        The fault's onset [s] (required with ``fault``).
    isolated : str or None
        The fault the detector isolated at or after the onset (None: nothing).
    isolation_time : float or None
        When it was isolated [s].
    """

    duration: float
    alarms: tuple[float, ...] = ()
    fault: str | None = None
    onset: float | None = None
    isolated: str | None = None
    isolation_time: float | None = None

    def __post_init__(self):
        d = real(self.duration, "RunOutcome.duration", lo=0.0, lo_open=True)
        object.__setattr__(self, "duration", d)
        alarms = tuple(sorted(real(a, "RunOutcome.alarms", lo=0.0) for a in self.alarms))
        object.__setattr__(self, "alarms", alarms)
        if (self.fault is None) != (self.onset is None):
            raise ParameterError("RunOutcome: give both fault and onset, or neither")
        if self.onset is not None:
            object.__setattr__(self, "onset", real(self.onset, "RunOutcome.onset", lo=0.0, hi=d))

    @property
    def false_alarms(self) -> int:
        """Alarm onsets before the fault's onset (all of them in a fault-free run)."""
        if self.onset is None:
            return len(self.alarms)
        return sum(1 for a in self.alarms if a < self.onset)

    @property
    def fault_free_time(self) -> float:
        """The monitored time with no fault [s]."""
        return self.duration if self.onset is None else self.onset

    def delay(self, horizon: float | None = None) -> float | None:
        """Time from the onset to the first alarm at or after it [s] (None: missed).

        Parameters
        ----------
        horizon : float, optional
            Alarms later than this after the onset do not count.

        Returns
        -------
        float or None
        """
        if self.onset is None:
            return None
        for a in self.alarms:
            if a >= self.onset:
                d = a - self.onset
                return d if horizon is None or d <= horizon else None
        return None


def run_outcome(record: Any, *, fault: str | None = None, onset: float | None = None) -> RunOutcome:
    """The outcome of a detection record (a :class:`~auvblocks.blocks.detection.DetectionRecord`).

    Parameters
    ----------
    record : DetectionRecord
    fault : str, optional
        The true fault (None: fault-free).
    onset : float, optional
        Its onset [s].

    Returns
    -------
    RunOutcome
    """
    try:
        t, alarms = record.time, record.alarm_onsets()
        isolated, faults = record.isolated, record.faults
    except AttributeError as exc:
        raise ParameterError(f"record must be a DetectionRecord, got {shown(record)}") from exc
    start = -math.inf if onset is None else onset
    hit = np.flatnonzero((isolated >= 0) & (t >= start))
    iso = faults[int(isolated[hit[0]])] if hit.size else None
    when = float(t[hit[0]]) if hit.size else None
    dt = float(t[1] - t[0]) if t.size > 1 else 0.0
    return RunOutcome(
        duration=float(t[-1] - t[0] + dt),
        alarms=tuple(float(a) for a in alarms),
        fault=fault,
        onset=onset,
        isolated=iso,
        isolation_time=when,
    )


@dataclass(frozen=True)
class CampaignMetrics:
    """Detection metrics over many runs.

    Attributes
    ----------
    runs, faulty_runs : int
        Runs, and runs with a fault.
    detected : int
        Faulty runs detected.
    missed : int
        Faulty runs not detected (:attr:`missed_rate` = missed / faulty_runs).
    delay_median, delay_p95 : float
        Median and 95th percentile of the detection delays [s] (NaN if none detected).
    false_alarms : int
        False alarms over all runs.
    fault_free_hours : float
        Monitored fault-free time [h].
    false_alarms_per_hour : float
        ``false_alarms / fault_free_hours`` (NaN with no fault-free time).
    confusion : dict of (str, str) to int
        (true fault, isolated fault or ``"none"``) -> number of faulty runs.
    isolation_rate : float
        Faulty runs whose isolated fault is the true one, over faulty runs.
    delays : tuple of float
        The detection delays [s].
    """

    runs: int
    faulty_runs: int
    detected: int
    missed: int
    delay_median: float
    delay_p95: float
    false_alarms: int
    fault_free_hours: float
    false_alarms_per_hour: float
    confusion: dict[tuple[str, str], int] = field(default_factory=dict)
    isolation_rate: float = math.nan
    delays: tuple[float, ...] = ()

    @property
    def missed_rate(self) -> float:
        """Missed detections over faulty runs (NaN with none)."""
        return self.missed / self.faulty_runs if self.faulty_runs else math.nan

    def confusion_matrix(self) -> tuple[tuple[str, ...], tuple[str, ...], NDArray[np.int64]]:
        """The confusion matrix as an array.

        Returns
        -------
        true : tuple of str
            Row labels.
        isolated : tuple of str
            Column labels (``"none"`` last).
        counts : ndarray of int
        """
        rows = tuple(sorted({a for a, _ in self.confusion}))
        cols = sorted({b for _, b in self.confusion} - {"none"})
        cols = tuple(cols + ["none"])
        m = np.zeros((len(rows), len(cols)), dtype=np.int64)
        for (a, b), n in self.confusion.items():
            m[rows.index(a), cols.index(b)] = n
        return rows, cols, m


def campaign_metrics(
    outcomes: Iterable[RunOutcome], *, horizon: float | None = None
) -> CampaignMetrics:
    """Aggregate run outcomes.

    Parameters
    ----------
    outcomes : iterable of RunOutcome
    horizon : float, optional
        A detection later than this after the onset counts as missed [s].

    Returns
    -------
    CampaignMetrics
    """
    outs = list(outcomes)
    if not outs or not all(isinstance(o, RunOutcome) for o in outs):
        raise ParameterError("outcomes must be a non-empty list of RunOutcome")
    if horizon is not None:
        horizon = real(horizon, "horizon", lo=0.0, lo_open=True)
    faulty = [o for o in outs if o.fault is not None]
    delays = [d for o in faulty if (d := o.delay(horizon)) is not None]
    fa = sum(o.false_alarms for o in outs)
    hours = sum(o.fault_free_time for o in outs) / 3600.0
    confusion: dict[tuple[str, str], int] = {}
    for o in faulty:
        key = (o.fault, o.isolated or "none")
        confusion[key] = confusion.get(key, 0) + 1
    right = sum(1 for o in faulty if o.isolated == o.fault)
    return CampaignMetrics(
        runs=len(outs),
        faulty_runs=len(faulty),
        detected=len(delays),
        missed=len(faulty) - len(delays),
        delay_median=float(np.median(delays)) if delays else math.nan,
        delay_p95=float(np.percentile(delays, 95)) if delays else math.nan,
        false_alarms=fa,
        fault_free_hours=hours,
        false_alarms_per_hour=fa / hours if hours > 0 else math.nan,
        confusion=confusion,
        isolation_rate=right / len(faulty) if faulty else math.nan,
        delays=tuple(delays),
    )


def roc_curve(
    fault_free: ArrayLike, faulty: ArrayLike, thresholds: Sequence[float] | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Detection against false-alarm probability over the threshold.

    Each run is represented by its largest decision statistic (over the whole run when
    fault-free, over the window after the onset when faulty); at threshold h a run
    alarms when that statistic exceeds h.

    Parameters
    ----------
    fault_free : (n0,) array_like
        Largest statistic of each fault-free run.
    faulty : (n1,) array_like
        Largest statistic of each faulty run after its onset.
    thresholds : sequence of float, optional
        Default: every distinct value observed, plus one below and one above all.

    Returns
    -------
    thresholds : ndarray
        Decreasing.
    false_alarm : ndarray
        Fraction of fault-free runs above each threshold.
    detection : ndarray
        Fraction of faulty runs above each threshold.
    """
    s0, s1 = _scores(fault_free, "fault_free"), _scores(faulty, "faulty")
    if thresholds is None:
        v = np.unique(np.concatenate((s0, s1)))
        h = np.concatenate(([v[-1] + 1.0], v[::-1], [v[0] - 1.0]))
    else:
        h = np.sort(np.asarray(thresholds, dtype=float))[::-1]
        if h.ndim != 1 or not np.all(np.isfinite(h)):
            raise ParameterError("thresholds must be finite numbers")
    fpr = (s0[None, :] > h[:, None]).mean(axis=1)
    tpr = (s1[None, :] > h[:, None]).mean(axis=1)
    return h, fpr, tpr


def auc(false_alarm: ArrayLike, detection: ArrayLike) -> float:
    """Area under a ROC curve by the trapezoidal rule (points sorted by false alarm).

    Parameters
    ----------
    false_alarm, detection : (n,) array_like
        From :func:`roc_curve` (with its default thresholds the curve spans [0, 1]).

    Returns
    -------
    float
    """
    x, y = np.asarray(false_alarm, dtype=float), np.asarray(detection, dtype=float)
    if x.shape != y.shape or x.ndim != 1 or x.size < 2:
        raise ParameterError("false_alarm and detection must be 1-D of equal length >= 2")
    o = np.lexsort((y, x))
    return float(np.trapezoid(y[o], x[o]))


def _scores(v: ArrayLike, name: str) -> NDArray[np.float64]:
    a = np.asarray(v, dtype=float)
    if a.ndim != 1 or a.size < 1 or not np.all(np.isfinite(a)):
        raise ParameterError(f"{name} must be a non-empty 1-D array of finite statistics")
    return a


# ----------------------------------------------------------------- campaigns

#: The columns of a campaign's results table that :func:`campaign_detection` and
#: :func:`campaign_roc` read, besides the fault columns (``fault`` with ``fault_time``,
#: ``faults``: at least one of them) and ``duration`` (the Scenario's default horizon
#: when the table has no such column).
DETECTION_COLUMNS = (
    "status",
    "detection_time",
    "reconfiguration_window_s",
    "isolated_actuator",
    "false_alarms",
)
#: The per-group columns of :attr:`CampaignDetection.table`, after the ``by`` columns.
_SUMMARY_COLUMNS = (
    "runs",
    "failed",
    "fault_free_runs",
    "faulty_runs",
    "detected",
    "missed",
    "missed_rate",
    "declared_before_onset",
    "delay_median_s",
    "delay_p95_s",
    "detected_delay_median_s",
    "detected_delay_p95_s",
    "false_alarms",
    "false_alarm_runs",
    "monitored_h",
    "false_alarms_per_hour",
    "correctly_isolated",
    "isolation_rate",
)


def _pandas():
    try:
        import pandas as pd
    except ImportError as exc:
        raise MissingExtraError(
            f"campaign tables need the campaign extra ({exc.name} is missing): "
            'pip install -e ".[campaign]" in the clone'
        ) from exc
    return pd


def censored_percentile(delays: ArrayLike, missed: int, q: float) -> float:
    """A percentile of detection delays in which the missed runs count.

    The smallest delay within which at least ``q`` % of all the runs -- detected or
    missed -- were detected: a missed run counts as a delay longer than any (infinite),
    and the percentile is read without interpolation (numpy's ``"inverted_cdf"``
    method). It is ``inf`` when more than ``100 - q`` % of the runs were missed.

    Parameters
    ----------
    delays : (n_detected,) array_like
        The delays of the detected runs [s]; finite, >= 0.
    missed : int
        The number of missed runs (>= 0).
    q : float
        The percentile, in [0, 100].

    Returns
    -------
    float
        One of the delays [s], or ``inf`` when the percentile falls among the missed
        runs; NaN with no run at all.

    Raises
    ------
    ParameterError
        Delays not a 1-D array of finite numbers >= 0, ``missed`` not an integer >= 0,
        ``q`` outside [0, 100].

    Notes
    -----
    With ``n`` runs the percentile is the ``k``-th smallest delay, ``k = max(1,
    ceil(q n / 100))``, the missed runs last; ``k`` is computed exactly (rational
    arithmetic), where numpy's floating-point ``q / 100 * n`` may round up past an
    integer (for ``n = 25``, ``q = 28``, numpy reads the 8th value, not the 7th).
    "p95 <= 2 s" then means exactly "at least 95 % of the runs detected within 2 s":
    of 20 runs with one missed the 95th percentile is the largest detected delay, with
    two missed it is infinite. The median is the lower middle value with an even
    number of runs.

    Examples
    --------
    >>> censored_percentile([1.0, 2.0, 3.0], 0, 50)
    2.0
    >>> censored_percentile([1.0, 2.0, 3.0], 1, 95)
    inf
    """
    d = np.asarray(delays, dtype=float)
    if d.ndim != 1 or not np.all(np.isfinite(d)) or np.any(d < 0):
        raise ParameterError(
            f"delays must be a 1-D array of finite delays >= 0, got {shown(delays)}"
        )
    if isinstance(missed, (bool, np.bool_)) or not isinstance(missed, (int, np.integer)):
        raise ParameterError(f"missed must be an integer >= 0, got {shown(missed)}")
    if missed < 0:
        raise ParameterError(f"missed must be an integer >= 0, got {missed}")
    q = real(q, "q", lo=0.0, hi=100.0)
    n = d.size + int(missed)
    if n == 0:
        return math.nan
    k = max(math.ceil(Fraction(q) * n / 100), 1)  # the k-th smallest, 1-based
    return float(np.sort(d)[k - 1]) if k <= d.size else math.inf


def _present(value: Any) -> bool:
    """A fault column's value that names something (not None, NaN, "" or "none")."""
    if value is None:
        return False
    if isinstance(value, float) and math.isnan(value):
        return False
    return not (isinstance(value, str) and value.strip().lower() in ("", "none"))


def _scenario_default(name: str) -> Any:
    from .simulate import Scenario

    return next(f.default for f in dataclasses.fields(Scenario) if f.name == name)


def _true_faults(df: pd.DataFrame, rows: NDArray[np.bool_], caller: str) -> tuple[list, list]:
    """Each selected row's true fault (its first fault's target, or None) and onset."""
    from ..blocks.faults import parse_fault
    from ..model.signals import ACTUATOR_BY_NAME

    short = df["fault"].tolist() if "fault" in df.columns else [None] * len(df)
    if "fault_time" in df.columns:
        times = df["fault_time"].tolist()
    else:
        times = [_scenario_default("fault_time")] * len(df)
    specs = df["faults"].tolist() if "faults" in df.columns else [None] * len(df)
    parsed: dict[str, list[tuple[float, str]]] = {}
    labels: list[str | None] = [None] * len(df)
    onsets: list[float] = [math.nan] * len(df)
    for i in np.flatnonzero(rows):
        where = f"{caller}: row {df.index[i]!r}"
        found: list[tuple[float, str]] = []
        if _present(short[i]):
            if not isinstance(short[i], str) or short[i] not in ACTUATOR_BY_NAME:
                names = ", ".join(ACTUATOR_BY_NAME)
                raise ParameterError(
                    f"{where}: fault must be none or one of {names}, got {shown(short[i])}"
                )
            found.append((real(times[i], f"{where}: fault_time", lo=0.0), short[i]))
        spec = specs[i]
        if _present(spec):
            items = spec.split(";") if isinstance(spec, str) else spec
            if not isinstance(items, (list, tuple)) or not all(isinstance(s, str) for s in items):
                raise ParameterError(f"{where}: faults must be fault specs, got {shown(spec)}")
            for text in (s.strip() for s in items if s.strip()):
                if text not in parsed:
                    try:
                        f = parse_fault(text)
                    except ParameterError as exc:
                        raise ParameterError(f"{where}: {exc}") from None
                    parsed[text] = [(float(f.at), f.target)]
                found += parsed[text]
        if found:
            first = min(at for at, _ in found)
            labels[i] = "+".join(sorted({target for at, target in found if at == first}))
            onsets[i] = first
    return labels, onsets


def _numbers(df: pd.DataFrame, column: str, caller: str) -> NDArray[np.float64]:
    pd = _pandas()
    try:
        return pd.to_numeric(df[column]).to_numpy(dtype=float, na_value=np.nan)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"{caller}: column {column!r} must hold numbers ({exc})") from None


def _runs(df: Any, window: float | None, caller: str) -> dict[str, NDArray]:
    """The detection of every row of a results table, as arrays aligned with its rows."""
    pd = _pandas()
    if not isinstance(df, pd.DataFrame):
        raise ParameterError(
            f"{caller}: df must be a campaign's results DataFrame (auvblocks.campaign.sweep "
            f"or read_results), got {type(df).__name__}"
        )
    missing = [c for c in DETECTION_COLUMNS if c not in df.columns]
    if "fault" not in df.columns and "faults" not in df.columns:
        missing.append("fault or faults")
    if missing:
        raise ParameterError(
            f"{caller}: df lacks the column(s) {', '.join(missing)}: it reads a campaign's "
            "results table with its detection columns (auvblocks.campaign.sweep or "
            "read_results)"
        )
    ok = (df["status"] == "ok").to_numpy(dtype=bool, na_value=False)
    if not ok.any():
        raise ParameterError(f"{caller}: df has no run with status 'ok' ({len(df)} rows)")
    labels, onsets = _true_faults(df, ok, caller)
    if "duration" in df.columns:
        duration = _numbers(df, "duration", caller)
    else:
        duration = np.full(len(df), float(_scenario_default("duration")))
    delay = _numbers(df, "reconfiguration_window_s", caller)
    isolated_index = _numbers(df, "isolated_actuator", caller)
    false_alarms = _numbers(df, "false_alarms", caller)
    bad = ok & ~(np.isfinite(false_alarms) & (false_alarms >= 0))
    bad |= ok & ~(np.isfinite(duration) & (duration > 0))
    if bad.any():
        raise ParameterError(
            f"{caller}: row {df.index[int(np.argmax(bad))]!r} has status 'ok' but no valid "
            "false_alarms count or duration"
        )
    from ..model.signals import ACTUATOR_TABLE

    names = {a.index: a.name for a in ACTUATOR_TABLE}
    faulty = np.array([lab is not None for lab in labels]) & ok
    # a declaration before the onset is latched (the model-based detector keeps what it
    # isolated), so the response's "detection" at the onset is that false alarm's
    early = faulty & (false_alarms > 0)
    detected = faulty & np.isfinite(delay) & ~early
    if window is not None:
        detected &= delay <= window
    isolated = np.array(
        [
            names.get(int(isolated_index[i]), "none")
            if detected[i] and np.isfinite(isolated_index[i])
            else "none"
            for i in range(len(df))
        ],
        dtype=object,
    )
    onset = np.asarray(onsets, dtype=float)
    return {
        "ok": ok,
        "faulty": faulty,
        "label": np.asarray(labels, dtype=object),
        "detected": detected,
        "early": early,
        "delay": np.where(detected, delay, np.nan),
        "isolated": isolated,
        "false_alarms": np.where(ok, false_alarms, 0.0).astype(np.int64),
        "monitored_s": np.where(ok, np.where(faulty, onset, duration), 0.0),
    }


def _window(window: Any) -> float | None:
    return None if window is None else real(window, "window", lo=0.0, lo_open=True)


def _by(by: Any, df: pd.DataFrame, caller: str) -> tuple[str, ...]:
    if by is None:
        return ()
    names = (by,) if isinstance(by, str) else by
    if not isinstance(names, (list, tuple)) or not all(isinstance(n, str) for n in names):
        raise ParameterError(
            f"{caller}: by must be a column name or a list of them, got {shown(by)}"
        )
    missing = [n for n in names if n not in df.columns]
    if missing:
        raise ParameterError(f"{caller}: by names column(s) df does not have: {', '.join(missing)}")
    if len(set(names)) != len(names):
        raise ParameterError(f"{caller}: by names a column twice: {shown(by)}")
    return tuple(names)


def _groups(df: pd.DataFrame, by: tuple[str, ...], caller: str) -> list[tuple[tuple, NDArray]]:
    """(key, row positions) of each group, in the order of first appearance."""
    if not by:
        return [((), np.arange(len(df)))]
    try:
        grouped = df.groupby(list(by), dropna=False, sort=False).indices
    except TypeError as exc:
        raise ParameterError(f"{caller}: the by columns must hold plain values ({exc})") from None
    out = []
    for key, pos in grouped.items():
        key = key if isinstance(key, tuple) else (key,)
        out.append((tuple(_plain(k) for k in key), np.sort(np.asarray(pos))))
    return sorted(out, key=lambda kp: kp[1][0])


def _plain(value: Any) -> Any:
    """A table's value as a Python value (numpy scalars unwrapped; pandas' NA as None)."""
    if hasattr(value, "item") and np.ndim(value) == 0:
        value = value.item()
    if value is not None and type(value).__name__ in ("NAType", "NaTType"):
        return None
    return value


def _same(a: Any, b: Any) -> bool:
    nan = lambda v: isinstance(v, float) and math.isnan(v)  # noqa: E731
    return (nan(a) and nan(b)) or (not nan(a) and not nan(b) and a == b)


def _described(by: tuple[str, ...], key: tuple) -> str:
    return ", ".join(f"{n}={shown(v)}" for n, v in zip(by, key, strict=True)) or "all runs"


@dataclass(frozen=True, eq=False)
class CampaignDetection:
    """A campaign's detection metrics per group of runs (:func:`campaign_detection`).

    Attributes
    ----------
    by : tuple of str
        The columns that define the groups (empty: one group of every run).
    window : float or None
        A detection later than this after the onset counted as missed [s] (None: any
        detection before the end of the run counts).
    table : pandas.DataFrame
        One row per group, indexed by the group's number: the ``by`` columns, then
        ``runs`` (runs with status "ok"), ``failed`` (rows without metrics: errors and
        time-outs, left out of everything else), ``fault_free_runs``, ``faulty_runs``,
        ``detected``, ``missed``, ``missed_rate`` (missed / faulty runs),
        ``declared_before_onset`` (faulty runs with a false alarm before the onset:
        missed, see :func:`campaign_detection`), ``delay_median_s`` and
        ``delay_p95_s`` (over the faulty runs, a missed run counting as an infinite
        delay: :func:`censored_percentile`),
        ``detected_delay_median_s`` and ``detected_delay_p95_s`` (over the detected
        runs only), ``false_alarms`` (declarations before the onset, or anywhere in a
        fault-free run), ``false_alarm_runs`` (runs with at least one),
        ``monitored_h`` (the fault-free monitored time: fault-free runs' durations plus
        the time before the onset in faulty runs [h]), ``false_alarms_per_hour``,
        ``correctly_isolated`` and ``isolation_rate`` (faulty runs whose isolated
        actuator is the true one, over faulty runs). A rate or delay with nothing to
        count is NaN.
    confusion : pandas.DataFrame
        The confusion counts in long form: ``group`` (the row of ``table``), the ``by``
        columns, ``true`` (the fault's target), ``isolated`` (the isolated actuator, or
        ``"none"``: missed) and ``runs``.

    See Also
    --------
    campaign_detection, campaign_roc
    """

    by: tuple[str, ...]
    window: float | None
    table: pd.DataFrame
    confusion: pd.DataFrame

    def confusion_matrix(self, group: Any = None) -> pd.DataFrame:
        """One group's confusion matrix: true fault (rows) against isolated actuator.

        Parameters
        ----------
        group : tuple or value, optional
            The group's values of the ``by`` columns (a tuple, or the value itself with
            one ``by`` column); None when there is one group.

        Returns
        -------
        pandas.DataFrame
            Run counts, indexed by ``true`` (sorted), with the ``isolated`` columns
            sorted and ``"none"`` last.

        Raises
        ------
        ParameterError
            No such group, or None with several groups.
        """
        return self._matrix(self._group(group))

    def _key(self, i: int) -> tuple:
        return tuple(_plain(self.table[n].iloc[i]) for n in self.by)

    def _matrix(self, i: int) -> pd.DataFrame:
        pd = _pandas()
        rows = self.confusion[self.confusion["group"] == i]
        counts = rows.pivot_table(
            index="true", columns="isolated", values="runs", aggfunc="sum", fill_value=0
        )
        columns = sorted(set(counts.columns) - {"none"}) + ["none"]
        out = counts.reindex(columns=columns, fill_value=0).sort_index().astype("int64")
        out.columns = pd.Index(columns, name="isolated")
        return out

    def _group(self, group: Any) -> int:
        if group is None:
            if len(self.table) != 1:
                raise ParameterError(
                    f"confusion_matrix: {len(self.table)} groups (by {', '.join(self.by)}); "
                    "name one"
                )
            return 0
        key = group if isinstance(group, tuple) else (group,)
        if len(key) != len(self.by):
            raise ParameterError(
                f"confusion_matrix: group must give a value for each of {self.by}, "
                f"got {shown(group)}"
            )
        for i in range(len(self.table)):
            if all(_same(a, b) for a, b in zip(self._key(i), key, strict=True)):
                return i
        raise ParameterError(f"confusion_matrix: no group {_described(self.by, key)}")

    def as_dict(self) -> dict[str, Any]:
        """The summary as plain Python values (what ``detection.json`` holds).

        Returns
        -------
        dict
            ``by``, ``window_s`` and ``groups``: one dict per group with ``group`` (its
            ``by`` values by name), the columns of :attr:`table` and ``confusion``
            (``true``, ``isolated`` labels and the ``counts`` matrix). Infinite delays
            stay ``inf`` (``json`` writes ``Infinity``), missing values NaN.
        """
        groups = []
        for i in range(len(self.table)):
            m = self._matrix(i)
            groups.append(
                {
                    "group": dict(zip(self.by, self._key(i), strict=True)),
                    **{c: _plain(self.table[c].iloc[i]) for c in _SUMMARY_COLUMNS},
                    "confusion": {
                        "true": list(m.index),
                        "isolated": list(m.columns),
                        "counts": m.to_numpy().tolist(),
                    },
                }
            )
        return {"by": list(self.by), "window_s": self.window, "groups": groups}


def campaign_detection(
    df: pd.DataFrame, *, by: str | Sequence[str] | None = None, window: float | None = None
) -> CampaignDetection:
    """Detection metrics of a campaign, per group of runs.

    Reads the detection columns of a results table (:data:`DETECTION_COLUMNS`) and
    each run's true fault from its case: the short form ``fault`` (a total loss of
    that actuator at ``fault_time``; ``"none"`` for none) and the fault specs of
    ``faults``. A run's fault is the target of its first fault (several targets with
    the same first onset joined by ``+``), its onset that fault's onset -- the
    definitions of :class:`~auvblocks.sim.metrics.DetectionMetrics`.

    Parameters
    ----------
    df : pandas.DataFrame
        A campaign's results (:func:`auvblocks.campaign.sweep`,
        :func:`auvblocks.campaign.read_results`). Rows whose ``status`` is not
        ``"ok"`` are counted as ``failed`` and otherwise left out.
    by : str or sequence of str, optional
        Columns to group the runs by (e.g. ``["detector.kind", "controller"]``); None:
        one group of every run.
    window : float, optional
        A detection later than this after the onset counts as missed, with nothing
        isolated [s] (> 0). None: any detection counts.

    Returns
    -------
    CampaignDetection
        The table of per-group metrics and the confusion counts.

    Raises
    ------
    ParameterError
        ``df`` is not a DataFrame, lacks the detection or fault columns, has no run
        with status "ok", or a row's fault cannot be read; ``by`` names a column ``df``
        lacks; ``window`` is not a number > 0.

    See Also
    --------
    campaign_roc : the trade-off over a threshold swept in the campaign.
    campaign_metrics : the same metrics from :class:`RunOutcome` records.

    Notes
    -----
    The delays are the rows' ``reconfiguration_window_s`` (the declaration's time
    from the onset), so their resolution is the campaign's output sampling ``dt``. A
    faulty run that declared a fault before the onset (``false_alarms > 0``) is not
    detected: the model-based detector latches what it isolated, so the declaration
    the response finds at the onset is that false alarm's. A missed run enters
    ``delay_median_s`` and ``delay_p95_s`` as an infinite delay
    (:func:`censored_percentile`: the smallest delay within which at least 95 % of
    the faulty runs were detected), so with more than 5 % missed the 95th percentile is
    infinite; ``detected_delay_*`` are the detected runs' own median and 95th
    percentile (numpy's linear rule, as :func:`campaign_metrics`).

    Examples
    --------
    >>> import pandas as pd
    >>> df = pd.DataFrame({
    ...     "fault": ["aft", "aft", "none"], "fault_time": [10.0, 10.0, 0.0],
    ...     "duration": [60.0, 60.0, 3600.0], "status": ["ok"] * 3,
    ...     "detection_time": [10.4, float("nan"), float("nan")],
    ...     "reconfiguration_window_s": [0.4, float("nan"), float("nan")],
    ...     "isolated_actuator": [1.0, float("nan"), float("nan")],
    ...     "false_alarms": [0.0, 0.0, 2.0]})
    >>> d = campaign_detection(df)
    >>> int(d.table["missed"].iloc[0]), float(d.table["delay_p95_s"].iloc[0])
    (1, inf)
    >>> round(float(d.table["false_alarms_per_hour"].iloc[0]), 3)
    1.989
    """
    caller = "campaign_detection"
    window = _window(window)
    r = _runs(df, window, caller)
    names = _by(by, df, caller)
    pd = _pandas()
    records, confusion = [], []
    for g, (key, pos) in enumerate(_groups(df, names, caller)):
        use = pos[r["ok"][pos]]
        faulty = use[r["faulty"][use]]
        hit = faulty[r["detected"][faulty]]
        delays = r["delay"][hit]
        missed = int(faulty.size - hit.size)
        fa = r["false_alarms"][use]
        hours = float(r["monitored_s"][use].sum()) / 3600.0
        right = int(sum(r["isolated"][i] == r["label"][i] for i in faulty))
        nan = math.nan
        records.append(
            {
                **dict(zip(names, key, strict=True)),
                "runs": int(use.size),
                "failed": int(pos.size - use.size),
                "fault_free_runs": int(use.size - faulty.size),
                "faulty_runs": int(faulty.size),
                "detected": int(hit.size),
                "missed": missed,
                "missed_rate": missed / faulty.size if faulty.size else nan,
                "declared_before_onset": int(np.count_nonzero(r["early"][faulty])),
                "delay_median_s": censored_percentile(delays, missed, 50.0),
                "delay_p95_s": censored_percentile(delays, missed, 95.0),
                "detected_delay_median_s": float(np.median(delays)) if delays.size else nan,
                "detected_delay_p95_s": float(np.percentile(delays, 95)) if delays.size else nan,
                "false_alarms": int(fa.sum()),
                "false_alarm_runs": int(np.count_nonzero(fa)),
                "monitored_h": hours,
                "false_alarms_per_hour": float(fa.sum()) / hours if hours > 0 else nan,
                "correctly_isolated": right,
                "isolation_rate": right / faulty.size if faulty.size else nan,
            }
        )
        pairs: dict[tuple[str, str], int] = {}
        for i in faulty:
            pair = (r["label"][i], r["isolated"][i])
            pairs[pair] = pairs.get(pair, 0) + 1
        for (true, iso), n in sorted(pairs.items()):
            confusion.append(
                {"group": g, **dict(zip(names, key, strict=True)), "true": true,
                 "isolated": iso, "runs": n}
            )  # fmt: skip
    table = pd.DataFrame(records, columns=[*names, *_SUMMARY_COLUMNS])
    columns = ["group", *names, "true", "isolated", "runs"]
    return CampaignDetection(names, window, table, pd.DataFrame(confusion, columns=columns))


@dataclass(frozen=True, eq=False)
class CampaignRoc:
    """False alarms against detections over a threshold swept in a campaign (:func:`campaign_roc`).

    Attributes
    ----------
    threshold : str
        The threshold's column (e.g. ``"detector.cusum_threshold"``).
    window : float or None
        A faulty run counts as detected when it is detected within this time of the
        onset [s] (None: at any time).
    by : tuple of str
        The columns that define the groups, one curve each (empty: one curve).
    points : pandas.DataFrame
        One row per group and threshold value (decreasing within a group): ``group``
        (the row of :attr:`areas`), the ``by`` columns, ``threshold``,
        ``fault_free_runs``, ``false_alarm_runs`` (fault-free runs with at least one
        false alarm), ``false_alarm_rate`` (their fraction), ``faulty_runs``,
        ``detected_runs`` (detected within ``window``) and ``detection_rate``.
    areas : pandas.DataFrame
        One row per group: the ``by`` columns, ``thresholds`` (how many values) and
        ``auc``, the area under the curve of its points closed by (0, 0) and (1, 1).

    See Also
    --------
    campaign_roc, auc
    """

    threshold: str
    window: float | None
    by: tuple[str, ...]
    points: pd.DataFrame
    areas: pd.DataFrame

    @property
    def auc(self) -> float:
        """The area under the curve when there is one group (else see :attr:`areas`)."""
        if len(self.areas) != 1:
            raise ParameterError(
                f"CampaignRoc.auc: {len(self.areas)} curves (by {', '.join(self.by)}); "
                "read CampaignRoc.areas"
            )
        return float(self.areas["auc"].iloc[0])

    def as_dict(self) -> dict[str, Any]:
        """The curves as plain Python values (what ``roc.json`` holds).

        Returns
        -------
        dict
            ``threshold``, ``window_s``, ``by`` and ``curves``: one dict per group with
            ``group`` (its ``by`` values by name), ``auc`` and ``points`` (a list of
            dicts with the columns of :attr:`points` but ``group`` and the ``by``
            columns).
        """
        curves = []
        for g in range(len(self.areas)):
            pts = self.points[self.points["group"] == g].drop(columns=["group", *self.by])
            curves.append(
                {
                    "group": {n: _plain(self.areas[n].iloc[g]) for n in self.by},
                    "auc": float(self.areas["auc"].iloc[g]),
                    "points": [
                        {c: _plain(v) for c, v in p.items()} for p in pts.to_dict("records")
                    ],
                }
            )
        return {
            "threshold": self.threshold,
            "window_s": self.window,
            "by": list(self.by),
            "curves": curves,
        }


def campaign_roc(
    df: pd.DataFrame,
    threshold: str = "detector.cusum_threshold",
    window: float | None = 2.0,
    *,
    by: str | Sequence[str] | None = None,
) -> CampaignRoc:
    """The ROC of a campaign over a threshold it sweeps: false alarms against detections.

    At each value of the threshold column: the fraction of fault-free runs that raised
    a false alarm, and the fraction of faulty runs detected within ``window`` of the
    onset (the true fault, its onset and what counts as detected as in
    :func:`campaign_detection`: a run that declared before the onset is not). The area
    under the curve is :func:`auc` of these points closed by (0, 0) -- a threshold
    no statistic reaches -- and (1, 1) -- one every run exceeds.

    Parameters
    ----------
    df : pandas.DataFrame
        A campaign's results (:func:`auvblocks.campaign.sweep`,
        :func:`auvblocks.campaign.read_results`), with runs with and without a fault
        at each threshold value. Rows whose ``status`` is not "ok", or without a value
        of the threshold (e.g. the ideal detector's, in a table that holds both), are
        left out.
    threshold : str
        The threshold's column (default ``"detector.cusum_threshold"``, the CUSUM's
        :math:`h` of the model-based detector: ``--param detector.cusum_threshold=...``).
    window : float or None
        Detection within this time of the onset [s] (> 0; default 2 s); None: any
        detection before the end of the run.
    by : str or sequence of str, optional
        Columns to draw one curve per group of (e.g. ``"controller"``).

    Returns
    -------
    CampaignRoc
        The points and the area of each curve.

    Raises
    ------
    ParameterError
        As :func:`campaign_detection`; and: ``df`` has no column ``threshold`` or it
        does not hold numbers, a group with a single threshold value, a threshold value
        without fault-free runs or without faulty runs, ``by`` holding ``threshold``.

    See Also
    --------
    campaign_detection, roc_curve, auc

    Notes
    -----
    Each threshold value is its own set of closed-loop runs: after a false alarm the
    allocation reconfigures, so a run at one threshold is not the run at another with
    a different decision. With common seeds across the values the curves of a
    campaign still compare the thresholds on the same noise.

    Examples
    --------
    >>> import pandas as pd
    >>> nan = float("nan")
    >>> df = pd.DataFrame({
    ...     "detector.cusum_threshold": [2, 2, 8, 8],
    ...     "fault": ["none", "aft", "none", "aft"], "fault_time": [0.0, 10.0, 0.0, 10.0],
    ...     "duration": [60.0] * 4, "status": ["ok"] * 4,
    ...     "detection_time": [nan, 10.4, nan, 13.0],
    ...     "reconfiguration_window_s": [nan, 0.4, nan, 3.0],
    ...     "isolated_actuator": [nan, 1.0, nan, 1.0],
    ...     "false_alarms": [1.0, 0.0, 0.0, 0.0]})
    >>> roc = campaign_roc(df, window=2.0)
    >>> roc.points[["threshold", "false_alarm_rate", "detection_rate"]].values.tolist()
    [[8.0, 0.0, 0.0], [2.0, 1.0, 1.0]]
    >>> roc.auc
    0.5
    """
    caller = "campaign_roc"
    pd = _pandas()
    if not isinstance(threshold, str):
        raise ParameterError(f"{caller}: threshold must be a column name, got {shown(threshold)}")
    if isinstance(df, pd.DataFrame) and threshold not in df.columns:
        raise ParameterError(
            f"{caller}: df has no column {threshold!r}: a ROC needs the threshold as a "
            f"campaign axis (e.g. --param {threshold}=5,10,20)"
        )
    window = _window(window)
    r = _runs(df, window, caller)
    names = _by(by, df, caller)
    if threshold in names:
        raise ParameterError(f"{caller}: by must not hold the threshold {threshold!r}")
    h = _numbers(df, threshold, caller)
    use = r["ok"] & np.isfinite(h)
    if not use.any():
        raise ParameterError(f"{caller}: no run with status 'ok' has a value of {threshold!r}")
    points, areas = [], []
    for g, (key, pos) in enumerate(_groups(df[use], names, caller)):
        rows = np.flatnonzero(use)[pos]
        values = np.unique(h[rows])[::-1]
        where = _described(names, key)
        if values.size < 2:
            raise ParameterError(
                f"{caller}: {where}: {threshold} takes the single value {values[0]:g}; a ROC "
                "needs two values or more"
            )
        fpr, tpr = [], []
        for v in values:
            at = rows[h[rows] == v]
            free, faulty = at[~r["faulty"][at]], at[r["faulty"][at]]
            for what, runs in (("fault-free", free), ("faulty", faulty)):
                if not runs.size:
                    raise ParameterError(
                        f"{caller}: {where}: {threshold}={v:g} has no {what} runs; a ROC needs "
                        "both (e.g. --fault none with the faults)"
                    )
            alarmed = int(np.count_nonzero(r["false_alarms"][free]))
            hit = int(np.count_nonzero(r["detected"][faulty]))
            fpr.append(alarmed / free.size)
            tpr.append(hit / faulty.size)
            points.append(
                {"group": g, **dict(zip(names, key, strict=True)), "threshold": float(v),
                 "fault_free_runs": int(free.size), "false_alarm_runs": alarmed,
                 "false_alarm_rate": fpr[-1], "faulty_runs": int(faulty.size),
                 "detected_runs": hit, "detection_rate": tpr[-1]}
            )  # fmt: skip
        area = auc([0.0, *fpr, 1.0], [0.0, *tpr, 1.0])
        areas.append(
            {**dict(zip(names, key, strict=True)), "thresholds": int(values.size), "auc": area}
        )
    columns = ["group", *names, "threshold", "fault_free_runs", "false_alarm_runs",
               "false_alarm_rate", "faulty_runs", "detected_runs", "detection_rate"]  # fmt: skip
    return CampaignRoc(
        threshold,
        window,
        names,
        pd.DataFrame(points, columns=columns),
        pd.DataFrame(areas, columns=[*names, "thresholds", "auc"]),
    )
