"""Fault campaigns and Monte Carlo studies on any ``concurrent.futures.Executor``.

A *case* is a flat mapping from parameter names to values, e.g.::

    {"controller": "proposed", "fault": "aft", "fault_time": 40.0,
     "vehicle.F_lim": 45.0, "vehicle.M.scale": 1.1}

Parameter names (see :func:`parameter_names`):

- a :class:`~auvblocks.Scenario` field: ``controller``, ``fault`` (``"none"`` or
  None for no fault), ``fault_time``, ``duration``, ``actuator_model``,
  ``allocation``, ``coriolis``, ``restoring``, ``dt``;
- a solver option: ``solver.method``, ``solver.rtol``, ``solver.atol``,
  ``solver.max_step``;
- a vehicle or gain field, set to a value: ``vehicle.F_lim``, ``gains.k_f``, ...;
- a numeric vehicle or gain field, multiplied by a factor: ``vehicle.M.scale``,
  ``gains.Kp.scale``, ... (this is what :func:`monte_carlo` draws);
- bookkeeping, carried into the results unchanged: ``sample``.

:func:`grid` and :func:`monte_carlo` build lists of cases and check every one
(names and values) before returning; :func:`sweep` runs them on an executor and
returns one DataFrame row per case. A case that fails while running becomes a
row with ``status == "error"`` and the error message; the campaign goes on.

Workers return metric rows only, never responses, so memory per worker stays
flat however long the campaign.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import math
import multiprocessing
import os
import resource
import sys
import time
from collections.abc import Iterable, Mapping, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import AuvblocksError, MissingExtraError, ParameterError
from ..model.params import Gains, Vehicle, paper_gains, paper_vehicle
from ..sim.metrics import PaperMetrics, paper_metrics
from ..sim.simulate import Scenario, SolverOptions, simulate

__all__ = [
    "CampaignError",
    "DEFAULT_UNCERTAIN",
    "METRIC_COLUMNS",
    "build_scenario",
    "dask_executor",
    "grid",
    "monte_carlo",
    "parameter_names",
    "parse_range",
    "run_case",
    "save",
    "summary_figure",
    "sweep",
    "add_arguments",
    "run",
]

#: Scenario fields a case may set directly.
SCENARIO_PARAMS = (
    "controller",
    "fault",
    "fault_time",
    "duration",
    "actuator_model",
    "allocation",
    "coriolis",
    "restoring",
    "dt",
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

#: What :func:`monte_carlo` perturbs by default: the model (M, D) and the actuator limits.
DEFAULT_UNCERTAIN = (
    "vehicle.M",
    "vehicle.D_lin",
    "vehicle.D_quad",
    "vehicle.F_lim",
    "vehicle.M_lim",
)

#: Metric columns of the results, in order (from :class:`~auvblocks.PaperMetrics`).
METRIC_COLUMNS = tuple(f.name for f in dataclasses.fields(PaperMetrics))
#: Run bookkeeping columns of the results.
RUN_COLUMNS = (
    "status",
    "error",
    "nfev",
    "wall_time_s",
    "cpu_time_s",
    "worker_pid",
    "worker_rss_mb",
)


class CampaignError(AuvblocksError, RuntimeError):
    """A campaign could not start (e.g. the Dask scheduler is unreachable)."""


# --------------------------------------------------------------------------- names


def parameter_names() -> tuple[str, ...]:
    """Every parameter name a case may use (``.scale`` forms included)."""
    names = list(SCENARIO_PARAMS) + list(SOLVER_PARAMS) + list(META_PARAMS)
    for group, fields in _FIELDS.items():
        names += [f"{group}.{f}" for f in fields]
        names += [f"{group}.{f}.scale" for f in _SCALABLE[group]]
    return tuple(names)


_KNOWN = frozenset(parameter_names())


def _canonical(name: str) -> str:
    """``vehicle__F_lim`` (keyword-argument spelling) -> ``vehicle.F_lim``."""
    return name.replace("__", ".")


def _check_name(name: str) -> str:
    canon = _canonical(str(name))
    if canon not in _KNOWN:
        import difflib

        close = difflib.get_close_matches(canon, sorted(_KNOWN), n=3)
        hint = f"; did you mean {', '.join(map(repr, close))}?" if close else ""
        raise ParameterError(
            f"unknown parameter {name!r}{hint} (see auvblocks.sweep.parameter_names())"
        )
    return canon


# ----------------------------------------------------------------------- scenarios


def _fault_value(v):
    return None if v is None or (isinstance(v, str) and v.lower() == "none") else v


#: Output sampling of a campaign case [s] unless the case sets ``dt``. Campaign rows keep
#: metrics, not trajectories; against the Scenario default of 0.05 s it changes the five
#: paper scenarios' metrics by at most 0.03 deg and 0.003 s (below the printed 0.1) and
#: cuts the cost of a baseline case by about a third (analysis/campaign_throughput.md).
CAMPAIGN_DT = 0.2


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

    Raises
    ------
    ParameterError
        For an unknown name or an invalid value; the message names both.
    """
    scen: dict[str, Any] = {}
    solver: dict[str, Any] = {}
    groups: dict[str, dict[str, Any]] = {"vehicle": {}, "gains": {}}
    scales: dict[str, dict[str, float]] = {"vehicle": {}, "gains": {}}
    for raw, value in case.items():
        name = _check_name(raw)
        if name in META_PARAMS:
            continue
        if name in SCENARIO_PARAMS:
            scen[name] = _fault_value(value) if name == "fault" else value
        elif name.startswith("solver."):
            solver[name.split(".", 1)[1]] = value
        else:
            parts = name.split(".")
            if len(parts) == 3:
                try:
                    factor = float(value)
                except (TypeError, ValueError) as exc:
                    raise ParameterError(f"{name} must be a real factor, got {value!r}") from exc
                if not (math.isfinite(factor) and factor > 0):
                    raise ParameterError(f"{name} must be a finite factor > 0, got {value!r}")
                scales[parts[0]][parts[1]] = factor
            else:
                groups[parts[0]][parts[1]] = value
    bases = {"vehicle": paper_vehicle(), "gains": paper_gains()}
    for group in ("vehicle", "gains"):
        if not groups[group] and not scales[group]:
            continue
        base = bases[group]
        changes = dict(groups[group])
        for field, factor in scales[group].items():
            current = changes.get(field, getattr(base, field))
            if isinstance(current, tuple):
                changes[field] = tuple(float(c) * factor for c in current)
            else:
                changes[field] = np.asarray(current, dtype=float) * factor
        scen[group] = base.replace(**changes)
    if solver:
        scen["solver"] = SolverOptions(**solver)
    if scen.get("fault") is None:
        scen.pop("fault_time", None)  # a fault time means nothing without a fault
    scen.setdefault("dt", CAMPAIGN_DT)
    return Scenario(**scen)


def _normalise(case: Mapping[str, Any], index: int | None = None) -> dict[str, Any]:
    """Canonical names, ``"none"`` for no fault, and a check that the scenario builds."""
    out = {_check_name(k): v for k, v in case.items()}
    if "fault" in out:
        out["fault"] = _fault_value(out["fault"]) or "none"
        if out["fault"] == "none":
            out["fault_time"] = 0.0
    try:
        build_scenario(out)
    except ParameterError as exc:
        where = f"case {index}" if index is not None else "case"
        raise ParameterError(f"{where} {out}: {exc}") from exc
    return out


def _axis(name: str, values) -> list:
    if isinstance(values, str) or not isinstance(values, Iterable):
        values = [values]
    values = list(values)
    if not values:
        raise ParameterError(f"{name} must have at least one value, got an empty list")
    return values


def grid(params: Mapping[str, Any] | None = None, **axes) -> list[dict[str, Any]]:
    """Every combination of the given parameter values (a full factorial design).

    Parameters
    ----------
    params : mapping, optional
        Parameter name -> value or sequence of values; use this for dotted names
        (``{"vehicle.F_lim": [40, 50]}``).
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
        Unknown name, empty axis, or a combination that is not a valid Scenario
        (e.g. ``fault_time >= duration``); raised before anything runs.

    Examples
    --------
    >>> cases = grid(fault=["aft", "surface"], fault_time=[25.0, 50.0],
    ...              controller=["baseline", "proposed"])
    >>> len(cases)
    8
    """
    merged = {**(params or {}), **axes}
    names = [_check_name(k) for k in merged]
    if len(set(names)) != len(names):
        raise ParameterError(f"a parameter is given twice: {list(merged)}")
    values = [_axis(n, v) for n, v in zip(names, merged.values(), strict=False)]
    cases, seen = [], set()
    for combo in itertools.product(*values):
        case = _normalise(dict(zip(names, combo, strict=False)), len(cases))
        key = repr(sorted(case.items(), key=lambda kv: kv[0]))
        if key not in seen:
            seen.add(key)
            cases.append(case)
    return cases


def monte_carlo(
    n: int,
    seed: int = 0,
    *,
    spread: float = 0.2,
    uncertain: Sequence[str] = DEFAULT_UNCERTAIN,
    params: Mapping[str, Any] | None = None,
    **axes,
) -> list[dict[str, Any]]:
    """Seeded random perturbations of the vehicle (and optionally gains), crossed with a grid.

    Sample ``i`` multiplies each field in ``uncertain`` by its own factor drawn
    uniformly from [1 - spread, 1 + spread] (one factor per field: a scaled M
    stays symmetric positive definite). Every sample is run for every
    combination of ``axes``, so the controllers are compared on the same
    vehicles (a paired design).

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
    params, **axes
        Grid axes, as for :func:`grid`.

    Returns
    -------
    list of dict
        ``n * len(grid(...))`` cases, each with a ``sample`` number and a
        ``<field>.scale`` factor for every uncertain field.
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
        raise ParameterError(f"Monte Carlo count n must be an integer, got {n!r}")
    if n < 0:
        raise ParameterError(f"Monte Carlo count n must be >= 0, got {n}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ParameterError(f"seed must be a non-negative integer, got {seed!r}")
    try:
        spread = float(spread)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"spread must be a real number in [0, 1), got {spread!r}") from exc
    if not 0.0 <= spread < 1.0:
        raise ParameterError(f"spread must be in [0, 1), got {spread}")
    scale_names = []
    for u in uncertain:
        canon = _canonical(u)
        parts = canon.split(".")
        if len(parts) != 2 or parts[0] not in _SCALABLE or parts[1] not in _SCALABLE[parts[0]]:
            raise ParameterError(
                f"uncertain field {u!r} is not a numeric vehicle.<field> or gains.<field>; "
                f"choose from {[f'{g}.{f}' for g, fs in _SCALABLE.items() for f in fs]}"
            )
        scale_names.append(f"{canon}.scale")
    if len(set(scale_names)) != len(scale_names):
        raise ParameterError(f"an uncertain field is given twice: {list(uncertain)}")
    base = grid(params, **axes)
    clash = [s for s in scale_names if any(s in c for c in base)]
    if clash:
        raise ParameterError(f"{clash} are both grid axes and uncertain fields")
    rng = np.random.default_rng(int(seed))
    factors = rng.uniform(1.0 - spread, 1.0 + spread, size=(int(n), len(scale_names)))
    cases = []
    for i in range(int(n)):
        draw = {s: float(f) for s, f in zip(scale_names, factors[i], strict=False)}
        for case in base:
            cases.append(_normalise({"sample": i, **case, **draw}, len(cases)))
    return cases


def parse_range(spec: str, name: str = "value") -> list[float]:
    """Parse ``start:stop:step`` (stop included), ``a,b,c`` or a single number.

    Parameters
    ----------
    spec : str
        ``"10:150:10"`` -> 10, 20, ..., 150; ``"25,50"`` -> 25, 50; ``"40"`` -> 40.
    name : str
        The option being parsed, for error messages.

    Raises
    ------
    ParameterError
        Not numbers, a step <= 0, stop < start, or more than 10 000 values.
    """
    text = str(spec).strip()

    def num(s: str) -> float:
        try:
            v = float(s)
        except ValueError:
            raise ParameterError(
                f"{name} {spec!r}: {s!r} is not a number (expected start:stop:step, "
                f"a,b,c or one number)"
            ) from None
        if not math.isfinite(v):
            raise ParameterError(f"{name} {spec!r}: {s!r} is not finite")
        return v

    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise ParameterError(
                f"{name} {spec!r}: a range is start:stop:step (three numbers), got "
                f"{len(parts)} part(s)"
            )
        start, stop, step = (num(p) for p in parts)
        if step <= 0:
            raise ParameterError(f"{name} {spec!r}: step must be > 0, got {step}")
        if stop < start:
            raise ParameterError(f"{name} {spec!r}: stop {stop} is before start {start}")
        count = int(math.floor((stop - start) / step + 1e-9)) + 1
        if count > 10_000:
            raise ParameterError(f"{name} {spec!r}: {count} values (more than 10 000)")
        return [float(round(start + k * step, 12)) for k in range(count)]
    if not text:
        raise ParameterError(f"{name}: empty value")
    return [num(p) for p in text.split(",")]


# ------------------------------------------------------------------------- running


def _rss_mb() -> float:
    """Peak resident set size of this process so far [MB] (Linux reports KiB)."""
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / (1024.0 * 1024.0) if sys.platform == "darwin" else peak / 1024.0


def _finite(v):
    return float("nan") if v is None else float(v)


def run_case(case: Mapping[str, Any]) -> dict[str, Any]:
    """Simulate one case and return its results row (never raises for a failed run).

    Returns
    -------
    dict
        The case's parameters, the :data:`METRIC_COLUMNS` (NaN where a value
        does not exist, e.g. a settling time when the error never settles),
        ``status`` ("ok" or "error"), ``error`` (``"Type: message"`` or ""),
        ``nfev``, ``wall_time_s``, ``cpu_time_s`` (CPU time of the worker process
        for this case), ``worker_pid`` and ``worker_rss_mb`` (peak RSS of the
        worker process so far).
    """
    row: dict[str, Any] = dict(case)
    start, cpu = time.perf_counter(), time.process_time()
    try:
        scenario = build_scenario(case)
        resp = simulate(scenario)
        metrics = paper_metrics(resp).as_dict()
        nfev = int(resp.nfev)
        del resp
        row.update({k: _finite(metrics[k]) for k in METRIC_COLUMNS})
        row.update(status="ok", error="", nfev=nfev)
    except Exception as exc:  # a failed case is a row, never a lost campaign
        row.update({k: float("nan") for k in METRIC_COLUMNS})
        row.update(status="error", error=f"{type(exc).__name__}: {exc}", nfev=-1)
    row.update(
        wall_time_s=time.perf_counter() - start,
        cpu_time_s=time.process_time() - cpu,
        worker_pid=os.getpid(),
        worker_rss_mb=_rss_mb(),
    )
    return row


def run_cases(cases: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """:func:`run_case` over a batch (the unit of work sent to an executor)."""
    return [run_case(c) for c in cases]


def _default_executor(max_workers: int | None) -> ProcessPoolExecutor:
    # forkserver: no fork of a multi-threaded parent (tqdm, Dask, BLAS threads)
    method = "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"
    return ProcessPoolExecutor(
        max_workers=max_workers or os.cpu_count() or 1,
        mp_context=multiprocessing.get_context(method),
    )


def sweep(
    cases: Sequence[Mapping[str, Any]],
    executor: Executor | None = None,
    progress: bool = True,
    *,
    chunksize: int | None = None,
    max_workers: int | None = None,
):
    """Run a campaign: every case on the executor, one DataFrame row per case.

    Parameters
    ----------
    cases : sequence of mapping
        From :func:`grid`, :func:`monte_carlo` or hand-made dicts (checked here).
    executor : concurrent.futures.Executor, optional
        Default: a process pool with ``max_workers`` processes (all cores),
        shut down afterwards. A Dask cluster: ``distributed.Client(address)
        .get_executor()`` or :func:`dask_executor`. A given executor is left running.
    progress : bool
        Show a tqdm progress bar (on stderr).
    chunksize : int, optional
        Cases per task; default about 1 % of the campaign, between 1 and 32.
    max_workers : int, optional
        Processes of the default pool.

    Returns
    -------
    pandas.DataFrame
        Ordered as ``cases``, indexed by case number (``case``): the parameter
        columns, :data:`METRIC_COLUMNS`, then ``status``, ``error``, ``nfev``,
        ``wall_time_s``, ``cpu_time_s``, ``worker_pid``, ``worker_rss_mb``.

    Raises
    ------
    ParameterError
        An invalid case, before anything runs.
    """
    try:
        import pandas as pd
        from tqdm.auto import tqdm
    except ImportError as exc:
        raise MissingExtraError(
            f"sweep needs the campaign extra ({exc.name} is missing): "
            "pip install 'auvblocks[campaign]'"
        ) from exc

    cases = [_normalise(c, i) for i, c in enumerate(cases)]
    if chunksize is None:
        chunksize = max(1, min(32, len(cases) // 100))
    elif isinstance(chunksize, bool) or not isinstance(chunksize, int) or chunksize < 1:
        raise ParameterError(f"chunksize must be an integer >= 1, got {chunksize!r}")
    if max_workers is not None and (not isinstance(max_workers, int) or max_workers < 1):
        raise ParameterError(f"max_workers must be an integer >= 1, got {max_workers!r}")
    batches = [
        list(range(i, min(i + chunksize, len(cases)))) for i in range(0, len(cases), chunksize)
    ]
    rows: list[dict[str, Any] | None] = [None] * len(cases)
    own = executor is None
    pool = _default_executor(max_workers) if own and cases else executor
    try:
        with tqdm(
            total=len(cases), disable=not progress, unit="case", desc="auvblocks sweep"
        ) as bar:
            futures = {pool.submit(run_cases, [cases[i] for i in b]): b for b in batches}
            for fut in as_completed(futures):
                idx = futures.pop(fut)
                try:
                    result = fut.result()
                except Exception as exc:  # the worker itself died, or pickling failed
                    result = [
                        {
                            **cases[i],
                            **{k: float("nan") for k in METRIC_COLUMNS},
                            "status": "error",
                            "error": f"{type(exc).__name__}: {exc}",
                            "nfev": -1,
                            "wall_time_s": float("nan"),
                            "cpu_time_s": float("nan"),
                            "worker_pid": -1,
                            "worker_rss_mb": float("nan"),
                        }
                        for i in idx
                    ]
                for i, r in zip(idx, result, strict=False):
                    rows[i] = r
                bar.update(len(idx))
    finally:
        if own and pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
    params = []
    for c in cases:
        params += [k for k in c if k not in params]
    columns = params + list(METRIC_COLUMNS) + list(RUN_COLUMNS)
    df = pd.DataFrame(rows, columns=columns)
    df.index.name = "case"
    return df


def dask_executor(address: str, timeout: float = 10.0):
    """An executor on the Dask scheduler at ``address``, checked reachable now.

    Parameters
    ----------
    address : str
        Scheduler address, e.g. ``"tcp://10.0.0.5:8786"``.
    timeout : float
        Seconds to wait for the connection [s].

    Returns
    -------
    (distributed.Client, Executor)
        Close the client when done.

    Raises
    ------
    CampaignError
        If distributed is not installed or the scheduler cannot be reached.
    """
    try:
        from distributed import Client
    except ImportError as exc:
        raise CampaignError(
            "--dask needs the 'distributed' package: install auvblocks[dask]"
        ) from exc
    try:
        client = Client(address, timeout=timeout)
    except (OSError, TimeoutError, ValueError) as exc:
        raise CampaignError(
            f"cannot reach the Dask scheduler at address {address!r} within {timeout} s: {exc}"
        ) from exc
    return client, client.get_executor()


# -------------------------------------------------------------------------- output


def save(df, out: str | os.PathLike, stem: str = "results") -> dict[str, Path]:
    """Write ``out/<stem>.csv`` and ``out/<stem>.parquet``; return their paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"csv": out / f"{stem}.csv", "parquet": out / f"{stem}.parquet"}
    df.to_csv(paths["csv"])
    df.to_parquet(paths["parquet"])
    return paths


def summary_figure(df, path: str | os.PathLike | None = None):
    """One summary figure of a campaign.

    With several Monte Carlo samples: histograms of depth settling time and
    post-fault pitch peak by controller and fault. Otherwise: those metrics
    against fault time, one line per controller and fault.
    """
    import matplotlib

    if path is not None:
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    ok = df[df["status"] == "ok"]
    metrics = [
        ("depth_settling_s", "depth settling time (s)"),
        ("pitch_post_fault_peak_deg", "post-fault peak pitch error (deg)"),
        ("pitch_settling_s", "pitch settling time (s)"),
    ]
    fig, axes = plt.subplots(
        1, len(metrics), figsize=(4.2 * len(metrics), 3.4), layout="constrained"
    )
    keys = [k for k in ("controller", "fault") if k in ok]
    groups = list(ok.groupby(keys)) if keys else [(("all",), ok)]
    mc = "sample" in ok and ok["sample"].nunique() > 1
    for ax, (col, label) in zip(axes, metrics, strict=False):
        for key, g in groups:
            lab = " / ".join(map(str, key if isinstance(key, tuple) else (key,)))
            vals = g[col].dropna()
            if mc:
                if len(vals):
                    ax.hist(vals, bins=20, alpha=0.5, label=lab)
                ax.set_xlabel(label)
                ax.set_ylabel("cases")
            elif "fault_time" in g and g["fault_time"].nunique() > 1:
                g = g.sort_values("fault_time")
                ax.plot(g["fault_time"], g[col], marker="o", ms=3, label=lab)
                ax.set_xlabel("fault time (s)")
                ax.set_ylabel(label)
            else:
                ax.bar(lab, vals.mean() if len(vals) else np.nan)
                ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    n_err = int((df["status"] != "ok").sum())
    fig.suptitle(
        f"auvblocks sweep: {len(df)} cases, {n_err} failed (NaN = never settled)", fontsize=9
    )
    if path is not None:
        fig.savefig(path, dpi=110)
        plt.close(fig)
    return fig


# ----------------------------------------------------------------------------- CLI


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``auvblocks sweep``."""
    parser.add_argument(
        "--fault",
        action="append",
        choices=["aft", "surface", "none"],
        help="fault type (repeatable; default aft and surface)",
    )
    parser.add_argument(
        "--fault-time",
        action="append",
        metavar="SPEC",
        help="fault onset [s]: start:stop:step (stop included), a,b or one "
        "number (repeatable; default 25,50)",
    )
    parser.add_argument(
        "--controller",
        action="append",
        choices=["baseline", "proposed"],
        help="controller (repeatable; default both)",
    )
    parser.add_argument("--duration", type=float, default=300.0, help="horizon [s] (300)")
    parser.add_argument(
        "--actuator-model",
        default="filter_then_saturate",
        choices=["filter_then_saturate", "saturate_then_filter"],
    )
    parser.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME=SPEC",
        help="another grid axis, e.g. vehicle.F_lim=40:60:10 or "
        "solver.method=Radau,LSODA (repeatable)",
    )
    parser.add_argument(
        "--monte-carlo",
        type=int,
        metavar="N",
        help="N seeded samples of +-spread uncertainty, crossed with the grid",
    )
    parser.add_argument("--seed", type=int, default=0, help="Monte Carlo seed (0)")
    parser.add_argument("--spread", type=float, default=0.2, help="Monte Carlo half-width (0.2)")
    parser.add_argument(
        "--uncertain",
        action="append",
        metavar="FIELD",
        help=f"field to perturb (repeatable; default {' '.join(DEFAULT_UNCERTAIN)})",
    )
    parser.add_argument("--dask", metavar="ADDRESS", help="run on this Dask scheduler")
    parser.add_argument("--workers", type=int, help="local processes (default: all cores)")
    parser.add_argument("--chunksize", type=int, help="cases per task")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument(
        "--out",
        required=True,
        metavar="DIR",
        help="write DIR/results.csv, DIR/results.parquet, DIR/summary.png",
    )


def _param_axis(text: str) -> tuple[str, list]:
    if "=" not in text:
        raise ParameterError(f"--param {text!r}: expected NAME=SPEC")
    name, spec = text.split("=", 1)
    name = _check_name(name.strip())
    try:
        return name, parse_range(spec, f"--param {name}")
    except ParameterError:
        if ":" in spec or not spec.strip():
            raise
        return name, [s.strip() for s in spec.split(",")]  # strings: methods, models


def cases_from_args(args: argparse.Namespace) -> list[dict[str, Any]]:
    """The cases ``auvblocks sweep`` options describe (checked; raises ParameterError)."""
    times: list[float] = []
    for spec in args.fault_time or ["25,50"]:
        times += parse_range(spec, "--fault-time")
    axes: dict[str, Any] = {
        "controller": args.controller or ["baseline", "proposed"],
        "fault": args.fault or ["aft", "surface"],
        "fault_time": sorted(set(times)),
        "duration": args.duration,
        "actuator_model": args.actuator_model,
    }
    for text in args.param:
        name, values = _param_axis(text)
        if name in axes and name not in ("duration", "actuator_model"):
            raise ParameterError(f"--param {name} duplicates a dedicated option")
        axes[name] = values
    if args.monte_carlo is None:
        return grid(axes)
    return monte_carlo(
        args.monte_carlo,
        args.seed,
        spread=args.spread,
        uncertain=args.uncertain or DEFAULT_UNCERTAIN,
        params=axes,
    )


def run(args: argparse.Namespace) -> int:
    """Body of ``auvblocks sweep``: check everything, connect, run, save, plot."""
    client = None
    try:
        cases = cases_from_args(args)
        if args.workers is not None and args.workers < 1:
            raise ParameterError(f"--workers must be >= 1, got {args.workers}")
        executor = None
        if args.dask:
            client, executor = dask_executor(args.dask)
        df = sweep(
            cases,
            executor,
            progress=not args.no_progress,
            chunksize=args.chunksize,
            max_workers=args.workers,
        )
    except AuvblocksError as exc:
        print(f"auvblocks sweep: error: {exc}", file=sys.stderr)
        return 2
    finally:
        if client is not None:
            client.close()
    paths = save(df, args.out)
    fig_path = Path(args.out) / "summary.png"
    summary_figure(df, fig_path)
    n_err = int((df["status"] != "ok").sum())
    print(
        f"{len(df)} cases ({n_err} failed) in {df['wall_time_s'].sum():.1f} s of worker time; "
        f"wrote {paths['csv']}, {paths['parquet']}, {fig_path}"
    )
    return 0
