"""The auvblocks command: dispatch, reproduce's files, errors."""

import importlib
import json

import pytest

from auvblocks import cli


def test_help_lists_the_commands(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for name in ("reproduce", "margins", "sweep", "simulate"):
        assert name in out


def test_unknown_command_is_an_error(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["fly"])
    assert exc.value.code == 2
    assert "invalid choice" in capsys.readouterr().err


def test_reproduce_bad_reading_is_an_error(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["reproduce", "--reading", "filter_only"])
    assert exc.value.code == 2
    assert "filter_only" in capsys.readouterr().err


@pytest.mark.slow
def test_reproduce_writes_metrics_and_figures(tmp_path, capsys):
    """The main job, as the README runs it (one reading, to keep the test short)."""
    assert cli.main(["reproduce", "--out", str(tmp_path), "--reading", "filter_then_saturate"]) == 0
    out = capsys.readouterr().out
    assert "Table 3" in out and "Table 4" in out and "analysis/proposed_pitch.md" in out
    data = json.loads((tmp_path / "metrics.json").read_text())
    assert data["actuator_model"] == "filter_then_saturate"
    assert len(data["scenarios"]) == 5
    for n in range(6, 12):
        assert (tmp_path / f"fig{n}.png").stat().st_size > 10_000
    for run in data["runs"]["filter_then_saturate"].values():
        assert run["rhs_evaluations"] > 0 and run["wall_time_s"] > 0


def test_version_prints_the_package_version(capsys):
    import auvblocks

    with pytest.raises(SystemExit) as exc:
        cli.main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"auvblocks {auvblocks.__version__}"


@pytest.mark.parametrize(
    "argv",
    [
        ["--help"],
        ["reproduce", "--help"],
        ["margins", "--help"],
        ["simulate", "--help"],
        ["detection", "--help"],
    ],
)
def test_help_is_plain_text_with_examples(argv, capsys):
    with pytest.raises(SystemExit):
        cli.main(argv)
    out = capsys.readouterr().out
    for markup in ("``", ":func:", ":class:", ":mod:"):
        assert markup not in out
    if argv == ["--help"]:
        for name in importlib.import_module("auvblocks.cli.command").COMMANDS:
            assert f"auvblocks {name} " in out.split("examples:")[1]
    else:
        assert f"auvblocks {argv[0]} " in out.split("example:")[1]


# ------------------------------------------------------------- usage (issue 19)


@pytest.mark.parametrize("command", ["reproduce", "margins", "sweep", "simulate", "detection"])
def test_an_unknown_option_names_its_sub_command(command, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main([command, "--bogus"])
    err = capsys.readouterr().err
    assert exc.value.code == 2
    assert f"usage: auvblocks {command}" in err
    assert f"auvblocks {command}: error: unrecognized arguments: --bogus" in err


# ------------------------------------------------------------ auvblocks simulate


def _simulate(tmp_path, *argv):
    out = tmp_path / "run"
    assert cli.main(["simulate", *argv, "--out", str(out)]) == 0
    return out


def test_simulate_writes_the_series_the_scenario_the_metrics_and_a_scope(tmp_path, capsys):
    import numpy as np

    import auvblocks as ab
    from auvblocks.faults import Loss

    out = _simulate(
        tmp_path, "--controller", "baseline", "--fault", "loss:aft@50", "--duration", "100"
    )
    assert "pitch post-fault peak" in capsys.readouterr().out
    resp = ab.simulate(
        ab.Scenario(controller="baseline", faults=[Loss("aft", at=50.0)], duration=100.0)
    )
    metrics = json.loads((out / "metrics.json").read_text())
    expected = {k: v for k, v in ab.paper_metrics(resp).as_dict().items()}
    assert metrics["paper"] == expected  # the same run, to the last bit
    assert metrics["paper"]["pitch_settling_after_fault_s"] is None  # never settles: null
    assert metrics["run"]["nfev"] == resp.nfev
    rows = (out / "timeseries.csv").read_text().splitlines()
    assert rows[0].split(",") == ["time", *resp.output_labels]
    table = np.array([[float(v) for v in r.split(",")] for r in rows[1:]])
    np.testing.assert_array_equal(table[:, 0], resp.time)  # two rows at the fault time
    np.testing.assert_array_equal(table[:, 1:].T, resp.outputs)
    meta = json.loads((out / "scenario.json").read_text())
    assert meta["parameters"] == {
        "controller": "baseline", "faults": "loss:aft@50", "duration": 100.0, "dt": 0.05
    }  # fmt: skip
    assert (out / "scope.png").stat().st_size > 20_000
    pq = pytest.importorskip("pyarrow.parquet")
    parquet = pq.read_table(out / "timeseries.parquet")
    assert json.loads(parquet.schema.metadata[b"auvblocks.scenario"]) == meta
    np.testing.assert_array_equal(parquet.column("z").to_numpy(), table[:, 1 + 2])


def test_simulate_reads_a_toml_scenario_and_the_options_override_it(tmp_path, capsys):
    toml = tmp_path / "run.toml"
    toml.write_text(
        'controller = "proposed"\nduration = 12.0\nfaults = ["loss:aft:0.5@6"]\n'
        "dt = 0.1\n[vehicle]\nF_lim = 45.0\n[solver]\nmax_evaluations = 100000\n"
    )
    out = _simulate(tmp_path, "--scenario", str(toml), "--duration", "10")
    params = json.loads((out / "scenario.json").read_text())["parameters"]
    assert params == {
        "controller": "proposed", "duration": 10.0, "faults": ["loss:aft:0.5@6"], "dt": 0.1,
        "vehicle.F_lim": 45.0, "solver.max_evaluations": 100000,
    }  # fmt: skip
    again = tmp_path / "again"  # scenario.json is a scenario file too
    argv = ["simulate", "--scenario", str(out / "scenario.json"), "--out", str(again)]
    assert cli.main(argv) == 0
    first = json.loads((out / "metrics.json").read_text())["paper"]
    assert json.loads((again / "metrics.json").read_text())["paper"] == first


def test_simulate_constant_depth_flight(tmp_path, capsys):
    out = _simulate(tmp_path, "--reference", "hold:10", "--speed", "1", "--duration", "20")
    params = json.loads((out / "scenario.json").read_text())["parameters"]
    assert params["reference"] == "hold:10" and params["x0.z"] == 10.0  # starts there
    z = [float(r.split(",")[3]) for r in (out / "timeseries.csv").read_text().splitlines()[1:]]
    assert max(abs(v - 10.0) for v in z) < 1e-6
    out = _simulate(tmp_path, "--reference", "hold:10", "--initial", "z=9", "--duration", "60")
    paper = json.loads((out / "metrics.json").read_text())["paper"]
    # from 9 m to the held 10 m: no feed-forward (the ramp's), so the PID takes ~34 s
    assert 20 < paper["depth_settling_s"] < 60


@pytest.mark.parametrize(
    "argv, match",
    [
        ([], "simulate needs --out DIR"),
        (["--fault", "aft"], "--fault aft needs --fault-time"),
        (["--fault-time", "5"], "--fault-time is the onset of a --fault NAME"),
        (["--fault", "aft", "--fault", "surface", "--fault-time", "5"], "one actuator name"),
        (["--reference", "hold:-1"], "reference 'hold:-1'"),
        (["--initial", "depth=1"], "--initial depth: not a plant state"),
        (["--initial", "z=١٢"], "--initial z='١٢': not a number"),
        (["--param", "vehicle.F_lim=-1"], "Vehicle.F_lim must be > 0"),
        (["--param", "vehicle.FF=1"], "unknown parameter 'vehicle.FF'"),
        (["--scenario", "missing.toml"], "cannot be read"),
        (["--scenario", "{bad}"], "is not valid"),
        (["--duration", "10", "--out", ""], "--out is empty"),
    ],
)
def test_simulate_refuses_bad_input_in_one_line_and_leaves_no_folder(tmp_path, capsys, argv, match):
    bad = tmp_path / "bad.toml"
    bad.write_text("controller = \n")
    argv = [str(bad) if a == "{bad}" else a for a in argv]
    new = tmp_path / "new"
    full = ["simulate", *argv] + ([] if "--out" in argv or not argv else ["--out", str(new)])
    assert cli.main(full) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("auvblocks simulate: error: ")
    assert match in err and not new.exists()


def test_simulate_help_names_its_files_and_example(capsys):
    with pytest.raises(SystemExit):
        cli.main(["simulate", "--help"])
    out = capsys.readouterr().out
    assert "auvblocks simulate --controller baseline --fault loss:aft@50" in out
    for option in ("--scenario", "--reference", "--initial", "--param", "--out"):
        assert option in out


def test_simulate_takes_sensors_a_seed_and_sensor_faults():
    from auvblocks.cli.command import build_parser
    from auvblocks.cli.simulate import case_from_args
    from auvblocks.exceptions import ParameterError

    argv = ["simulate", "--sensors", "typical", "--seed", "7", "--fault", "bias:depth:0.5@60"]
    case = case_from_args(build_parser().parse_args([*argv, "--out", "x"]))
    assert case["sensors"] == "typical" and case["seed"] == 7
    assert case["faults"] == "bias:depth:0.5@60"
    with pytest.raises(ParameterError, match="sensor suite lacks"):
        case_from_args(build_parser().parse_args(["simulate", "--fault", "bias:depth:1@6"]))
    with pytest.raises(ParameterError, match="sensors must be"):
        case_from_args(build_parser().parse_args(["simulate", "--sensors", "best"]))


def test_simulate_with_the_model_based_detector_writes_its_detection(tmp_path, capsys):
    import auvblocks as ab
    from auvblocks.faults import Loss, ModelBasedDetector

    argv = ["--controller", "proposed", "--fault", "loss:aft:0.5@20", "--duration", "30"]
    out = _simulate(tmp_path, *argv, "--detector", "model-based", "--sensors", "typical")
    metrics = json.loads((out / "metrics.json").read_text())["detection"]
    resp = ab.simulate(
        ab.Scenario(
            controller="proposed",
            faults=[Loss("aft", at=20.0, effectiveness=0.5)],
            duration=30.0,
            dt=0.05,
            detector=ModelBasedDetector(),
            controller_rate=50.0,
            sensors="typical",
        )
    )
    assert metrics == {"detector": "model-based", **resp.detection.as_dict()}
    assert metrics["isolated_actuator"] == 1 and metrics["false_alarms"] == 0
    assert 20.0 < metrics["detection_time"] < 22.0
    meta = json.loads((out / "scenario.json").read_text())
    assert meta["parameters"]["detector.kind"] == "model-based"
    # the ideal detector: declared at the fault, no delay
    ideal = json.loads((_simulate(tmp_path / "i", *argv) / "metrics.json").read_text())
    assert ideal["detection"]["detector"] == "ideal"
    assert ideal["detection"]["reconfiguration_window_s"] == 0.0
    with pytest.raises(SystemExit):
        cli.main(["simulate", "--help"])
    assert "--detector" in capsys.readouterr().out


def test_simulate_takes_a_declared_disturbance_and_a_seed(tmp_path, capsys):
    import numpy as np

    import auvblocks as ab

    out = _simulate(
        tmp_path, "--speed", "1", "--reference", "hold:0", "--duration", "60",
        "--disturbance", "pulse:40:45:M=20", "--seed", "7",
    )  # fmt: skip
    meta = json.loads((out / "scenario.json").read_text())
    assert meta["parameters"]["disturbance"] == "pulse:40:45:M=20"
    assert meta["parameters"]["seed"] == 7
    rows = (out / "timeseries.csv").read_text().splitlines()
    head = rows[0].split(",")
    table = np.array([[float(v) for v in r.split(",")] for r in rows[1:]])
    assert np.abs(table[:, head.index("theta")]).max() > np.radians(5.0)  # the pulse acted
    pulse = ab.Disturbance.pulse(start=40.0, end=45.0, value={"M": 20.0})
    want = ab.simulate(
        ab.Scenario(speed=1.0, reference=ab.hold_reference(0.0), x0={"z": 0.0}, duration=60.0,
                    disturbance=pulse, seed=7)
    )  # fmt: skip
    np.testing.assert_array_equal(table[:, 0], want.time)
    np.testing.assert_array_equal(table[:, 1:].T, want.outputs)


def test_simulate_runs_a_digital_controller_with_sensors_from_the_command_line(tmp_path, capsys):
    import numpy as np

    import auvblocks as ab

    out = _simulate(
        tmp_path, "--fault", "loss:aft@5", "--duration", "10", "--controller-rate", "50",
        "--controller-delay", "0.005", "--sensors", "typical", "--seed", "7",
        "--param", "dac_bits=12",
    )  # fmt: skip
    meta = json.loads((out / "scenario.json").read_text())["parameters"]
    assert meta["controller_rate"] == 50.0 and meta["controller_delay"] == 0.005
    assert meta["dac_bits"] == 12 and meta["seed"] == 7
    rows = (out / "timeseries.csv").read_text().splitlines()
    table = np.array([[float(v) for v in r.split(",")] for r in rows[1:]])
    want = ab.simulate(
        ab.Scenario(faults=["loss:aft@5"], duration=10.0, controller_rate=50.0,
                    controller_delay=0.005, sensors="typical", seed=7, dac_bits=12)
    )  # fmt: skip
    np.testing.assert_array_equal(table[:, 1:].T, want.outputs)
    with pytest.raises(SystemExit):  # argparse: a usage error, not a traceback
        cli.main(["simulate", "--actuator-feedback", "guess", "--out", str(tmp_path / "x")])
    capsys.readouterr()
    assert cli.main(["simulate", "--controller-rate", "-5", "--out", str(tmp_path / "y")]) == 2
    assert "controller_rate must be > 0" in capsys.readouterr().err
    assert not (tmp_path / "y").exists()  # refused before any work
