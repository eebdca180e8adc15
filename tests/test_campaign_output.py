"""Campaign output: the row-by-row journal, torn lines, locks, folders, tables, figure."""

from __future__ import annotations

import json
import sys

import pytest

pd = pytest.importorskip("pandas")

from auvblocks.campaign import cases as cs  # noqa: E402
from auvblocks.campaign import output as out  # noqa: E402


def _row(case, status="ok", value=1.0):
    key = cs.case_key(case)
    metrics = {m: value for m in out.METRIC_COLUMNS}
    run = dict(status=status, error="", nfev=10, wall_time_s=0.1, cpu_time_s=0.1)
    return {"case_key": key, **case, **metrics, **run, "worker_pid": 1, "worker_rss_mb": 2.0}


CASES = [{"controller": "baseline", "fault": "aft", "fault_time": t} for t in (5.0, 6.0, 7.0)]
KEYS = [cs.case_key(c) for c in CASES]


def test_rows_are_complete_lines_and_a_torn_last_line_is_cut_off_on_resume(tmp_path):
    with out.Journal(tmp_path) as j:
        j.append(_row(CASES[0]))
        j.append(_row(CASES[1], value=float("nan")))
    path = tmp_path / out.JOURNAL
    lines = path.read_bytes().splitlines(keepends=True)
    assert len(lines) == 2 and all(line.endswith(b"\n") for line in lines)
    assert json.loads(lines[1])["depth_rms_m"] != json.loads(lines[1])["depth_rms_m"]  # NaN
    with path.open("ab") as f:  # a row torn by a kill in the middle of a write
        f.write(lines[0][:40])
    with out.Journal(tmp_path, resume=True) as j:
        assert set(j.rows) == set(KEYS[:2])
        assert path.read_bytes() == b"".join(lines)  # the torn tail is gone
        j.append(_row(CASES[2]))
    assert len(path.read_bytes().splitlines()) == 3


def test_a_folder_with_rows_is_refused_without_resume(tmp_path):
    with out.Journal(tmp_path) as j:
        j.append(_row(CASES[0]))
    with pytest.raises(out.CampaignError, match="already holds a campaign .1 rows"):
        out.Journal(tmp_path)


def test_two_campaigns_cannot_write_to_one_folder(tmp_path):
    with out.Journal(tmp_path):
        with pytest.raises(out.CampaignError, match="another campaign is writing"):
            out.Journal(tmp_path, resume=True)


@pytest.mark.parametrize("where", ["/proc/x", "file"])
def test_a_folder_that_cannot_be_written_is_a_campaign_error(tmp_path, where):
    path = tmp_path / "f" if where == "file" else where
    if where == "file":
        path.write_text("")
    with pytest.raises(out.CampaignError, match="cannot write to --out"):
        out.prepare_out(path, "--out")


def test_tables_are_in_case_order_and_partial_tables_can_be_read(tmp_path):
    out.write_manifest(tmp_path, CASES, KEYS)
    assert out.read_manifest(tmp_path) == CASES
    with out.Journal(tmp_path) as j:
        j.append(_row(CASES[2], status="timeout"))
        j.append(_row(CASES[0]))
    df = out.read_results(tmp_path)
    assert list(df.index) == [0, 2] and list(df["status"]) == ["ok", "timeout"]
    assert list(df.columns[:5]) == ["case_key", "controller", "fault", "fault_time"] + [
        out.METRIC_COLUMNS[0]
    ]
    paths = out.save(df, tmp_path)
    back = pd.read_parquet(paths["parquet"])
    pd.testing.assert_frame_equal(back, df)
    assert len(pd.read_csv(paths["csv"])) == 2


def test_summary_figure_leaves_pyplot_and_the_backend_alone(tmp_path):
    import matplotlib

    backend = matplotlib.get_backend()
    rows = {k: _row(c, value=float(i)) for i, (c, k) in enumerate(zip(CASES, KEYS, strict=True))}
    df = out.results_frame(CASES, KEYS, rows)
    fig = out.summary_figure(df, tmp_path / "summary.png")
    assert (tmp_path / "summary.png").stat().st_size > 1000
    assert matplotlib.get_backend() == backend
    plt = sys.modules.get("matplotlib.pyplot")
    assert plt is None or fig not in [plt.figure(n) for n in plt.get_fignums()]
