"""Smoke runs of every study in analysis/ with --quick, as CI runs them.

They check that each script still runs end to end on the public API and
writes what it says; the studies' numbers are in their .md write-ups.
"""

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parent.parent


def _run(args, tmp_path):
    proc = subprocess.run(
        [sys.executable, *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
        env={**os.environ, "MPLBACKEND": "Agg"},
    )
    assert proc.returncode == 0, f"{args[0]} failed:\n{proc.stdout[-2000:]}\n{proc.stderr[-3000:]}"
    return proc.stdout


@pytest.mark.slow
def test_proposed_pitch_quick(tmp_path):
    # the budget covers a cold start: the child process may compile the kernels first
    out = _run(
        ["analysis/proposed_pitch.py", "--quick", "--budget", "900", "--out", str(tmp_path)],
        tmp_path,
    )
    table = json.loads((tmp_path / "sensitivity.json").read_text())
    default = next(k for k in table if k.startswith("default ("))
    assert "aft" in table[default]
    assert (tmp_path / "barrier_leak_aft.png").stat().st_size > 10_000
    assert "paper:" in out


@pytest.mark.slow
def test_bench_quick(tmp_path):
    _run(["analysis/bench/run.py", "--quick", "--json", str(tmp_path / "bench.json")], tmp_path)
    data = json.loads((tmp_path / "bench.json").read_text())
    names = {
        "baseline_none",
        "baseline_aft",
        "baseline_surface",
        "proposed_aft",
        "proposed_surface",
        "baseline_aft_sea",
        "proposed_aft_sea",
    }
    assert set(data["scenarios"]) == names
    for name in ("baseline_aft_sea", "proposed_aft_sea"):
        assert data["scenarios"][name]["sea_over_calm"] > 0
    for row in data["scenarios"].values():
        assert {
            "diagram_s",
            "default_s",
            "scipy_s",
            "floor_s",
            "diagram_evals",
            "default_evals",
            "floor_evals",
            "nfev",
            "rhs_eval_s",
        } <= set(row)
    quiet = {"baseline_aft_50hz", "proposed_aft_50hz"}
    assert set(data["digital"]) == quiet | {f"{n}_noise" for n in quiet}
    for name, row in data["digital"].items():
        # the typical suite's IMU ticks at 200 Hz, the controller at 50 Hz
        per_second = 50 if name in quiet else 200
        assert row["digital_counters"]["nstops"] == int(row["duration"] * per_second)
        assert row["over_continuous"] > 0
        assert (row["sensors"] is None) == (name in quiet)
        assert ("over_quiet" in row) == (name not in quiet)


@pytest.mark.slow
def test_solver_study_quick(tmp_path):
    _run(["analysis/solver_study.py", "--quick"], tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("script", ["analysis/fault_time_sweep.py", "analysis/monte_carlo.py"])
def test_campaign_study_quick(script, tmp_path):
    _run([script, "--quick", "--out", str(tmp_path)], tmp_path)
    assert any(tmp_path.iterdir())


@pytest.mark.slow
def test_campaign_throughput_quick(tmp_path):
    out = tmp_path / "throughput.json"
    _run(
        [
            "analysis/campaign_throughput.py",
            "--quick",
            "--controller",
            "baseline",
            "--json",
            str(out),
        ],
        tmp_path,
    )
    got = json.loads(out.read_text())["baseline"]
    for where in ("local_1proc", "local_2proc", "dask_1worker", "dask_2worker"):
        assert got[where]["cases"] == 6 and got[where]["failed"] == 0, where


@pytest.mark.slow
def test_digital_convergence_quick(tmp_path):
    out = tmp_path / "convergence.json"
    _run(["analysis/digital_convergence.py", "--quick", "--json", str(out)], tmp_path)
    rows = json.loads(out.read_text())
    assert {r["rate_hz"] for r in rows} == {None, 100.0, 10.0}
    base = [r for r in rows if r["scenario"] == "baseline_aft" and r["rate_hz"]]
    assert base[0]["max_dz_m"] < base[1]["max_dz_m"]  # 100 Hz closer than 10 Hz


@pytest.mark.slow
def test_digital_controller_quick(tmp_path):
    """The digital-controller study: the linear prediction always; the simulations once
    the loop has a digital controller and sensors (else the write-up says they were not
    run, and why)."""
    from auvblocks import Scenario

    out = _run(["analysis/digital_controller.py", "--quick", "--out", str(tmp_path)], tmp_path)
    pred = json.loads((tmp_path / "linear.json").read_text())
    assert set(pred["faults"]) == {"0", "1"}
    for data in pred["faults"].values():
        assert set(data["margins"]) == {"continuous", "20"}
        pm = [data["margins"][r]["u_y"]["phase_margin_deg"] for r in ("continuous", "20")]
        assert pm[1] < pm[0]  # sampling costs phase
        assert 0.2 < data["lowest_stable_rate_hz"] < 20.0
    md = (tmp_path / "digital_controller.md").read_text()
    assert "## Linear prediction" in md and "stable at every rate above" in md
    assert (tmp_path / "digital_controller_linear.png").stat().st_size > 10_000
    fields = {f.name for f in dataclasses.fields(Scenario)}
    if {"controller_rate", "actuator_feedback"} <= fields:
        summary = json.loads((tmp_path / "summary.json").read_text())["summary"]
        assert {k.split("|")[1] for k in summary} == {"baseline", "proposed"}
        assert {k.split("|")[2] for k in summary} == {"None", "20.0"}
        assert all(e["runs"] for e in summary.values())
        # every run succeeds but the saturation-aware law fed the filtered measured
        # feedback of the typical suite: that loop diverges (a result the study keeps)
        assert all(not e["failed"] for k, e in summary.items() if not k.endswith("|measured"))
        assert "## Where each controller loses" in md and "### Linear prediction against" in md
        noisy = {k.split("|")[3] for k in summary}
        if "sensors" in fields:
            assert noisy == {"False", "True"}
        else:
            assert noisy == {"False"} and "Runs with sensor noise: not run" in md
    else:
        assert "simulations not run" in out and "Not run: this auvblocks' Scenario has no" in md


@pytest.mark.slow
def test_sea_state_study_quick(tmp_path):
    out = _run(
        ["analysis/sea_state.py", "--quick", "--no-progress", "--out", str(tmp_path)], tmp_path
    )
    summary = json.loads((tmp_path / "sea_state.json").read_text())
    assert set(summary) >= {"none", "aft", "surface", "aft_half", "cost", "masking_pitch_rms"}
    cell = summary["aft"]["10 m"]["SS3"]["pitch_rms_deg"]
    assert cell["baseline"]["n"] == cell["proposed"]["n"] == 2 and cell["pairs"] == 2
    assert summary["failed"]["count"] == 0 and "runs, 0 failed" in out
    assert (tmp_path / "sea_state.png").stat().st_size > 10_000


@pytest.mark.slow
def test_fdi_study_quick(tmp_path):
    out = _run(["analysis/fdi.py", "--quick", "--workers", "2", "--out", str(tmp_path)], tmp_path)
    res = json.loads((tmp_path / "fdi.json").read_text())
    assert {"goal", "seas|0", "seas|2", "controllers", "controllers_paired", "cost"} <= set(res)
    assert all(c["errors"] == 0 for c in res["cost"].values())
    # the loop's silent detector never declared, so every replay saw the same loop
    assert res["goal_silent_declared"] == res["seas_silent_declared"] == 0
    aft = res["goal"]["settings"]["default"]["aft_50"]
    assert aft["runs"] == aft["faulty_runs"] == 2
    assert aft["detected"] + aft["declared_before_onset"] <= 2
    for axis in ("h", "gate", "velocity_noise"):
        roc = res["goal"]["roc"][f"aft_50|{axis}"]
        assert len(roc["false_alarm"]) == len(roc["detection"]) == len(roc["values"])
        assert 0.0 <= roc["auc"] <= 1.0
    g = res["goal"]["goals"]["default"]["aft_50"]
    assert set(g) >= {"delay_met", "isolation_met", "false_alarms_met"}
    # every controller x detector cell of the paper's faults ran
    assert set(res["controllers"]["paper_aft"]) == {"baseline", "proposed"}
    assert set(res["controllers"]["paper_aft"]["proposed"]) == {"ideal", "default", "tuned"}
    assert "| aft_50 |" in (tmp_path / "fdi_tables.md").read_text() and "goal:" in out
    assert (tmp_path / "fdi.png").stat().st_size > 10_000
