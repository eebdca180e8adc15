"""Figures in the style of the paper's Figures 6-11 (errors and actuator outputs)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from ..sim.metrics import DEPTH_BAND_M, PITCH_BAND_DEG, signal

__all__ = ["plot_errors", "plot_actuators", "paper_figures", "FIGURES"]

#: Figure number -> (kind, scenario names, caption), as in the paper.
FIGURES = {
    6: (
        "errors",
        ("baseline_none", "baseline_aft", "baseline_surface"),
        "Depth and pitch errors, baseline controller: no fault, aft failure at 50 s, "
        "surface failure at 25 s",
    ),
    7: (
        "actuators",
        ("baseline_none", "baseline_aft", "baseline_surface"),
        "Actuator outputs, baseline controller",
    ),
    8: (
        "errors",
        ("baseline_aft", "proposed_aft"),
        "Depth and pitch errors, baseline vs proposed, aft-thruster failure at 50 s",
    ),
    9: (
        "actuators",
        ("baseline_aft", "proposed_aft"),
        "Actuator outputs, baseline vs proposed, aft-thruster failure at 50 s",
    ),
    10: (
        "errors",
        ("baseline_surface", "proposed_surface"),
        "Depth and pitch errors, baseline vs proposed, control-surface failure at 25 s",
    ),
    11: (
        "actuators",
        ("baseline_surface", "proposed_surface"),
        "Actuator outputs, baseline vs proposed, control-surface failure at 25 s",
    ),
}

_STYLE = {
    "baseline_none": dict(color="k", ls="-"),
    "baseline_aft": dict(color="tab:blue", ls="-"),
    "baseline_surface": dict(color="tab:green", ls="-"),
    "proposed_aft": dict(color="tab:orange", ls="--"),
    "proposed_surface": dict(color="tab:red", ls="--"),
}


def _fault_lines(ax, responses):
    for name, r in responses.items():
        sc = getattr(r, "scenario", None)
        if sc is not None and sc.fault is not None:
            ax.axvline(
                sc.fault_time, color=_STYLE.get(name, {}).get("color", "0.5"), lw=0.8, ls=":"
            )


def plot_errors(responses: dict, *, title: str = "", fig=None):
    """Depth error z - z_d [m] and pitch error [deg] against time, one line per response."""
    fig = fig or plt.figure(figsize=(9, 6))
    ax_z, ax_t = fig.subplots(2, 1, sharex=True)
    for name, r in responses.items():
        st = _STYLE.get(name, {})
        ax_z.plot(r.time, signal(r, "z") - signal(r, "z_d"), label=name, lw=1.2, **st)
        ax_t.plot(
            r.time, np.degrees(signal(r, "theta") - signal(r, "theta_d")), label=name, lw=1.2, **st
        )
    for ax, band, unit in (
        (ax_z, DEPTH_BAND_M, "depth error (m)"),
        (ax_t, PITCH_BAND_DEG, "pitch error (deg)"),
    ):
        ax.axhspan(-band, band, color="0.85", zorder=0)
        ax.set_ylabel(unit)
        ax.grid(alpha=0.3)
        _fault_lines(ax, responses)
    ax_z.legend(fontsize=8)
    ax_t.set_xlabel("t (s)")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def plot_actuators(responses: dict, *, title: str = "", fig=None):
    """Actuator outputs F_f, F_a [N] and M_y [N m] against time."""
    fig = fig or plt.figure(figsize=(9, 7))
    axes = fig.subplots(3, 1, sharex=True)
    for name, r in responses.items():
        st = _STYLE.get(name, {})
        for ax, sig in zip(axes, ("F_f", "F_a", "M_y"), strict=False):
            ax.plot(r.time, signal(r, sig), label=name, lw=1.2, **st)
    for ax, lab in zip(
        axes,
        ("front thrust F_f (N)", "aft thrust F_a (N)", "surface moment M_y (N m)"),
        strict=False,
    ):
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
        _fault_lines(ax, responses)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("t (s)")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def paper_figures(responses: dict, *, suffix: str = "") -> dict:
    """Figures 6-11 from the five paper scenarios' responses, keyed ``"fig6"`` ... ``"fig11"``."""
    figs = {}
    for num, (kind, names, caption) in FIGURES.items():
        sel = {n: responses[n] for n in names if n in responses}
        plot = plot_errors if kind == "errors" else plot_actuators
        figs[f"fig{num}"] = plot(sel, title=f"Figure {num}{suffix}: {caption}")
    return figs
