"""Tests of auvblocks.report.margins: the margin matrix, its renderings and the CLI."""

from __future__ import annotations

import json

import pytest

from auvblocks import cli
from auvblocks.exceptions import ParameterError, TrimError
from auvblocks.report.margins import JSON_KEYS, LIMITATIONS, margin_report


@pytest.fixture(scope="module")
def report():
    return margin_report(
        speeds=(0.0, 1.0), faults=(0, 1), loops=("tauc_Z", "tauc_M", "u_a", "tauc_Z,tauc_M")
    )


def test_rows_cover_the_matrix(report):
    # 2 points x 2 faults x 2 controllers x (4 loops, u_a absent when the aft thruster fails)
    assert len(report.rows) == 2 * 2 * (4 + 3)
    assert {r.operating_point for r in report.rows} == {"hover", "flight"}
    assert not any(r.loop == "u_a" and r.fault == 1 for r in report.rows)
    assert report.build_time_s < 10


def test_json_rows(report):
    rows = json.loads(report.to_json())
    assert all(tuple(r) == JSON_KEYS for r in rows)
    mimo = [r for r in rows if r["loop"] == "tauc_Z,tauc_M"]
    assert mimo and all(r["gain_margin_db"] is None and r["peak_sensitivity"] > 1 for r in mimo)
    heave = report.row("hover", 0, "tauc_Z").to_dict()
    assert heave["phase_margin_deg"] == pytest.approx(35.7, abs=0.1)
    assert heave["delay_margin_s"] > 0


def test_baseline_equals_proposed(report):
    """At an equilibrium the saturation-aware term vanishes: one linearisation, same margins."""
    for r in report.rows:
        if r.controller != "baseline":
            continue
        other = report.row(r.operating_point, r.fault, r.loop, "proposed", r.speed).margins
        for key in ("gain_margin_db", "phase_margin_deg", "disk_margin", "peak_sensitivity"):
            a, b = getattr(r.margins, key), getattr(other, key)
            assert (a is None and b is None) or a == pytest.approx(b, rel=1e-6), (r, key)


def test_markdown_and_html(report):
    md = report.to_markdown()
    assert "| hover | 0 (faultless) |" in md and "removed" in md
    assert LIMITATIONS in md
    page = report.to_html(["bode_hover.png"])
    assert page.startswith("<!DOCTYPE html>") and '<img src="bode_hover.png"' in page


def test_cli_writes_report(tmp_path):
    out = tmp_path / "m"
    assert (
        cli.main(
            [
                "margins",
                "--speed",
                "0",
                "--speed",
                "1.0",
                "--fault",
                "0",
                "--controller",
                "baseline",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    for name in (
        "margins.md",
        "margins.html",
        "margins.json",
        "bode_hover.png",
        "nyquist_flight_1_ms.png",
    ):
        assert (out / name).is_file(), name
    rows = json.loads((out / "margins.json").read_text())
    assert {r["speed"] for r in rows} == {0.0, 1.0}


def test_bad_report_input():
    with pytest.raises(ParameterError, match="loop"):
        margin_report(speeds=(0.0,), loops=("tau_Z",))
    with pytest.raises(ParameterError, match="speeds"):
        margin_report(speeds=(-1.0,))
    with pytest.raises(TrimError):
        margin_report(speeds=(3.0,), faults=(0,), controllers=("baseline",))


def test_describing_function_look():
    """The front-thruster loop at 2 m/s with the aft thruster failed is conditionally stable
    (negative gain margin), so its 50 N saturation has a harmonic balance (202 N, 0.024 rad/s
    measured)."""
    r = margin_report(
        speeds=(2.0,),
        faults=(1,),
        controllers=("baseline",),
        loops=("u_f",),
        describing_function=True,
    )
    assert r.row("flight", 1, "u_f").margins.gain_margin_db < 0
    (cycle,) = r.limit_cycles
    ((a, w),) = cycle["intersections"]
    assert 100 < a < 400 and 0.01 < w < 0.05
    assert "Describing-function look" in r.to_markdown()
