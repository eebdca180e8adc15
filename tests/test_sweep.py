"""Campaigns: case construction, seeded Monte Carlo, error rows, bad input, executors."""

from __future__ import annotations

import argparse
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

pd = pytest.importorskip("pandas")
pytest.importorskip("tqdm")

from auvblocks.campaign import sweep as sw  # noqa: E402
from auvblocks.exceptions import ParameterError  # noqa: E402
from auvblocks.model.params import paper_gains, paper_vehicle  # noqa: E402

#: Short horizons keep the runs fast; the campaign code does not care about length.
SHORT = dict(duration=20.0, fault_time=8.0)
#: Columns that depend on where and how fast a case ran, not on what it computed.
RUN_ONLY = ["wall_time_s", "cpu_time_s", "worker_pid", "worker_rss_mb"]


def _few_cases():
    return sw.grid(controller=["baseline", "proposed"], fault=["aft", "surface"], **SHORT)


# ---------------------------------------------------------------- construction


def test_grid_is_the_full_product_in_order():
    cases = sw.grid(
        fault=["aft", "surface"], fault_time=[25.0, 50.0], controller=["baseline", "proposed"]
    )
    assert len(cases) == 8
    assert cases[0] == {"fault": "aft", "fault_time": 25.0, "controller": "baseline"}
    assert cases[-1] == {"fault": "surface", "fault_time": 50.0, "controller": "proposed"}


def test_grid_without_fault_drops_the_fault_time_axis():
    cases = sw.grid(fault=["none", "aft"], fault_time=[10.0, 20.0], duration=30.0)
    assert [c["fault"] for c in cases] == ["none", "aft", "aft"]


def test_grid_accepts_dotted_and_double_underscore_names():
    a = sw.grid({"vehicle.F_lim": [40.0, 60.0]}, controller="baseline")
    b = sw.grid(vehicle__F_lim=[40.0, 60.0], controller="baseline")
    assert a == b
    assert sw.build_scenario(a[1]).vehicle.F_lim == 60.0


def test_scale_factors_multiply_the_table_2_values():
    sc = sw.build_scenario(
        {"vehicle.M.scale": 1.1, "gains.Kp.scale": 0.5, "vehicle.thruster_tf.scale": 2.0}
    )
    np.testing.assert_allclose(sc.vehicle.M, 1.1 * paper_vehicle().M)
    np.testing.assert_allclose(sc.gains.Kp, 0.5 * paper_gains().Kp)
    assert sc.vehicle.thruster_tf == pytest.approx((0.6, 0.025))


def test_solver_options_are_parameters():
    sc = sw.build_scenario({"solver.method": "Radau", "solver.rtol": 1e-4})
    assert (sc.solver.method, sc.solver.rtol) == ("Radau", 1e-4)


def test_monte_carlo_is_seeded_paired_and_bounded():
    a = sw.monte_carlo(5, seed=3, controller=["baseline", "proposed"], fault="aft", fault_time=50.0)
    b = sw.monte_carlo(5, seed=3, controller=["baseline", "proposed"], fault="aft", fault_time=50.0)
    c = sw.monte_carlo(5, seed=4, controller=["baseline", "proposed"], fault="aft", fault_time=50.0)
    assert a == b and a != c
    assert len(a) == 10
    # both controllers see the same vehicle in each sample
    assert a[0]["vehicle.M.scale"] == a[1]["vehicle.M.scale"]
    factors = np.array([[v for k, v in case.items() if k.endswith(".scale")] for case in a])
    assert factors.shape == (10, len(sw.DEFAULT_UNCERTAIN))
    assert np.all((factors >= 0.8) & (factors <= 1.2))


def test_monte_carlo_zero_samples_is_an_empty_campaign():
    assert sw.monte_carlo(0) == []


@pytest.mark.parametrize(
    "spec, expected",
    [
        ("10:150:10", [10.0 * k for k in range(1, 16)]),
        ("25,50", [25.0, 50.0]),
        ("40", [40.0]),
        ("0.1:0.3:0.1", [0.1, 0.2, 0.3]),
    ],
)
def test_parse_range(spec, expected):
    assert sw.parse_range(spec) == pytest.approx(expected)


# ------------------------------------------------------------------ bad input


@pytest.mark.parametrize(
    "spec, match",
    [
        ("10:150", "three numbers"),
        ("10:150:0", "step must be > 0"),
        ("150:10:10", "before start"),
        ("10:abc:10", "'abc' is not a number"),
        ("", "empty"),
    ],
)
def test_malformed_range_is_refused(spec, match):
    with pytest.raises(ParameterError, match=match):
        sw.parse_range(spec, "--fault-time")


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: sw.grid(fault_tme=[1.0]), "unknown parameter 'fault_tme'.*fault_time"),
        (lambda: sw.grid({"vehicle.Flim": [1.0]}), "unknown parameter 'vehicle.Flim'"),
        (lambda: sw.grid(fault="aft", fault_time=400.0), "fault_time must be before"),
        (lambda: sw.grid(controller=[]), "at least one value"),
        (lambda: sw.grid({"vehicle.F_lim": [-1.0]}), "Vehicle.F_lim must be > 0"),
        (lambda: sw.monte_carlo(-1), "n must be >= 0, got -1"),
        (lambda: sw.monte_carlo(2.5), "must be an integer"),
        (lambda: sw.monte_carlo(2, spread=1.5), "spread must be in"),
        (lambda: sw.monte_carlo(2, uncertain=["vehicle.Mass"]), "'vehicle.Mass'"),
        (lambda: sw.sweep([{"controler": "baseline"}]), "unknown parameter 'controler'"),
    ],
)
def test_bad_input_is_refused_before_any_work(call, match):
    with pytest.raises(ParameterError, match=match):
        call()


def test_cli_refuses_bad_input_with_a_message(tmp_path, capsys):
    from auvblocks.cli.main import main

    rc = main(["sweep", "--fault-time", "10:150", "--out", str(tmp_path)])
    assert rc == 2
    assert "--fault-time '10:150'" in capsys.readouterr().err
    rc = main(["sweep", "--monte-carlo", "-3", "--out", str(tmp_path)])
    assert rc == 2
    assert "got -3" in capsys.readouterr().err
    rc = main(["sweep", "--param", "vehicle.FF=1", "--out", str(tmp_path)])
    assert rc == 2
    assert "vehicle.FF" in capsys.readouterr().err
    assert not (tmp_path / "results.csv").exists()


def test_unreachable_dask_address_is_a_clear_error():
    pytest.importorskip("distributed")
    with pytest.raises(sw.CampaignError, match="tcp://127.0.0.1:1"):
        sw.dask_executor("tcp://127.0.0.1:1", timeout=1.0)


# -------------------------------------------------------------------- running


def test_failed_case_is_a_row_with_its_error(monkeypatch):
    real = sw.simulate

    def flaky(scenario):
        if scenario.controller == "proposed":
            raise RuntimeError("solver exploded")
        return real(scenario)

    monkeypatch.setattr(sw, "simulate", flaky)
    cases = sw.grid(controller=["baseline", "proposed"], fault="aft", **SHORT)
    with ThreadPoolExecutor(1) as ex:  # any Executor; threads see the monkeypatch
        df = sw.sweep(cases, ex, progress=False)
    assert list(df["status"]) == ["ok", "error"]
    assert df.loc[1, "error"] == "RuntimeError: solver exploded"
    assert np.isnan(df.loc[1, "depth_rms_m"]) and np.isfinite(df.loc[0, "depth_rms_m"])


def test_local_processes_and_dask_give_the_same_dataframe(tmp_path):
    distributed = pytest.importorskip("distributed")
    cases = _few_cases()
    local = sw.sweep(cases, progress=False, max_workers=2)
    assert list(local["status"]) == ["ok"] * len(cases)
    assert list(local.columns[:4]) == ["controller", "fault", "duration", "fault_time"]
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        remote = sw.sweep(cases, client.get_executor(), progress=False, chunksize=1)
    pd.testing.assert_frame_equal(local.drop(columns=RUN_ONLY), remote.drop(columns=RUN_ONLY))
    paths = sw.save(remote, tmp_path)
    back = pd.read_parquet(paths["parquet"])
    pd.testing.assert_frame_equal(back.drop(columns=RUN_ONLY), remote.drop(columns=RUN_ONLY))
    assert len(pd.read_csv(paths["csv"])) == len(cases)


def test_cli_writes_results_and_a_figure(tmp_path):
    from auvblocks.cli.main import build_parser

    args = build_parser().parse_args(
        [
            "sweep",
            "--fault",
            "aft",
            "--fault-time",
            "5:10:5",
            "--controller",
            "baseline",
            "--duration",
            "15",
            "--workers",
            "1",
            "--no-progress",
            "--out",
            str(tmp_path),
        ]
    )
    assert isinstance(args, argparse.Namespace)
    assert sw.run(args) == 0
    df = pd.read_csv(tmp_path / "results.csv")
    assert list(df["fault_time"]) == [5.0, 10.0]
    assert (tmp_path / "results.parquet").exists() and (tmp_path / "summary.png").exists()


def test_campaign_sampling_default_and_override():
    """Campaign cases sample outputs every CAMPAIGN_DT unless the case says otherwise."""
    assert sw.build_scenario({"controller": "baseline"}).dt == sw.CAMPAIGN_DT
    assert sw.build_scenario({"controller": "baseline", "dt": 0.05}).dt == 0.05
