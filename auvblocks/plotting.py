"""Figures: a scope of named signals, the paper's figures, and the block-diagram picture.

The public home of :mod:`auvblocks.report.plotting` and
:mod:`auvblocks.report.diagram_picture`::

    from auvblocks.plotting import draw_diagram, plot_signals
    fig = plot_signals(resp, ["z", "theta", "F_f"])      # units from the signal table
    picture = draw_diagram(auvblocks.closed_loop())      # drawn from the interconnect

Every figure is a ``matplotlib.figure.Figure`` (no pyplot state is touched).
"""

from .report.diagram_picture import DiagramPicture, diagram_graph, draw_diagram
from .report.plotting import (
    FIGURES,
    FaultOnset,
    fault_onsets,
    paper_figures,
    plot_actuators,
    plot_errors,
    plot_signals,
)

__all__ = [
    "plot_signals",
    "plot_errors",
    "plot_actuators",
    "paper_figures",
    "fault_onsets",
    "FaultOnset",
    "FIGURES",
    "draw_diagram",
    "diagram_graph",
    "DiagramPicture",
]
