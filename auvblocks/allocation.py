"""The allocation library: one entry point, :func:`allocate`, and the loop's methods.

The public home of :mod:`auvblocks.model.allocation` (the methods on their own:
``allocate(tau_c, method=..., effectiveness=..., limits=..., vehicle=...)``, the
registry :data:`ALLOCATION_METHODS`, the compiled exact bounded solver and its
library references) and of the allocation block's matrices
(:mod:`auvblocks.blocks.allocation`). Every method is a ``Scenario(allocation=...)``
too: the allocation block runs it compiled, from the detected fault state
(``delta``) and effectiveness (``k_hat_*``)::

    import auvblocks as ab
    from auvblocks.allocation import allocate
    u = allocate((120.0, -30.0), "qp", effectiveness=(1.0, 0.0, 1.0))
    sc = ab.Scenario(controller="proposed", fault="aft", fault_time=50.0, allocation="qp")
"""

from .blocks.allocation import (
    LOOP_METHODS,
    allocation_block,
    allocation_matrix,
    configuration_matrix,
    pseudo_inverse_matrix,
)
from .model.allocation import (
    ALLOCATION_METHODS,
    AllocationMethod,
    allocate,
    bounded_allocate_kernel,
    effective_matrix,
    failed_actuators,
    fault_tolerant_matrix,
    lsq_allocate,
    qp_allocate,
    shortfall,
)

__all__ = [
    "allocate",
    "ALLOCATION_METHODS",
    "AllocationMethod",
    "LOOP_METHODS",
    "bounded_allocate_kernel",
    "lsq_allocate",
    "qp_allocate",
    "effective_matrix",
    "fault_tolerant_matrix",
    "failed_actuators",
    "shortfall",
    "allocation_block",
    "allocation_matrix",
    "configuration_matrix",
    "pseudo_inverse_matrix",
]
