"""Tests of the margin report: data, renderings, figures, files and the CLI."""

from __future__ import annotations

import dataclasses
import json
import re

import matplotlib
import pytest
from matplotlib.figure import Figure

from auvblocks import cli
from auvblocks.exceptions import ParameterError, TrimError
from auvblocks.report import (
    JSON_KEYS,
    LIMITATIONS,
    MarginReport,
    bode_figure,
    margin_report,
    nyquist_figure,
    to_html,
    to_json,
    to_markdown,
    write_report,
)
from auvblocks.report.margin_figures import FAULT_STYLES, margin_figures
from auvblocks.report.render import NOTES, Image


@pytest.fixture(scope="module")
def report():
    return margin_report(
        speeds=(0.0, 1.0), faults=(0, 1), loops=("tauc_Z", "tauc_M", "u_a", "tauc_Z,tauc_M")
    )


def _differing(report: MarginReport) -> MarginReport:
    """The report with the proposed controller's hover heave loop changed."""
    rows = []
    for r in report.rows:
        if (r.operating_point, r.fault, r.loop, r.controller) == ("hover", 0, "tauc_Z", "proposed"):
            m = dataclasses.replace(r.margins, phase_margin_deg=r.margins.phase_margin_deg + 1.0)
            r = dataclasses.replace(r, margins=m)
        rows.append(r)
    return dataclasses.replace(report, rows=rows)


def test_rows_cover_the_matrix(report):
    # 2 points x 2 faults x 2 controllers x (4 loops, u_a absent when the aft thruster fails)
    assert len(report.rows) == 2 * 2 * (4 + 3)
    assert {r.operating_point for r in report.rows} == {"hover", "flight"}
    assert not any(r.loop == "u_a" and r.fault == 1 for r in report.rows)
    assert report.controllers == ("baseline", "proposed")


def test_json_rows(report):
    rows = json.loads(to_json(report))
    assert all(tuple(r) == JSON_KEYS for r in rows)
    assert len(rows) == len(report.rows)  # both controllers' rows are kept
    assert {r["controller"] for r in rows} == {"baseline", "proposed"}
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
    assert report.controllers_identical()
    collapsed = report.collapsed()
    assert len(collapsed) == len(report.rows) // 2
    assert all(cs == ("baseline", "proposed") for cs, _ in collapsed)


def test_identity_is_numerical(report):
    changed = _differing(report)
    assert not changed.controllers_identical()
    split = [cs for cs, r in changed.collapsed() if r.cell == ("hover", 0.0, 0, "tauc_Z")]
    assert split == [("baseline",), ("proposed",)]
    md = to_markdown(changed)
    assert "differ in 1 of 14 cells" in md
    assert "| hover | 0 (faultless) | baseline |" in md
    assert "| hover | 0 (faultless) | proposed |" in md
    assert "| hover | 1 (aft thruster failed) | baseline = proposed" in md


def test_markdown_collapses_and_notes_once(report):
    md = to_markdown(report)
    assert "| hover | 0 (faultless) |" in md and LIMITATIONS in md
    table = md[md.index("## All rows") : md.index("## Notes")]
    assert table.count("\n| hover") + table.count("\n| flight") == len(report.rows) // 2
    assert "| proposed |" not in md and "| baseline |" not in md
    notes = md[md.index("## Notes") : md.index("## What linear")]
    for key in ("identical", "mimo", "slycot", "removed", "no_gain_crossover"):
        if key == "slycot" and "slycot" not in report.row("hover", 0, "tauc_Z,tauc_M").margins.note:
            continue  # slycot installed: the MIMO disk margin is computed
        assert md.count(NOTES[key][1]) == 1, key
        assert NOTES[key][1] in notes, key
    assert md.count("slycot") <= 1
    assert "∞" not in md and "inf" not in md.replace("info", "")


def test_missing_values_one_convention(report):
    mimo = report.row("hover", 0, "tauc_Z,tauc_M")
    assert mimo.missing("gain_margin_db") == "mimo"
    assert mimo.missing("peak_sensitivity") is None
    flight_aft = report.row("flight", 0, "u_a")  # |L| never crosses 1 at 1 m/s
    assert flight_aft.missing("phase_margin_deg") == "no_gain_crossover"
    md = to_markdown(report)
    line = next(x for x in md.splitlines() if x.startswith("| flight 1 m/s | 0 | u_a |"))
    assert re.search(r"\| n/a\S+ \|", line)
    tables = "\n".join(x for x in md.splitlines() if x.startswith("|"))
    for cell in re.findall(r"(n/a|—)(\S*)", tables):  # every mark carries its note number
        assert cell[1] and cell[1][0] in "¹²³⁴⁵⁶⁷⁸⁹", cell


def test_html_is_self_contained(report):
    page = to_html(report, [Image("bode_hover.png", b"\x89PNG fake", "Bode, hover")])
    assert page.startswith("<!DOCTYPE html>")
    assert '<img src="data:image/png;base64,' in page
    assert re.findall(r"""(?:src|href)=["'](?!data:|#)""", page) == []
    assert "<link" not in page and "<script" not in page
    assert page.count(NOTES["mimo"][1].replace("'", "&#x27;")) == 1
    assert "width:100%" in page


def test_figures_object_api(report):
    backend = matplotlib.get_backend()
    figs = margin_figures(report)
    assert list(figs) == [
        "bode_hover.png",
        "nyquist_hover.png",
        "bode_flight_1_ms.png",
        "nyquist_flight_1_ms.png",
    ]
    assert all(isinstance(f, Figure) and f.canvas.manager is None for f, _ in figs.values())
    assert matplotlib.get_backend() == backend


def test_bode_markers_and_fault_styles(report):
    fig = bode_figure(report, "hover", 0.0, ("tauc_Z",))
    ax_mag, ax_ph = fig.get_axes()
    faults = [ln for ln in ax_mag.get_lines() if ln.get_label().startswith("fault")]
    assert [ln.get_label().split(":")[0] for ln in faults] == [
        "fault 0 (faultless)",
        "fault 1 (aft thruster failed)",
    ]
    assert "GM 61.3 dB, PM 35.7°" in faults[0].get_label()
    # the faultless trace is the widest and lowest, with a distinct line style
    assert faults[0].get_linewidth() > faults[1].get_linewidth()
    assert faults[0].get_zorder() < faults[1].get_zorder()
    assert faults[0].get_linestyle() != faults[1].get_linestyle()
    gm = report.row("hover", 0, "tauc_Z").margins
    bars = [c for c in ax_mag.collections if c.get_segments()]
    assert any(
        abs(s[0][0] - gm.phase_crossover_rad_s) < 1e-9 and abs(s[0][1] + gm.gain_margin_db) < 1e-6
        for c in bars
        for s in c.get_segments()
    )
    assert ax_ph.collections  # the phase-margin bars
    legend = ax_ph.get_legend()
    texts = [t.get_text() for t in legend.get_texts()]
    assert any("gain margin" in t for t in texts) and any("phase margin" in t for t in texts)
    assert set(FAULT_STYLES) == {0, 1, 2}


def test_nyquist_circle_labelled(report):
    fig = nyquist_figure(report, "flight", 1.0, ("tauc_M",))
    (ax,) = fig.get_axes()
    labels = [p.get_label() for p in ax.patches]
    assert "unit circle |L| = 1" in labels
    assert any(t.get_text() == "|L| = 1" for t in ax.texts)
    legend_texts = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "unit circle |L| = 1" in legend_texts and "critical point -1" in legend_texts


def test_write_report_files(report, tmp_path):
    paths = write_report(report, tmp_path, plots=True)
    assert {"md", "html", "json", "bode_hover.png"} <= set(paths)
    page = paths["html"].read_text(encoding="utf-8")
    assert page.count("data:image/png;base64,") == 4
    assert "![" in paths["md"].read_text(encoding="utf-8")
    assert json.loads(paths["json"].read_text()) == json.loads(to_json(report))


def test_cli_writes_report(tmp_path):
    out = tmp_path / "m"
    argv = ["margins", "--speed", "0", "--speed", "1.0", "--fault", "none"]
    assert cli.main(argv + ["--controller", "baseline", "--out", str(out)]) == 0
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
    assert "data:image/png;base64," in (out / "margins.html").read_text(encoding="utf-8")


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
    assert "Describing-function look" in to_markdown(r)
    assert "Describing-function look" in to_html(r)
