"""Bode and Nyquist figures of a :class:`~auvblocks.report.margin_data.MarginReport`.

Drawn with matplotlib's object API only (:class:`matplotlib.figure.Figure`): no
pyplot state, no backend switched, nothing shown. One Bode and one Nyquist figure
per operating point, the fault states overlaid and told apart by colour, line
style and legend; the faultless trace is the widest and drawn beneath the others,
so it shows wherever they coincide. The Bode plots mark each fault state's gain
and phase margin; the Nyquist plots label the unit circle, the circle
|1 + L| = 1 and the critical point.
"""

from __future__ import annotations

import io
from collections.abc import Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle

from .. import linear as lin
from ..blocks.allocation import FAULT_STATES
from .margin_data import MarginReport, MarginRow, point_label

__all__ = [
    "FAULT_STYLES",
    "DEFAULT_LOOPS",
    "bode_figure",
    "bode_caption",
    "nyquist_figure",
    "nyquist_caption",
    "margin_figures",
    "figure_png",
]

#: Loops drawn by default: the heave and pitch channels.
DEFAULT_LOOPS = ("tauc_Z", "tauc_M")

#: Fault state -> line style. The faultless trace is wide and lowest, the fault traces
#: dashed and dotted on top of it.
FAULT_STYLES = {
    0: {"color": "black", "ls": "-", "lw": 3.2, "alpha": 0.75, "zorder": 3},
    1: {"color": "tab:orange", "ls": "--", "lw": 2.0, "zorder": 4},
    2: {"color": "tab:blue", "ls": (0, (1, 1.2)), "lw": 2.4, "zorder": 5},
}

_LOOP_TITLES = {
    "u_f": "front thruster command u_f",
    "u_a": "aft thruster command u_a",
    "u_y": "surface command u_y",
    "tauc_Z": "heave channel tauc_Z",
    "tauc_M": "pitch channel tauc_M",
}

# Fault state -> (marker size, bar width) of the margin markers: concentric when equal.
_MARKER_SIZES = {0: (14, 4.0), 1: (10, 2.4), 2: (6, 1.4)}

_OMEGA = np.logspace(-4, 2, 800)
_TITLE, _LABEL, _TICK, _LEGEND = 14, 13, 12, 11


def _slug(label: str) -> str:
    return label.replace(" ", "_").replace("/", "").replace(".", "p")


def _fault_label(fault: int) -> str:
    return f"fault {fault} ({FAULT_STATES[fault][0]})"


def _margin_text(row: MarginRow | None) -> str:
    if row is None:
        return ""
    m = row.margins
    gm = "n/a" if m.gain_margin_db is None else f"{m.gain_margin_db:.3g} dB"
    pm = "n/a" if m.phase_margin_deg is None else f"{m.phase_margin_deg:.3g}°"
    return f": GM {gm}, PM {pm}"


def _traces(report: MarginReport, kind: str, speed: float, loop: str):
    """(fault, L, row) for each fault state of one loop, the faultless one first."""
    first = report.controllers[0] if report.rows else "baseline"
    out = []
    for (k, s, f, lp), L in report.loops.items():
        if (k, s, lp) == (kind, speed, loop):
            try:
                row = report.row(kind, f, lp, first, s)
            except KeyError:
                row = None
            out.append((f, L, row))
    return sorted(out, key=lambda t: t[0])


def _style_axes(ax: Axes, xlabel: str | None, ylabel: str) -> None:
    ax.set_ylabel(ylabel, fontsize=_LABEL)
    if xlabel:
        ax.set_xlabel(xlabel, fontsize=_LABEL)
    ax.tick_params(labelsize=_TICK)
    ax.grid(True, which="major", alpha=0.35)


def _margin_markers(ax_mag: Axes, ax_ph: Axes, omega, phase, row: MarginRow, fault: int) -> None:
    """GM: a bar at the phase crossover from |L| up to 0 dB; PM: a bar at the gain
    crossover from the phase to the -180 deg line it is measured against. The
    faultless marker is the largest, so coinciding markers stay visible."""
    m = row.margins
    color = FAULT_STYLES.get(fault, {}).get("color", "0.3")
    size, width = _MARKER_SIZES.get(fault, (7, 1.6))
    if m.gain_margin_db is not None and m.phase_crossover_rad_s is not None:
        w = m.phase_crossover_rad_s
        ax_mag.vlines(w, -m.gain_margin_db, 0.0, colors=color, lw=width, zorder=6 + fault)
        ax_mag.plot([w], [-m.gain_margin_db], "v", color=color, ms=size, zorder=9 + fault)
    if m.phase_margin_deg is not None and m.gain_crossover_rad_s is not None:
        w = m.gain_crossover_rad_s
        ph = float(np.interp(np.log(w), np.log(omega), phase))
        ref = ph - m.phase_margin_deg
        ax_ph.axhline(ref, color="0.3", lw=0.8, ls="-", zorder=1)
        ax_ph.vlines(w, ref, ph, colors=color, lw=width, zorder=6 + fault)
        ax_ph.plot([w], [ph], "o", color=color, ms=size, zorder=9 + fault)


def _marker_handles() -> list[Line2D]:
    return [
        Line2D([], [], color="0.3", marker="v", lw=2, label="gain margin: |L| to 0 dB at -180°"),
        Line2D(
            [], [], color="0.3", marker="o", lw=2, label="phase margin: phase to -180° at |L| = 1"
        ),
    ]


def _bode_column(ax_mag: Axes, ax_ph: Axes, report: MarginReport, kind, speed, loop) -> None:
    for f, L, row in _traces(report, kind, speed, loop):
        st = FAULT_STYLES.get(f, {})
        resp = lin.frequency_response(L, _OMEGA)[0, 0]
        with np.errstate(divide="ignore"):  # a loop without authority is 0
            mag_db = 20 * np.log10(np.abs(resp))
        phase = np.degrees(np.unwrap(np.angle(resp)))
        label = _fault_label(f) + _margin_text(row)
        ax_mag.semilogx(_OMEGA, mag_db, label=label, **st)
        ax_ph.semilogx(_OMEGA, phase, label=label, **st)
        if row is not None:
            _margin_markers(ax_mag, ax_ph, _OMEGA, phase, row, f)
    ax_mag.axhline(0.0, color="0.3", lw=0.8, zorder=1)
    ax_mag.set_title(f"{point_label(kind, speed)}: {_LOOP_TITLES[loop]}", fontsize=_TITLE)
    _style_axes(ax_mag, None, "|L(jω)| [dB]")
    _style_axes(ax_ph, "ω [rad/s]", "phase of L(jω) [deg]")
    handles, _ = ax_mag.get_legend_handles_labels()
    ax_ph.legend(
        handles=handles + _marker_handles(),
        fontsize=_LEGEND,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.17),
        ncol=1,
    )


def bode_figure(
    report: MarginReport, kind: str, speed: float, loops: Sequence[str] = DEFAULT_LOOPS
) -> Figure:
    """Bode plots of ``loops`` at one operating point, the fault states overlaid.

    Parameters
    ----------
    report : MarginReport
        The data (its ``loops`` hold the transfers of the first controller).
    kind : {"hover", "flight"}
        Operating point kind.
    speed : float
        Surge speed [m/s].
    loops : sequence of str
        SISO loop names, one column each.

    Returns
    -------
    matplotlib.figure.Figure
        Magnitude above phase, one column per loop, with GM and PM markers.
    """
    fig = Figure(figsize=(7.2 * len(loops), 11.0), layout="constrained")
    axes = fig.subplots(2, len(loops), squeeze=False, sharex="col")
    for j, lp in enumerate(loops):
        _bode_column(axes[0, j], axes[1, j], report, kind, speed, lp)
    fig.suptitle(bode_caption(kind, speed), fontsize=_TITLE + 1)
    return fig


def bode_caption(kind: str, speed: float) -> str:
    """The caption of :func:`bode_figure`.

    Parameters
    ----------
    kind : {"hover", "flight"}
        Operating point kind.
    speed : float
        Surge speed [m/s].

    Returns
    -------
    str
        One line naming the operating point and what is marked.
    """
    return (
        f"Bode plots of L(jω), {point_label(kind, speed)}: fault states overlaid, "
        "gain (▼) and phase (●) margins marked"
    )


def _nyquist_guides(ax: Axes) -> None:
    ax.add_patch(
        Circle((0, 0), 1.0, fill=False, ls=":", lw=1.4, ec="0.35", label="unit circle |L| = 1")
    )
    ax.add_patch(
        Circle((-1, 0), 1.0, fill=False, ls="--", lw=1.0, ec="0.55", label="|1 + L| = 1 (|S| = 1)")
    )
    ax.plot([-1], [0], "+", color="red", ms=16, mew=2.5, zorder=8, label="critical point -1")
    arrow = {"arrowstyle": "-", "color": "0.35"}
    ax.annotate("|L| = 1", (0.707, 0.707), (0.8, 1.5), fontsize=_LEGEND, arrowprops=arrow)
    ax.annotate("|1 + L| = 1", (-1.707, 0.707), (-3.0, 1.6), fontsize=_LEGEND, arrowprops=arrow)
    ax.annotate("-1", (-1, 0), (-1.25, -0.35), fontsize=_LEGEND, color="red")


def _nyquist_panel(ax: Axes, report: MarginReport, kind, speed, loop) -> None:
    for f, L, _row in _traces(report, kind, speed, loop):
        st = FAULT_STYLES.get(f, {})
        resp = lin.frequency_response(L, _OMEGA)[0, 0]
        near = np.where(np.abs(resp + 1) < 6, resp, np.nan)  # the window shown
        ax.plot(near.real, near.imag, label=_fault_label(f) + ", ω > 0", **st)
        ax.plot(near.real, -near.imag, **{**st, "alpha": 0.3, "label": "_mirror"})
    _nyquist_guides(ax)
    ax.set_xlim(-3.2, 1.8)  # equal ranges on a square box: equal scales
    ax.set_ylim(-2.5, 2.5)
    ax.set_box_aspect(1.0)
    ax.set_title(f"{point_label(kind, speed)}: {_LOOP_TITLES[loop]}", fontsize=_TITLE)
    _style_axes(ax, "Re L(jω)", "Im L(jω)")


def nyquist_figure(
    report: MarginReport, kind: str, speed: float, loops: Sequence[str] = DEFAULT_LOOPS
) -> Figure:
    """Nyquist plots of ``loops`` near the critical point, the fault states overlaid.

    Parameters
    ----------
    report : MarginReport
        The data.
    kind : {"hover", "flight"}
        Operating point kind.
    speed : float
        Surge speed [m/s].
    loops : sequence of str
        SISO loop names, one panel each.

    Returns
    -------
    matplotlib.figure.Figure
        The ω > 0 branch bold, its mirror faint; the unit circle, |1 + L| = 1 and -1
        labelled; one legend below the panels.
    """
    fig = Figure(figsize=(7.2 * len(loops), 8.4), layout="constrained")
    axes = fig.subplots(1, len(loops), squeeze=False)
    for j, lp in enumerate(loops):
        _nyquist_panel(axes[0, j], report, kind, speed, lp)
    handles, _ = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles=handles, loc="outside lower center", ncol=3, fontsize=_LEGEND)
    fig.suptitle(nyquist_caption(kind, speed), fontsize=_TITLE + 1)
    return fig


def nyquist_caption(kind: str, speed: float) -> str:
    """The caption of :func:`nyquist_figure`.

    Parameters
    ----------
    kind : {"hover", "flight"}
        Operating point kind.
    speed : float
        Surge speed [m/s].

    Returns
    -------
    str
        One line naming the operating point.
    """
    return f"Nyquist plots of L(jω) near -1, {point_label(kind, speed)}: fault states overlaid"


def margin_figures(
    report: MarginReport, loops: Sequence[str] = DEFAULT_LOOPS
) -> dict[str, tuple[Figure, str]]:
    """Every Bode and Nyquist figure of the report.

    Parameters
    ----------
    report : MarginReport
        The data.
    loops : sequence of str
        SISO loops to draw; those the report did not compute are left out.

    Returns
    -------
    dict
        File name (``bode_hover.png``, ``nyquist_flight_1_ms.png``, ...) ->
        (figure, caption), Bode before Nyquist for each operating point.
    """
    points = list(dict.fromkeys((k, s) for k, s, _f, _lp in report.loops))
    out: dict[str, tuple[Figure, str]] = {}
    for kind, speed in points:
        drawn = {lp for k, s, _f, lp in report.loops if (k, s) == (kind, speed)}
        here = [lp for lp in loops if lp in drawn]
        if not here:
            continue
        slug = _slug(point_label(kind, speed))
        out[f"bode_{slug}.png"] = (
            bode_figure(report, kind, speed, here),
            bode_caption(kind, speed),
        )
        out[f"nyquist_{slug}.png"] = (
            nyquist_figure(report, kind, speed, here),
            nyquist_caption(kind, speed),
        )
    return out


def figure_png(fig: Figure, dpi: int = 100) -> bytes:
    """A figure as PNG bytes.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure (any figure; it is not closed or changed).
    dpi : int
        Resolution [dots per inch].

    Returns
    -------
    bytes
        The PNG file.
    """
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()
