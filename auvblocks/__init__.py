"""auvblocks: the fault-tolerant, saturation-aware AUV controller of Macatangay et al.
(Electronics 2023, 12, 4495) as python-control block diagrams.

Quick start::

    from auvblocks import Scenario, simulate, paper_metrics
    resp = simulate(Scenario(controller="proposed", fault="aft", fault_time=50.0))
    print(paper_metrics(resp))
"""

from .blocks.faults import FaultSchedule
from .blocks.reference import ramp_reference, smooth_reference
from .exceptions import (
    AuvblocksError,
    ParameterError,
    SignalError,
    SimulationError,
    SingularityError,
    TrimError,
)
from .model.params import Gains, Vehicle, paper_gains, paper_vehicle
from .sim.compiled import compile_loop, compiled_closed_loop
from .sim.diagram import break_loop, checked_interconnect, closed_loop, diagram_blocks
from .sim.metrics import PaperMetrics, paper_metrics
from .sim.options import LoopOptions
from .sim.simulate import Scenario, ScenarioResponse, SolverOptions, paper_scenarios, simulate

__version__ = "0.1.0"

__all__ = [
    "LoopOptions",
    "Scenario",
    "ScenarioResponse",
    "SolverOptions",
    "simulate",
    "paper_scenarios",
    "closed_loop",
    "diagram_blocks",
    "checked_interconnect",
    "break_loop",
    "compile_loop",
    "compiled_closed_loop",
    "paper_metrics",
    "PaperMetrics",
    "Vehicle",
    "Gains",
    "paper_vehicle",
    "paper_gains",
    "FaultSchedule",
    "ramp_reference",
    "smooth_reference",
    "AuvblocksError",
    "ParameterError",
    "SignalError",
    "SimulationError",
    "SingularityError",
    "TrimError",
    "__version__",
]
