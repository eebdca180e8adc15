"""What every block carries besides its ``ct.nlsys``: a compiled kernel and its parameters.

A block's kernel is a pair of numba functions with one signature for every block::

    output(t, x, u, p, w, y)    # writes the block's outputs into y
    update(t, x, u, p, w, dx)   # writes dx/dt into dx (blocks with states only)

``t`` is the time [s], ``x`` the block's states, ``u`` its inputs, ``p`` its packed
parameters (one float vector, built once when the block is built) and ``w`` a small
scratch vector: ``output`` is always called before ``update`` at the same (t, x, u),
and may leave there what ``update`` needs (the controller leaves its sliding
variable s), so nothing is computed twice.

:func:`kernel_system` wraps a kernel into the block's ``ct.nlsys``, so the block
diagram runs exactly the arithmetic that the compiled loop
(:mod:`auvblocks.sim.compiled`) runs from the same kernels. The compiled loop
finds a block's kernel in the ``kernel`` attribute of its system.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import control as ct
import numpy as np
from numpy.typing import NDArray

__all__ = ["BlockKernel", "kernel_system", "Kind"]


class Kind:
    """Kind codes of the blocks that have kernels (the compiled loop dispatches on them)."""

    PYTHON_SOURCE = 0  #: a source block without a kernel, evaluated in Python
    REFERENCE = 1
    FAULTS = 2
    DETECTOR = 3
    CONTROLLER = 4
    ALLOCATION = 5
    ACTUATOR = 6
    REMOVED_ACTUATOR = 7
    ACTUATOR_MAP = 8
    PLANT = 9
    MAIN_THRUSTER = 10


@dataclass(frozen=True, eq=False)
class BlockKernel:
    """A block's compiled description.

    Attributes
    ----------
    kind : int
        One of the :class:`Kind` codes.
    params : (n,) float array
        The block's packed parameters (read-only), in the layout its kernel reads.
    output : callable
        ``output(t, x, u, p, w, y)``, a numba function.
    update : callable or None
        ``update(t, x, u, p, w, dx)``, a numba function; None for static blocks.
    nwork : int
        Length of the scratch vector ``w``.
    feedthrough : bool or tuple of int
        Which inputs the outputs depend on: True (all), False (none: time and
        states only) or the indices of those inputs.
    """

    kind: int
    params: NDArray[np.float64]
    output: Callable
    update: Callable | None = None
    nwork: int = 0
    feedthrough: bool | tuple[int, ...] = True

    def feeds_through(self, j: int) -> bool:
        """Whether input ``j`` reaches the outputs directly.

        Parameters
        ----------
        j : int
            Input index.

        Returns
        -------
        bool
        """
        if isinstance(self.feedthrough, bool):
            return self.feedthrough
        return j in self.feedthrough


def _floats(values) -> NDArray[np.float64]:
    return np.ascontiguousarray(values, dtype=float).reshape(-1)


def kernel_system(
    kernel: BlockKernel,
    *,
    inputs: Sequence[str],
    outputs: Sequence[str],
    states: Sequence[str] = (),
    name: str,
) -> ct.NonlinearIOSystem:
    """The ``ct.nlsys`` of a block whose arithmetic is ``kernel``.

    Parameters
    ----------
    kernel : BlockKernel
        The block's kernel and packed parameters.
    inputs, outputs, states : sequence of str
        Signal and state names, in the order the kernel reads and writes them.
    name : str
        The block's name in the diagram.

    Returns
    -------
    ct.NonlinearIOSystem
        With the attribute ``kernel`` (the :class:`BlockKernel`).
    """
    p = np.array(kernel.params, dtype=float).reshape(-1)
    p.setflags(write=False)
    kernel = BlockKernel(
        kernel.kind, p, kernel.output, kernel.update, kernel.nwork, kernel.feedthrough
    )
    ny, nx, nw = len(outputs), len(states), kernel.nwork
    out, upd = kernel.output, kernel.update

    def outfcn(t, x, u, params):
        y = np.empty(ny)
        out(float(t), _floats(x), _floats(u), p, np.zeros(nw), y)
        return y

    updfcn = None
    if nx:

        def updfcn(t, x, u, params):
            x, u, w = _floats(x), _floats(u), np.zeros(nw)
            out(float(t), x, u, p, w, np.empty(ny))
            dx = np.empty(nx)
            upd(float(t), x, u, p, w, dx)
            return dx

    sizes = {"states": list(states)} if nx else {}
    sys = ct.nlsys(
        updfcn,
        outfcn,
        inputs=list(inputs) if inputs else 0,
        outputs=list(outputs),
        name=name,
        **sizes,
    )
    sys.kernel = kernel
    return sys
