"""Figures 6-11: each figure has the scenarios and signals the paper's has."""

import dataclasses

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from auvblocks.report.plotting import FIGURES, paper_figures, plot_actuators, plot_errors  # noqa: E402
from auvblocks.sim.simulate import paper_scenarios, simulate  # noqa: E402


@pytest.fixture(scope="module")
def short_runs():
    # a 30 s horizon: both faults (25 s) happen; the aft fault moved to 28 s to fit
    out = {}
    for name, sc in paper_scenarios().items():
        ft = min(sc.fault_time, 28.0)
        out[name] = simulate(dataclasses.replace(sc, fault_time=ft, duration=30.0))
    return out


def test_figures_6_to_11(short_runs):
    figs = paper_figures(short_runs)
    assert sorted(figs) == sorted(f"fig{n}" for n in range(6, 12))
    for key, fig in figs.items():
        kind, names, _ = FIGURES[int(key[3:])]
        axes = fig.get_axes()
        assert len(axes) == (2 if kind == "errors" else 3)
        for ax in axes:
            assert [
                ln.get_label() for ln in ax.get_lines() if not ln.get_label().startswith("_")
            ] == list(names)
        plt.close(fig)


def test_error_plot_shows_errors_in_paper_units(short_runs):
    r = short_runs["baseline_none"]
    fig = plot_errors({"baseline_none": r})
    ax_z, ax_t = fig.get_axes()
    y_t = ax_t.get_lines()[0].get_ydata()
    # pitch error is plotted in degrees
    th = np.degrees(np.asarray(r.outputs)[list(r.output_labels).index("theta")])
    np.testing.assert_allclose(y_t, th)
    assert "deg" in ax_t.get_ylabel() and "(m)" in ax_z.get_ylabel()
    plt.close(fig)
    fig = plot_actuators({"baseline_none": r})
    assert [ax.get_ylabel().split()[2] for ax in fig.get_axes()] == ["F_f", "F_a", "M_y"]
    plt.close(fig)
