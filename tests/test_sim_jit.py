"""The kernels' first run: telling a cold numba cache from a warm one, and warming it up."""

from __future__ import annotations

import importlib
import json
import os
import subprocess
import sys

import pytest

from auvblocks.sim import jit

# the module, not the function of the same name that auvblocks.report exports
rep = importlib.import_module("auvblocks.report.reproduce")

PROBE = "from auvblocks.sim import jit; print(jit.kernels_cold())"


def _probe(**env) -> str:
    """kernels_cold() in a fresh interpreter (nothing compiled in memory: only the disk)."""
    run = subprocess.run(
        [sys.executable, "-c", PROBE],
        env={**os.environ, **env},
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    )
    return run.stdout.strip()


@pytest.fixture(scope="module")
def warm():
    return jit.warmup()


def test_warm_after_warmup(warm):
    assert warm > 0
    assert not jit.kernels_cold()
    for disp, args in jit.entry_points():
        assert tuple(disp.typeof_pyval(a) for a in args) in disp.overloads


def test_the_disk_cache_is_read_in_a_new_process(warm):
    assert _probe() == "False"  # warmed up above: the index holds the entry points


def test_an_empty_cache_is_cold(tmp_path, warm):
    # same sources, same machine, but a cache folder with no index: cold
    assert _probe(NUMBA_CACHE_DIR=str(tmp_path)) == "True"
    assert not list(tmp_path.rglob("*.nbc")), "asking must not compile"


def test_a_second_warmup_is_fast(warm):
    assert jit.warmup() < 5.0


def test_reproduce_reports_the_compile_time_apart(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(rep, "kernels_cold", lambda: True)
    monkeypatch.setattr(rep, "warmup", lambda: 12.345)
    monkeypatch.setattr(rep, "run_scenarios", lambda *a, **k: ({}, {}, {}))
    doc = rep.reproduce(tmp_path, readings=("filter_then_saturate",), figures=False)
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith("auvblocks: compiling the numerical kernels (first run only, about ")
    assert doc["compile_time_s"] == 12.35
    assert json.loads((tmp_path / "metrics.json").read_text())["compile_time_s"] == 12.35
    monkeypatch.setattr(rep, "kernels_cold", lambda: False)
    assert (
        rep.reproduce(None, readings=("filter_then_saturate",), verbose=False)["compile_time_s"]
        == 0
    )
    assert capsys.readouterr().err == ""
