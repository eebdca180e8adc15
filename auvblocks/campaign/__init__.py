"""The campaign layer: cases, execution on any Executor, results on disk.

- :mod:`.cases`: parameter names, stable case keys, :func:`grid`, :func:`monte_carlo`,
  :func:`parse_range`;
- :mod:`.execution`: :func:`sweep` and :func:`run_case` on local processes, Dask or any
  ``concurrent.futures.Executor``, with per-case time budgets and error rows;
- :mod:`.output`: the journal appended as cases finish, resume, the final CSV/Parquet
  tables and the summary figure;
- :mod:`.cli`: ``auvblocks sweep``;
- :mod:`.detection`: a campaign's detection summary and ROC on disk (``detection.json``,
  ``roc.json``, ``roc.png``), and ``auvblocks detection DIR``.
"""

from .cases import (
    CAMPAIGN_DT,
    DEFAULT_UNCERTAIN,
    MAX_CASES,
    SCENARIO_PARAMS,
    build_scenario,
    case_key,
    grid,
    monte_carlo,
    parameter_names,
    parse_range,
    run_seed,
)
from .detection import detection_axes, roc_figure, write_detection
from .execution import dask_executor, run_case, sweep
from .output import (
    METRIC_COLUMNS,
    RUN_COLUMNS,
    STATUSES,
    CampaignError,
    read_manifest,
    read_results,
    save,
    summary_figure,
)

__all__ = [
    "CAMPAIGN_DT",
    "DEFAULT_UNCERTAIN",
    "MAX_CASES",
    "METRIC_COLUMNS",
    "RUN_COLUMNS",
    "SCENARIO_PARAMS",
    "STATUSES",
    "CampaignError",
    "build_scenario",
    "case_key",
    "dask_executor",
    "detection_axes",
    "grid",
    "monte_carlo",
    "parameter_names",
    "parse_range",
    "read_manifest",
    "read_results",
    "roc_figure",
    "run_case",
    "run_seed",
    "save",
    "summary_figure",
    "sweep",
    "write_detection",
]
