"""``auvblocks sweep``: bad options and folders refused before any work, SIGINT, --resume."""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

pd = pytest.importorskip("pandas")
pytest.importorskip("tqdm")

import auvblocks as ab  # noqa: E402
from auvblocks.campaign import grid, sweep  # noqa: E402
from auvblocks.campaign.output import METRIC_COLUMNS, Journal  # noqa: E402
from auvblocks.cli.command import main  # noqa: E402

#: A small campaign whose cases take a few tenths of a second each (small steps).
OPTIONS = [
    "--controller", "baseline", "--fault", "aft", "--fault", "surface",
    "--fault-time", "6:9:1", "--duration", "20", "--param", "solver.max_step=0.004",
]  # fmt: skip


def test_cli_refuses_bad_input_with_a_message_and_leaves_no_folder(tmp_path, capsys):
    new = tmp_path / "new"
    rc = main(["sweep", "--fault-time", "10:150", "--out", str(new)])
    assert rc == 2
    assert "--fault-time '10:150'" in capsys.readouterr().err
    rc = main(["sweep", "--monte-carlo", "-3", "--out", str(new)])
    assert rc == 2
    assert "got -3" in capsys.readouterr().err
    rc = main(["sweep", "--param", "vehicle.FF=1", "--out", str(new)])
    assert rc == 2
    assert "vehicle.FF" in capsys.readouterr().err
    rc = main(["sweep", "--monte-carlo", "30000", "--out", str(new)])  # x 8 grid cases
    assert rc == 2
    assert "more than max_cases=100000" in capsys.readouterr().err
    assert not new.exists()


@pytest.mark.parametrize("where", ["/proc/x", "a file", "a campaign"])
def test_an_unusable_out_folder_exits_2_with_one_line_before_any_work(tmp_path, capsys, where):
    if where == "/proc/x":
        out = "/proc/x"
    else:
        out = tmp_path / "f"
        if where == "a file":
            out.write_text("")
        else:
            with Journal(out) as journal:
                journal.append({"case_key": "0" * 16, "status": "ok"})
    start = time.perf_counter()
    rc = main(["sweep", *OPTIONS, "--out", str(out)])
    assert rc == 2 and time.perf_counter() - start < 2.0  # nothing was simulated
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("auvblocks sweep: error: ")
    expected = "already holds a campaign" if where == "a campaign" else "cannot write to --out"
    assert expected in err


def test_resume_takes_its_cases_from_the_folder(tmp_path, capsys):
    rc = main(["sweep", "--resume", str(tmp_path)])
    assert rc == 2 and "is not a campaign manifest" in capsys.readouterr().err
    rc = main(["sweep", "--resume", str(tmp_path), "--fault", "aft", "--duration", "20"])
    err = capsys.readouterr().err
    assert rc == 2 and "drop --fault, --duration" in err


def test_sigint_leaves_the_finished_rows_and_resume_completes_the_campaign(tmp_path, capsys):
    out = tmp_path / "campaign"
    script = Path(sys.executable).with_name("auvblocks")  # the console script, a file
    cmd = [str(script), "sweep", *OPTIONS, "--workers", "2"]
    with (tmp_path / "stderr").open("wb") as err:
        proc = subprocess.Popen([*cmd, "--no-progress", "--out", str(out)], stderr=err)
        try:
            deadline = time.monotonic() + 60.0
            journal = out / "results.jsonl"
            while proc.poll() is None and time.monotonic() < deadline:
                if journal.exists() and journal.read_bytes().count(b"\n") >= 2:
                    break
                time.sleep(0.02)
            proc.send_signal(signal.SIGINT)
        finally:
            rc = proc.wait(timeout=30)
    message = (tmp_path / "stderr").read_text()
    assert rc == 130, message
    assert f"auvblocks sweep --resume {out}" in message
    rows = journal.read_bytes().splitlines(keepends=True)
    assert 2 <= len(rows) < 8 and all(r.endswith(b"\n") for r in rows)
    assert not (out / "results.csv").exists()

    assert main(["sweep", "--resume", str(out), "--workers", "2", "--no-progress"]) == 0
    assert "8 cases (0 failed, 0 timed out)" in capsys.readouterr().out
    assert (out / "summary.png").exists() and (out / "results.parquet").exists()
    done = pd.read_parquet(out / "results.parquet")
    cases = grid(
        {"solver.max_step": 0.004},
        controller="baseline",
        fault=["aft", "surface"],
        fault_time=[6.0, 7.0, 8.0, 9.0],
        duration=20.0,
        actuator_model="filter_then_saturate",
    )
    with ThreadPoolExecutor(1) as pool:
        reference = sweep(cases, pool, progress=False)
    assert sorted(done["case_key"]) == sorted(reference["case_key"])
    done = done.set_index("case_key").loc[reference["case_key"]]
    assert list(done["status"]) == ["ok"] * 8
    np.testing.assert_allclose(
        done[list(METRIC_COLUMNS)].to_numpy(),
        reference[list(METRIC_COLUMNS)].to_numpy(),
        rtol=1e-12,
    )


# ------------------------------------------------------ issue 19: usage and leaks


@pytest.mark.parametrize(
    "argv, match",
    [
        (["--fault-time", "0:1e300:1e-300"], "--fault-time '0:1e300:1e-300': inf values"),
        (["--fault-time", "١٢"], "is not a number"),
        (["--fault-time", "1_000"], "is not a number"),
        (["--dask", ""], "--dask is empty"),  # ran locally, silently
        (["--workers", "1000"], "processes per core"),  # uncapped
        (["--workers", "0"], "--workers must be an integer >= 1, got 0"),
        (["--workers", "2", "--dask", "tcp://127.0.0.1:1"], "with --dask the cluster decides"),
        (["--case-timeout", "0"], "--case-timeout must be a finite number"),
        (["--chunksize", "-1"], "--chunksize must be an integer >= 1"),
    ],
)
def test_bad_execution_options_exit_2_with_one_line_and_no_folder(tmp_path, capsys, argv, match):
    new = tmp_path / "new"
    rc = main(["sweep", *argv, "--out", str(new)])
    captured = capsys.readouterr()
    assert rc == 2 and not new.exists()
    assert captured.err.count("\n") == 1 and re.search(match, captured.err), captured.err
    assert "auvblocks sweep" not in captured.out and "case/s" not in captured.err  # no bar


def test_an_empty_out_is_refused_not_the_current_folder(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["sweep", *OPTIONS, "--out", ""]) == 2
    assert "--out is empty" in capsys.readouterr().err and not list(tmp_path.iterdir())


@pytest.mark.parametrize("option", ["--workers", "--monte-carlo", "--duration", "--seed"])
def test_numbers_of_options_are_ascii(capsys, option):
    with pytest.raises(SystemExit) as exc:
        main(["sweep", option, "١٢", "--out", "x"])
    assert exc.value.code == 2
    assert f"argument {option}: '١٢' is not" in capsys.readouterr().err


def test_unknown_options_name_the_sub_command_before_a_missing_out(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["sweep", "--bogus"])  # complained about --out instead
    err = capsys.readouterr().err
    assert exc.value.code == 2 and "auvblocks sweep: error: unrecognized arguments: --bogus" in err
    assert main(["sweep", "--fault", "aft"]) == 2
    assert "sweep needs --out DIR (a new campaign) or --resume DIR" in capsys.readouterr().err


def test_integer_params_stay_integers():
    from auvblocks.campaign.cli import cases_from_args
    from auvblocks.cli.command import build_parser

    args = build_parser().parse_args(
        ["sweep", "--fault", "aft", "--fault-time", "5", "--duration", "10",
         "--param", "solver.max_evaluations=100000,200000", "--out", "x"]
    )  # fmt: skip
    cases = cases_from_args(args)  # max_evaluations arrived as a float and was refused
    assert {type(c["solver.max_evaluations"]) for c in cases} == {int}
    assert sorted({c["solver.max_evaluations"] for c in cases}) == [100000, 200000]


def test_reference_is_a_sweep_axis():
    from auvblocks.campaign.cli import cases_from_args
    from auvblocks.cli.command import build_parser

    args = build_parser().parse_args(
        ["sweep", "--fault", "none", "--reference", "hold:10", "--reference", "ramp:20",
         "--controller", "baseline", "--out", "x"]
    )  # fmt: skip
    assert [c["reference"] for c in cases_from_args(args)] == ["hold:10", "ramp:20"]


def test_a_forged_row_is_refused_on_resume(tmp_path, capsys):
    """A forged {"case_key": K, "status": "ok"} line counted an unfinished case as done."""
    from auvblocks.campaign.cases import case_key
    from auvblocks.campaign.output import write_manifest

    cases = grid(controller="baseline", fault="aft", fault_time=[6.0], duration=20.0)
    write_manifest(tmp_path, cases, [case_key(c) for c in cases])
    line = {"case_key": case_key(cases[0]), "status": "ok"}
    (tmp_path / "results.jsonl").write_text(json.dumps(line) + "\n")
    assert main(["sweep", "--resume", str(tmp_path), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "line 1: the row lacks" in err and not (tmp_path / "results.csv").exists()


def test_a_resumed_campaign_with_a_tiny_case_timeout_ends_cleanly(tmp_path, capsys):
    """--case-timeout 0.001 crashed a resumed campaign with a traceback in 2 of 5 runs."""
    from auvblocks.campaign.cases import case_key
    from auvblocks.campaign.output import write_manifest

    cases = grid(
        controller="baseline", fault=["aft", "surface"], fault_time=[6.0, 7.0], duration=20.0
    )
    write_manifest(tmp_path, cases, [case_key(c) for c in cases])
    for _ in range(3):
        for f in ("results.jsonl", "results.csv", "results.parquet"):
            (tmp_path / f).unlink(missing_ok=True)
        argv = ["sweep", "--resume", str(tmp_path), "--case-timeout", "0.001", "--workers", "2"]
        assert main([*argv, "--no-progress"]) == 0
        assert "4 cases (0 failed, 4 timed out)" in capsys.readouterr().out


def test_sensors_and_noise_seeds_are_sweep_axes():
    from auvblocks.campaign.cli import cases_from_args
    from auvblocks.cli.command import build_parser

    args = build_parser().parse_args(
        [
            "sweep",
            "--fault",
            "aft",
            "--fault-time",
            "50",
            "--controller",
            "baseline",
            "--sensors",
            "none",
            "--sensors",
            "typical",
            "--param",
            "seed=0:2:1",
            "--out",
            "x",
        ]
    )
    cases = cases_from_args(args)
    assert sorted((c["sensors"], c["seed"]) for c in cases) == [
        (s, k) for s in ("none", "typical") for k in (0, 1, 2)
    ]
    assert all(isinstance(c["seed"], int) for c in cases)


def test_the_detector_is_a_sweep_axis():
    from auvblocks.campaign.cli import cases_from_args
    from auvblocks.campaign.execution import run_case
    from auvblocks.cli.command import build_parser
    from auvblocks.exceptions import ParameterError

    args = build_parser().parse_args(
        ["sweep", "--fault", "loss:aft:0.5@10", "--controller", "proposed", "--duration", "15",
         "--detector", "ideal", "--detector", "model-based",
         "--param", "detector.cusum_threshold=8", "--out", "x"]
    )  # fmt: skip
    with pytest.raises(ParameterError, match="detector.cusum_threshold is a parameter of"):
        cases_from_args(args)  # the ideal detector has no CUSUM
    args = build_parser().parse_args(
        ["sweep", "--fault", "loss:aft:0.5@10", "--controller", "proposed", "--duration", "15",
         "--detector", "ideal", "--detector", "model-based", "--out", "x"]
    )  # fmt: skip
    cases = cases_from_args(args)
    assert [c["detector.kind"] for c in cases] == ["ideal", "model-based"]
    rows = [run_case(c) for c in cases]
    assert [r["status"] for r in rows] == ["ok", "ok"]
    assert [r["isolated_actuator"] for r in rows] == [1.0, 1.0]
    assert [r["false_alarms"] for r in rows] == [0.0, 0.0]
    assert rows[0]["reconfiguration_window_s"] == 0.0
    assert 0.0 < rows[1]["reconfiguration_window_s"] < 2.0


def test_disturbance_and_run_seeds_are_sweep_options():
    from auvblocks.campaign.cli import cases_from_args
    from auvblocks.cli.command import build_parser

    parse = build_parser().parse_args
    args = parse(
        ["sweep", "--fault", "none", "--controller", "baseline", "--controller", "proposed",
         "--disturbance", "pulse:40:45:M=20", "--disturbance", "step:10:Z=5",
         "--monte-carlo", "3", "--run-seeds", "--uncertain", "vehicle.M", "--out", "x"]
    )  # fmt: skip
    cases = cases_from_args(args)
    assert len(cases) == 3 * 2 * 2
    assert {c["disturbance"] for c in cases} == {"pulse:40:45:M=20", "step:10:Z=5"}
    seeds = {c["sample"]: c["seed"] for c in cases}  # one seed per sample, all combinations
    assert all(c["seed"] == seeds[c["sample"]] for c in cases) and len(set(seeds.values())) == 3
    with pytest.raises(ab.ParameterError, match="add --monte-carlo N"):
        cases_from_args(parse(["sweep", "--run-seeds", "--out", "x"]))
    with pytest.raises(ab.ParameterError, match="unknown kind 'wave'"):
        cases_from_args(parse(["sweep", "--disturbance", "wave:1:M=2", "--out", "x"]))


def test_a_detector_sweep_writes_the_detection_summary_and_the_roc(tmp_path, capsys):
    """A tiny real campaign of the model-based detector over two CUSUM thresholds."""
    from auvblocks.campaign.detection import detection_axes
    from auvblocks.campaign.output import read_results
    from auvblocks.sim.fdi_metrics import campaign_detection

    out = tmp_path / "mbd"
    argv = ["sweep", "--controller", "proposed", "--fault", "none", "--fault", "loss:aft:0.5@8",
            "--duration", "12", "--detector", "model-based", "--sensors", "typical",
            "--param", "seed=0:1:1", "--param", "detector.cusum_threshold=4,16",
            "--workers", "1", "--no-progress", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    files = [out / f for f in ("detection.json", "roc.json", "roc.png")]
    assert f"detection: wrote {', '.join(map(str, files))}" in capsys.readouterr().out
    df = read_results(out)
    faulty = df[df["faults"].notna()]
    assert (df["status"] == "ok").all() and len(faulty) == 4
    # the metrics' onset (the run's own fault time) is the one read from the case
    np.testing.assert_allclose(
        faulty["detection_time"] - faulty["reconfiguration_window_s"], 8.0, atol=1e-9
    )
    doc = json.loads(files[0].read_text())
    assert doc["by"] == detection_axes(df) == ["detector.cusum_threshold"]
    assert doc == json.loads(json.dumps(campaign_detection(df, by=doc["by"]).as_dict()))
    for g in doc["groups"]:  # a 50 % aft loss (after the ramp's corner at 5 s): all isolated
        assert (g["faulty_runs"], g["detected"], g["correctly_isolated"]) == (2, 2, 2)
        assert 0.0 < g["delay_p95_s"] < 2.0 and g["fault_free_runs"] == 2
        assert g["monitored_h"] == pytest.approx((2 * 12.0 + 2 * 8.0) / 3600.0)
    roc = json.loads(files[1].read_text())
    (curve,) = roc["curves"]
    assert [p["threshold"] for p in curve["points"]] == [16.0, 4.0]
    assert all(p["detection_rate"] == 1.0 for p in curve["points"])
    assert files[2].stat().st_size > 0
