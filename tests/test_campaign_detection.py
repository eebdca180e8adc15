"""A campaign's detection on disk (auvblocks.campaign.detection) and ``auvblocks detection``.

The campaign folders here are written without simulating: a manifest of real cases and
journal rows whose detection columns are chosen, so every figure has a known answer (the
real runs are in test_campaign_cli.py).
"""

from __future__ import annotations

import json
import math

import pytest

pd = pytest.importorskip("pandas")

from auvblocks.campaign import grid  # noqa: E402
from auvblocks.campaign.cases import case_key  # noqa: E402
from auvblocks.campaign.detection import detection_axes, roc_figure, write_detection  # noqa: E402
from auvblocks.campaign.output import (  # noqa: E402
    METRIC_COLUMNS,
    RUN_COLUMNS,
    Journal,
    read_results,
    write_manifest,
)
from auvblocks.cli.command import main  # noqa: E402
from auvblocks.exceptions import ParameterError  # noqa: E402
from auvblocks.sim.fdi_metrics import campaign_detection, campaign_roc  # noqa: E402

NAN = math.nan


def _detection(case: dict) -> dict:
    """Chosen detection columns: at h=4 a false alarm in the seed-1 fault-free run and both
    faulty runs detected after 0.6 s; at h=16 no false alarm, detection after 2.4 s (seed 0)
    and missed (seed 1)."""
    h, seed, faulty = case["detector.cusum_threshold"], case["seed"], case["fault"] != "none"
    if not faulty:
        return {"false_alarms": float(h == 4 and seed == 1)}
    if h == 16 and seed == 1:
        return {"false_alarms": 0.0}
    delay = 0.6 if h == 4 else 2.4
    return {
        "false_alarms": 0.0,
        "detection_time": case["fault_time"] + delay,
        "reconfiguration_window_s": delay,
        "isolated_actuator": 1.0,  # aft
    }


@pytest.fixture
def campaign(tmp_path):
    cases = grid(
        {
            "controller": ["baseline", "proposed"],
            "fault": ["none", "aft"],
            "fault_time": [5.0],
            "duration": 10.0,
            "detector.kind": "model-based",
            "detector.cusum_threshold": [4, 16],
            "seed": [0, 1],
        }
    )
    keys = [case_key(c) for c in cases]
    write_manifest(tmp_path, cases, keys)
    with Journal(tmp_path) as journal:
        for case, key in zip(cases, keys, strict=True):
            row = {c: NAN for c in METRIC_COLUMNS} | {c: NAN for c in RUN_COLUMNS}
            row |= {"case_key": key, **case, **_detection(case), "status": "ok", "error": ""}
            row |= {"nfev": 1, "worker_pid": 1}
            journal.append(row)
    return tmp_path


def test_detection_axes_leave_out_what_draws_the_runs():
    df = pd.DataFrame(
        {
            "case_key": ["a", "b", "c", "d"],
            "controller": ["baseline", "proposed"] * 2,
            "fault": ["none", "aft"] * 2,
            "fault_time": [0.0, 5.0, 0.0, 6.0],
            "seed": [0, 1, 2, 3],
            "sample": [0, 1, 2, 3],
            "vehicle.M.scale": [1.0, 1.1, 0.9, 1.0],
            "duration": [10.0] * 4,
            "detector.cusum_threshold": [4, 4, 16, 16],
            "status": ["ok", "ok", "ok", "error"],
            "depth_rms_m": [1.0, 2.0, 3.0, 4.0],
        }
    )
    assert detection_axes(df) == ["controller", "detector.cusum_threshold"]
    assert detection_axes(df[df["controller"] == "baseline"]) == ["detector.cusum_threshold"]
    with pytest.raises(ParameterError, match="status column"):
        detection_axes(df.drop(columns="status"))


def test_write_detection_writes_what_the_library_computes(campaign, tmp_path):
    df = read_results(campaign)
    out = tmp_path / "out"
    summary, roc, note = write_detection(df, out)
    assert summary.by == ("controller", "detector.cusum_threshold")
    assert roc is not None and roc.by == ("controller",)
    assert note == f"wrote {out / 'detection.json'}, {out / 'roc.json'}, {out / 'roc.png'}"
    doc = json.loads((out / "detection.json").read_text())
    assert doc == json.loads(json.dumps(campaign_detection(df, by=list(summary.by)).as_dict()))
    first = doc["groups"][0]  # baseline, h=4
    assert first["group"] == {"controller": "baseline", "detector.cusum_threshold": 4}
    assert (first["runs"], first["detected"], first["false_alarms"]) == (4, 2, 1)
    assert first["delay_p95_s"] == pytest.approx(0.6)
    assert first["monitored_h"] == pytest.approx((2 * 10.0 + 2 * 5.0) / 3600.0)
    strict = doc["groups"][1]  # baseline, h=16: one missed of two -> infinite p95
    assert strict["missed"] == 1 and strict["delay_p95_s"] == math.inf
    assert strict["detected_delay_p95_s"] == pytest.approx(2.4)
    assert strict["confusion"] == {"true": ["aft"], "isolated": ["aft", "none"], "counts": [[1, 1]]}
    curves = json.loads((out / "roc.json").read_text())["curves"]
    assert [c["group"] for c in curves] == [{"controller": "baseline"}, {"controller": "proposed"}]
    # h=16: no false alarm, nothing within 2 s; h=4: one of two false alarms, both detected
    pts = [
        (p["threshold"], p["false_alarm_rate"], p["detection_rate"]) for p in curves[0]["points"]
    ]
    assert pts == [(16.0, 0.0, 0.0), (4.0, 0.5, 1.0)]
    assert curves[0]["auc"] == pytest.approx(0.5 * 1.0 / 2 + 0.5 * 1.0)  # (0,0)-(.5,1)-(1,1)
    assert (out / "roc.png").stat().st_size > 0
    # one group, no threshold axis: a summary and the reason for no ROC
    only = df[df["detector.cusum_threshold"] == 4]
    summary, roc, note = write_detection(only, out, by=[], window=0.5)
    assert roc is None and "no ROC: detector.cusum_threshold is not an axis" in note
    assert summary.table["detected"].iloc[0] == 0  # 0.6 s > 0.5 s
    # every fault-free run dropped: the ROC is refused, the summary written
    summary, roc, note = write_detection(df[df["fault"] == "aft"], out)
    assert roc is None and "has no fault-free runs" in note
    with pytest.raises(ParameterError, match="no run with status 'ok'"):
        write_detection(df.assign(status="error"), out)


def test_roc_figure_draws_one_curve_per_group(campaign):
    roc = campaign_roc(read_results(campaign), by="controller")
    fig = roc_figure(roc)
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert labels == ["controller=baseline: AUC 0.750", "controller=proposed: AUC 0.750"]
    with pytest.raises(ParameterError, match="CampaignRoc"):
        roc_figure(roc.points)


def test_detection_command_prints_and_writes(campaign, tmp_path, capsys):
    out = tmp_path / "elsewhere"
    assert main(["detection", str(campaign), "--by", "detector.cusum_threshold",
                 "--roc-window", "3", "--out", str(out)]) == 0  # fmt: skip
    text = capsys.readouterr().out
    lines = text.splitlines()
    assert lines[0].split()[:3] == ["group", "runs", "failed"]
    assert lines[1].split()[:5] == ["detector.cusum_threshold=4", "8", "0", "4/4", "0"]
    assert lines[2].split()[:5] == ["detector.cusum_threshold=16", "8", "0", "2/4", "2"]
    # within 3 s: h=16 detects 2 of 4 with no false alarm, h=4 all with 2 of 4 false alarms
    assert "ROC over detector.cusum_threshold (all runs): AUC 0.875" in text
    assert not (campaign / "detection.json").exists()
    doc = json.loads((out / "detection.json").read_text())
    assert doc["by"] == ["detector.cusum_threshold"] and doc["window_s"] is None
    roc = json.loads((out / "roc.json").read_text())
    assert roc["window_s"] == 3.0 and roc["curves"][0]["auc"] == 0.5 * 0.75 + 0.5


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["--window", "0"], "--window must be a number of seconds > 0"),
        (["--roc-window", "-1"], "--roc-window must be"),
        (["--threshold", "detector.bogus"], "--threshold 'detector.bogus'"),
        (["--by", "bogus"], "by names column(s) df does not have: bogus"),
    ],
)
def test_detection_command_refuses_bad_options_with_one_line(campaign, capsys, argv, match):
    assert main(["detection", str(campaign), *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("auvblocks detection: error: ")
    assert match in err
    assert not (campaign / "detection.json").exists()


def test_detection_command_needs_a_campaign_folder(tmp_path, capsys):
    assert main(["detection"]) == 2
    assert "detection needs DIR" in capsys.readouterr().err
    assert main(["detection", str(tmp_path)]) == 2
    assert "is not a campaign manifest" in capsys.readouterr().err
    cases = grid(controller="baseline", fault="aft", fault_time=[6.0], duration=20.0)
    write_manifest(tmp_path, cases, [case_key(c) for c in cases])
    assert main(["detection", str(tmp_path)]) == 2
    assert "no finished run yet" in capsys.readouterr().err
