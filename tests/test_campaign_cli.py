"""``auvblocks sweep``: bad options and folders refused before any work, SIGINT, --resume."""

from __future__ import annotations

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

from auvblocks.campaign import grid, sweep  # noqa: E402
from auvblocks.campaign.output import METRIC_COLUMNS, Journal  # noqa: E402
from auvblocks.cli.main import main  # noqa: E402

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
