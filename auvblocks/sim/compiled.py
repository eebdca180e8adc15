"""The compiled closed loop, derived from a diagram's own wiring.

:func:`compile_loop` takes any ``ct.InterconnectedSystem`` whose blocks carry
kernels (every block factory of :mod:`auvblocks.blocks` attaches one; see
:mod:`auvblocks.blocks._kernel`) and turns python-control's connection maps
(``connect_map``, ``input_map``, ``output_map``) and offsets into a small
integer program: the blocks in an order where every block's feed-through inputs
are computed before it, and for every block input the signals that sum into it.
One compiled evaluator (:func:`loop_eval`) runs that program: it gathers each
block's inputs, calls the block's output kernel, then every update kernel. So
the compiled loop has no wiring of its own: a re-wired diagram, a cut loop
(:func:`auvblocks.sim.diagram.break_loop`) or a new option compiles the same way,
and it runs exactly the kernels the diagram's blocks run.

Source blocks without a kernel (a user's :class:`auvblocks.blocks.reference.Trajectory`
subclass) are evaluated in Python before each call; blocks with inputs or
states must have a kernel.

The result of :func:`compiled_closed_loop` is an ordinary ``ct.nlsys`` with the
diagram's inputs, outputs and state names, so ``ct.linearize``,
``ct.input_output_response`` and ``ct.interconnect`` work on it; its
:class:`CompiledLoop` (attribute ``compiled``) is what :func:`auvblocks.simulate`
integrates.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Iterable
from typing import Any

import control as ct
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..blocks._kernel import Kind
from ..blocks.actuators import actuator_block_output, actuator_block_update, removed_actuator_output
from ..blocks.allocation import actuator_map_output, allocation_output
from ..blocks.controllers import controller_output, controller_update
from ..blocks.faults import detector_output, schedule_output
from ..blocks.main_thruster import main_thruster_output, main_thruster_update
from ..blocks.plant import plant_output, plant_update
from ..blocks.reference import reference_output
from ..exceptions import ParameterError, SignalError, SingularityError
from ..model import kernels as _k
from ..model.gnc import PITCH_SINGULARITY_TOL
from ..model.signals import DELTA
from .diagram import checked_interconnect, diagram_blocks, diagram_outputs, loop_options
from .options import LoopOptions

__all__ = [
    "CompiledLoop",
    "compile_blocks",
    "compile_loop",
    "compiled_closed_loop",
    "loop_eval",
    "loop_outputs",
    "mode_events",
    "mode_flip",
    "set_modes_from_state",
]


# --------------------------------------------------------------------------- evaluator
# The program is one int64 vector: a header of 9 offsets, then the sections
#   order (nb), kind (nb), x_off (nb+1), u_off (nb+1), y_off (nb+1), p_off (nb+1),
#   w_off (nb+1), in_ptr (nu+1), in_src (nnz), out_ptr (ny+1), out_src (nnz_out)
# and the matching float vector holds the parameters P then in_gain and out_gain.
_NHEAD = 16

# the kind codes as module constants (numba freezes them into the evaluator)
_PYTHON_SOURCE = Kind.PYTHON_SOURCE
_REFERENCE = Kind.REFERENCE
_FAULTS = Kind.FAULTS
_DETECTOR = Kind.DETECTOR
_CONTROLLER = Kind.CONTROLLER
_ALLOCATION = Kind.ALLOCATION
_ACTUATOR = Kind.ACTUATOR
_REMOVED_ACTUATOR = Kind.REMOVED_ACTUATOR
_ACTUATOR_MAP = Kind.ACTUATOR_MAP
_PLANT = Kind.PLANT
_MAIN_THRUSTER = Kind.MAIN_THRUSTER


@_k.jit
def _output(kind, t, x, u, p, w, y):
    if kind == _REFERENCE:
        reference_output(t, x, u, p, w, y)
    elif kind == _FAULTS:
        schedule_output(t, x, u, p, w, y)
    elif kind == _DETECTOR:
        detector_output(t, x, u, p, w, y)
    elif kind == _CONTROLLER:
        controller_output(t, x, u, p, w, y)
    elif kind == _ALLOCATION:
        allocation_output(t, x, u, p, w, y)
    elif kind == _ACTUATOR:
        actuator_block_output(t, x, u, p, w, y)
    elif kind == _REMOVED_ACTUATOR:
        removed_actuator_output(t, x, u, p, w, y)
    elif kind == _ACTUATOR_MAP:
        actuator_map_output(t, x, u, p, w, y)
    elif kind == _PLANT:
        plant_output(t, x, u, p, w, y)
    elif kind == _MAIN_THRUSTER:
        main_thruster_output(t, x, u, p, w, y)


@_k.jit
def _update(kind, t, x, u, p, w, dx):
    if kind == _CONTROLLER:
        controller_update(t, x, u, p, w, dx)
    elif kind == _ACTUATOR:
        actuator_block_update(t, x, u, p, w, dx)
    elif kind == _PLANT:
        plant_update(t, x, u, p, w, dx)
    elif kind == _MAIN_THRUSTER:
        main_thruster_update(t, x, u, p, w, dx)


@_k.jit
def _gather(j0, j1, ptr, src, gain, goff, wk, ubase):
    for j in range(j0, j1):
        acc = 0.0
        for k in range(ptr[j], ptr[j + 1]):
            acc += gain[goff + k] * wk[src[k]]
        wk[ubase + j] = acc


@_k.jit
def loop_eval(
    t: float,
    x: NDArray[np.float64],
    ext: NDArray[np.float64],
    prog: NDArray[np.int64],
    fdata: NDArray[np.float64],
    wk: NDArray[np.float64],
    scr: NDArray[np.float64],
    dx: NDArray[np.float64],
    y: NDArray[np.float64],
) -> None:
    """One evaluation of a compiled loop: dx/dt into ``dx`` and, if ``y`` has entries,
    the loop's outputs into ``y``.

    Parameters
    ----------
    t : float
        Time [s].
    x : (nstates,) array
        State.
    ext : (ninputs,) array
        The loop's external inputs.
    prog : int64 array
        A :class:`CompiledLoop`'s ``program``.
    fdata : array
        Its float ``data``.
    wk, scr : array
        Its ``work`` and ``scratch`` vectors, the slots of Python-evaluated sources already
        filled; overwritten.
    dx : (nstates,) or (0,) array
        Filled with dx/dt, unless empty: then the update kernels are skipped (the
        outputs need only the output kernels).
    y : (noutputs,) or (0,) array
        Filled with the loop's outputs, unless empty.
    """
    nb, nsig, next_, nu = prog[0], prog[1], prog[2], prog[3]
    h = _k.sub(prog, 4, _NHEAD)
    order = _k.sub(prog, h[0], h[0] + nb)
    kind = _k.sub(prog, h[1], h[1] + nb)
    xo = _k.sub(prog, h[2], h[2] + nb + 1)
    uo = _k.sub(prog, h[3], h[3] + nb + 1)
    yo = _k.sub(prog, h[4], h[4] + nb + 1)
    po = _k.sub(prog, h[5], h[5] + nb + 1)
    wo = _k.sub(prog, h[6], h[6] + nb + 1)
    in_ptr = _k.sub(prog, h[7], h[7] + nu + 1)
    in_src = _k.sub(prog, h[8], h[9])
    out_ptr = _k.sub(prog, h[9], h[10])
    out_src = _k.sub(prog, h[10], h[11])
    gin = prog[h[11] + 1]
    gout = gin + in_ptr[nu]
    ubase = nsig + next_
    for e in range(next_):
        wk[nsig + e] = ext[e]
    for i in range(nb):
        b = order[i]
        if kind[b] == _PYTHON_SOURCE:
            continue
        _gather(uo[b], uo[b + 1], in_ptr, in_src, fdata, gin, wk, ubase)
        _output(
            kind[b],
            t,
            _k.sub(x, xo[b], xo[b + 1]),
            _k.sub(wk, ubase + uo[b], ubase + uo[b + 1]),
            _k.sub(fdata, po[b], po[b + 1]),
            _k.sub(scr, wo[b], wo[b + 1]),
            _k.sub(wk, yo[b], yo[b + 1]),
        )
    # inputs of blocks without feed-through were gathered before their sources ran (and a
    # diagram output may name a block input)
    _gather(0, nu, in_ptr, in_src, fdata, gin, wk, ubase)
    for b in range(nb):
        if dx.shape[0] > 0 and xo[b + 1] > xo[b]:
            _update(
                kind[b],
                t,
                _k.sub(x, xo[b], xo[b + 1]),
                _k.sub(wk, ubase + uo[b], ubase + uo[b + 1]),
                _k.sub(fdata, po[b], po[b + 1]),
                _k.sub(scr, wo[b], wo[b + 1]),
                _k.sub(dx, xo[b], xo[b + 1]),
            )
    if y.shape[0] > 0:
        for i in range(y.shape[0]):
            acc = 0.0
            for k in range(out_ptr[i], out_ptr[i + 1]):
                acc += fdata[gout + k] * wk[out_src[k]]
            y[i] = acc


@_k.jit
def loop_outputs(
    T: NDArray[np.float64],
    X: NDArray[np.float64],
    EXT: NDArray[np.float64],
    PY: NDArray[np.float64],
    py_slots: NDArray[np.int64],
    prog: NDArray[np.int64],
    fdata: NDArray[np.float64],
    wk: NDArray[np.float64],
    scr: NDArray[np.float64],
) -> NDArray[np.float64]:
    """The loop's outputs at many samples (columns of ``X``, ``EXT``), in one call.

    Parameters
    ----------
    T : (n,) array
        Times [s].
    X : (nstates, n) array
        States.
    EXT : (ninputs, n) array
        External inputs.
    PY : (len(py_slots), n) array
        The Python-evaluated sources' outputs at each sample.
    py_slots : int64 array
        The work slots that ``PY``'s rows go into.
    prog, fdata, wk, scr : array
        The loop's program, data, work and scratch vectors, as for :func:`loop_eval`.

    Returns
    -------
    (noutputs, n) array
    """
    n = T.shape[0]
    nx = X.shape[0]
    ny = prog[prog[_NHEAD - 1] + 2]
    Y = np.empty((ny, n))
    dx = np.empty(0)  # outputs only: no update pass
    y = np.empty(ny)
    # contiguous copies of the columns: loop_eval (and every kernel under it) then has
    # the one specialisation that rhs uses, instead of a second one for strided arrays
    x = np.empty(nx)
    ext = np.empty(EXT.shape[0])
    for k in range(n):
        for j in range(py_slots.shape[0]):
            wk[py_slots[j]] = PY[j, k]
        x[:] = X[:, k]
        ext[:] = EXT[:, k]
        loop_eval(T[k], x, ext, prog, fdata, wk, scr, dx, y)
        Y[:, k] = y
    return Y


# --------------------------------------------------------------------------- modes
# The actuator-limit modes (auvblocks.blocks.actuators): a mode table has one row
# [x_off, w_off, p_off] per "filter_then_saturate" actuator block (kind ACTUATOR), read
# from the program; the block's state xi is x[x_off], its mode scr[w_off], its modes-on
# flag scr[w_off + 1], its limit fdata[p_off]. Two event functions per row, both rising
# through 0 at a switch (the rising-only convention of auvblocks.sim.integrate):
#   mode 0 : g[2i] = xi - lim (reaches +lim),  g[2i+1] = -lim - xi (reaches -lim)
#   mode +1: g[2i] = lim - xi (back inside),   g[2i+1] = -1 (off)
#   mode -1: g[2i] = -1 (off),                 g[2i+1] = xi + lim (back inside)
# An integrator stops just past a crossing, so the new mode's function is <= 0 there.


@_k.jit
def mode_events(
    x: NDArray[np.float64],
    scr: NDArray[np.float64],
    fdata: NDArray[np.float64],
    acts: NDArray[np.int64],
    g: NDArray[np.float64],
) -> None:
    """The mode-switch functions of the actuators in ``acts`` into ``g`` (2 per row).

    Parameters
    ----------
    x : (nstates,) array
        State.
    scr : array
        The loop's scratch (holds each actuator's mode).
    fdata : array
        The loop's parameters (each actuator's limit).
    acts : (k, 3) int array
        :attr:`CompiledLoop.mode_table`.
    g : (2 k,) array
        Output: event functions, rising through 0 at a switch.
    """
    for i in range(acts.shape[0]):
        xi = x[acts[i, 0]]
        m = scr[acts[i, 1]]
        lim = fdata[acts[i, 2]]
        if m == 0.0:
            g[2 * i] = xi - lim
            g[2 * i + 1] = -lim - xi
        elif m > 0.0:
            g[2 * i] = lim - xi
            g[2 * i + 1] = -1.0
        else:
            g[2 * i] = -1.0
            g[2 * i + 1] = xi + lim


@_k.jit
def mode_flip(k: int, scr: NDArray[np.float64], acts: NDArray[np.int64]) -> None:
    """Event ``k`` of :func:`mode_events` happened: switch that actuator's mode.

    Parameters
    ----------
    k : int
        Event number.
    scr : array
        The loop's scratch (modes), updated.
    acts : (k, 3) int array
        :attr:`CompiledLoop.mode_table`.
    """
    wo = acts[k // 2, 1]
    if scr[wo] == 0.0:
        scr[wo] = 1.0 if k % 2 == 0 else -1.0
    else:
        scr[wo] = 0.0


@_k.jit
def set_modes_from_state(
    x: NDArray[np.float64],
    scr: NDArray[np.float64],
    fdata: NDArray[np.float64],
    acts: NDArray[np.int64],
) -> None:
    """Switch the modes on, each set from its filter state (inside, or at which limit).

    Parameters
    ----------
    x : (nstates,) array
        State.
    scr : array
        The loop's scratch, updated.
    fdata : array
        The loop's parameters (limits).
    acts : (k, 3) int array
        :attr:`CompiledLoop.mode_table`.
    """
    for i in range(acts.shape[0]):
        xi = x[acts[i, 0]]
        lim = fdata[acts[i, 2]]
        wo = acts[i, 1]
        scr[wo] = 0.0 if abs(xi) < lim else math.copysign(1.0, xi)
        scr[wo + 1] = 1.0


def _mode_table(prog: NDArray[np.int64], fdata: NDArray[np.float64]) -> NDArray[np.int64]:
    """Rows [x_off, w_off, p_off] of the "filter_then_saturate" actuator blocks."""
    nb = int(prog[0])
    h = prog[4:_NHEAD]
    kind = prog[h[1] : h[1] + nb]
    xo = prog[h[2] : h[2] + nb + 1]
    po = prog[h[5] : h[5] + nb + 1]
    wo = prog[h[6] : h[6] + nb + 1]
    rows = [
        (xo[b], wo[b], po[b])
        for b in range(nb)
        if kind[b] == _ACTUATOR and wo[b + 1] - wo[b] >= 2 and fdata[po[b] + 3] > 0.5
    ]
    return np.array(rows, dtype=np.int64).reshape(-1, 3)


# --------------------------------------------------------------------------- program
def _topological_order(blocks, feeds) -> list[int]:
    """Blocks ordered so that each block comes after the blocks that feed its outputs."""
    order, placed = [], set()
    pending = list(range(len(blocks)))
    while pending:
        progress = False
        for b in list(pending):
            if feeds[b] <= placed:
                order.append(b)
                placed.add(b)
                pending.remove(b)
                progress = True
        if not progress:
            names = [blocks[b].name for b in pending]
            raise SignalError(f"algebraic loop through blocks {names}: cannot be compiled")
    return order


def _csr(rows) -> tuple[list[int], list[int], list[float]]:
    ptr, src, gain = [0], [], []
    for entries in rows:
        for s, g in entries:
            src.append(s)
            gain.append(g)
        ptr.append(len(src))
    return ptr, src, gain


class CompiledLoop:
    """A diagram compiled into one program for :func:`loop_eval`.

    Parameters
    ----------
    diagram : ct.InterconnectedSystem
        Any interconnect of blocks that carry kernels (and Python-only sources).

    Attributes
    ----------
    state_labels, input_labels, output_labels : tuple of str
        Those of ``diagram``.
    program : (n,) int64 array
        The wiring, block kinds and offsets.
    data : (m,) float array
        The blocks' packed parameters and the connection gains.
    work, scratch : float array
        Work vectors of :func:`loop_eval` (signals and inputs; the blocks' scratch).
    mode_table : (k, 3) int64 array
        One row [state offset, scratch offset, parameter offset] per
        "filter_then_saturate" actuator block: what :func:`mode_events`,
        :func:`mode_flip` and :func:`set_modes_from_state` read.
    """

    def __init__(self, diagram: ct.InterconnectedSystem):
        blocks = getattr(diagram, "syslist", None)
        if blocks is None:
            raise ParameterError(
                f"diagram must be a ct.InterconnectedSystem, got {type(diagram).__name__}"
            )
        self.diagram_name = diagram.name
        self.state_labels = tuple(diagram.state_labels)
        self.input_labels = tuple(diagram.input_labels)
        self.output_labels = tuple(diagram.output_labels)
        nb = len(blocks)
        kinds, params, nwork, python_sources = [], [], [], []
        for b, blk in enumerate(blocks):
            kern = getattr(blk, "kernel", None)
            if kern is None:
                if blk.ninputs or blk.nstates:
                    raise ParameterError(
                        f"block {blk.name!r} has no compiled kernel; simulate this diagram "
                        "with path='diagram'"
                    )
                python_sources.append(b)
                kinds.append(_PYTHON_SOURCE)
                params.append(np.empty(0))
                nwork.append(0)
            else:
                kinds.append(kern.kind)
                params.append(np.asarray(kern.params, dtype=float))
                nwork.append(kern.nwork)
        nsig = int(sum(blk.noutputs for blk in blocks))
        nu = int(sum(blk.ninputs for blk in blocks))
        next_ = diagram.ninputs
        y_off = np.r_[0, np.cumsum([blk.noutputs for blk in blocks])].astype(int)
        u_off = np.r_[0, np.cumsum([blk.ninputs for blk in blocks])].astype(int)
        x_off = np.r_[0, np.cumsum([blk.nstates for blk in blocks])].astype(int)
        w_off = np.r_[0, np.cumsum(nwork)].astype(int)
        p_off = np.r_[0, np.cumsum([p.size for p in params])].astype(int)
        owner_y = np.repeat(np.arange(nb), [blk.noutputs for blk in blocks])
        cmap, imap, omap = diagram.connect_map, diagram.input_map, diagram.output_map
        in_rows, feeds = [], [set() for _ in range(nb)]
        owner_u = np.repeat(np.arange(nb), [blk.ninputs for blk in blocks])
        for j in range(nu):
            row = [(int(k), float(cmap[j, k])) for k in np.flatnonzero(cmap[j])]
            row += [(nsig + int(e), float(imap[j, e])) for e in np.flatnonzero(imap[j])]
            b = int(owner_u[j])
            kern = getattr(blocks[b], "kernel", None)
            if kern is not None and kern.feeds_through(j - int(u_off[b])):
                feeds[b].update(int(owner_y[k]) for k in np.flatnonzero(cmap[j]))
            in_rows.append(row)
        out_rows = []
        for i in range(diagram.noutputs):
            row = []
            for c in np.flatnonzero(omap[i]):
                slot = int(c) if c < nsig else nsig + next_ + int(c - nsig)
                row.append((slot, float(omap[i, c])))
            out_rows.append(row)
        order = _topological_order(blocks, feeds)
        in_ptr, in_src, in_gain = _csr(in_rows)
        out_ptr, out_src, out_gain = _csr(out_rows)
        sections = [
            order,
            kinds,
            x_off,
            u_off,
            y_off,
            p_off,
            w_off,
            in_ptr,
            in_src,
            out_ptr,
            out_src,
        ]
        head = np.zeros(_NHEAD, dtype=np.int64)
        head[0:4] = nb, nsig, next_, nu
        body, pos = [], _NHEAD
        for s, sec in enumerate(sections):
            head[4 + s] = pos
            body.append(np.asarray(sec, dtype=np.int64))
            pos += len(sec)
        head[4 + 11] = pos
        tail = np.array([p_off[-1], p_off[-1], diagram.noutputs], dtype=np.int64)
        self.program = np.concatenate([head, *body, tail])
        self.program.setflags(write=False)
        self._gains = np.array([*in_gain, *out_gain], dtype=float)
        self._gains.setflags(write=False)
        self._python_index = tuple(python_sources)
        self._y_off = y_off
        self._y_off.setflags(write=False)
        self._bind(blocks)

    def _bind(self, blocks: list[ct.InputOutputSystem]) -> None:
        """Take the parameters, work sizes and Python sources from ``blocks`` (wired as the
        program says)."""
        params = [
            np.empty(0) if getattr(blk, "kernel", None) is None else blk.kernel.params
            for blk in blocks
        ]
        self.data = np.concatenate([*params, self._gains]).astype(float)
        self.data.setflags(write=False)
        nb = int(self.program[0])
        h = self.program[4:_NHEAD]
        xo = self.program[h[2] : h[2] + nb + 1]
        wo = self.program[h[6] : h[6] + nb + 1]
        nsig, next_, nu = (int(v) for v in self.program[1:4])
        self.nstates = int(xo[-1])
        self.noutputs = len(self.output_labels)
        self._python_sources = [
            (blocks[b], int(self._y_off[b]), blocks[b].noutputs) for b in self._python_index
        ]
        self.python_slots = np.array(
            [y0 + i for _, y0, n in self._python_sources for i in range(n)], dtype=np.int64
        )
        self.work = np.zeros(nsig + next_ + nu)
        self.scratch = np.zeros(int(wo[-1]))
        self._no_y = np.empty(0)
        self.has_python_sources = bool(self._python_index)
        self.mode_table = _mode_table(self.program, self.data)
        self.mode_table.setflags(write=False)
        labels = list(self.state_labels)
        self.theta_index = labels.index("plant_theta") if "plant_theta" in labels else None

    def rebound(self, blocks: list[ct.InputOutputSystem], name: str) -> CompiledLoop:
        """The same wiring on other blocks of the same structure (see :func:`compile_blocks`).

        Parameters
        ----------
        blocks : list of ct.InputOutputSystem
            Blocks with the names, signals, states, kernel kinds and parameter sizes of
            the ones this loop was compiled from, in the same order.
        name : str
            The new loop's name.

        Returns
        -------
        CompiledLoop
        """
        new = object.__new__(CompiledLoop)
        new.__dict__.update(self.__dict__)
        new.diagram_name = name
        new._bind(list(blocks))
        return new

    # ------------------------------------------------------------------ evaluation
    def python_source_values(self, t: float) -> NDArray[np.float64]:
        """Outputs of the Python-evaluated sources at time t, in slot order.

        Parameters
        ----------
        t : float
            Time [s].

        Returns
        -------
        (k,) array
        """
        vals = [
            np.asarray(blk.output(t, [], []), dtype=float).reshape(-1)
            for blk, _, _ in self._python_sources
        ]
        return np.concatenate(vals) if vals else np.empty(0)

    def _check_pitch(self, t: float, x) -> None:
        i = self.theta_index
        if i is not None and abs(math.cos(x[i])) < PITCH_SINGULARITY_TOL:
            raise SingularityError(
                f"block 'plant' at t = {t:.9g} s: zyx Euler kinematics are singular at "
                f"theta = {math.degrees(x[i]):.6g} deg"
            )

    def _fill_sources(self, t: float) -> None:
        if self.has_python_sources:
            self.work[self.python_slots] = self.python_source_values(t)

    def rhs(self, t: float, x: ArrayLike, u: ArrayLike) -> NDArray[np.float64]:
        """dx/dt at time t.

        Parameters
        ----------
        t : float
            Time [s].
        x : (nstates,) array
            State.
        u : (ninputs,) array
            External inputs.

        Returns
        -------
        (nstates,) array
        """
        self._check_pitch(t, x)
        self._fill_sources(t)
        dx = np.empty(self.nstates)
        loop_eval(
            float(t),
            np.asarray(x, dtype=float),
            np.asarray(u, dtype=float),
            self.program,
            self.data,
            self.work,
            self.scratch,
            dx,
            self._no_y,
        )
        return dx

    def rhs_function(
        self,
        b: float | None = None,
        disturbance: Callable[[float], ArrayLike] | None = None,
    ) -> Callable[[float, NDArray[np.float64]], NDArray[np.float64]]:
        """A fast ``f(t, x)`` for an integrator, with the external inputs from
        ``disturbance(t)`` (zero if None), reading its sources' left limit at ``b``.

        Parameters
        ----------
        b : float, optional
            End of the segment: at t >= b the sources are read just before b.
        disturbance : callable, optional
            ``disturbance(t) -> (ninputs,)``.

        Returns
        -------
        callable
        """
        prog, data, wk, scr, no_y = self.program, self.data, self.work, self.scratch, self._no_y
        n, fill = self.nstates, self._fill_sources
        zero = np.zeros(len(self.input_labels))
        b_minus = np.inf if b is None else float(np.nextafter(b, -np.inf))
        bb = np.inf if b is None else float(b)

        def f(t, x):
            ts = t if t < bb else b_minus
            fill(ts)
            dx = np.empty(n)
            ext = zero if disturbance is None else disturbance(t)
            loop_eval(ts, x, ext, prog, data, wk, scr, dx, no_y)
            return dx

        return f

    def output(self, t: float, x: ArrayLike, u: ArrayLike) -> NDArray[np.float64]:
        """The loop's outputs at time t.

        Parameters
        ----------
        t : float
            Time [s].
        x : (nstates,) array
            State.
        u : (ninputs,) array
            External inputs.

        Returns
        -------
        (noutputs,) array
        """
        self._fill_sources(t)
        y = np.empty(self.noutputs)
        loop_eval(
            float(t),
            np.asarray(x, dtype=float),
            np.asarray(u, dtype=float),
            self.program,
            self.data,
            self.work,
            self.scratch,
            np.empty(self.nstates),
            y,
        )
        return y

    def outputs(self, t: ArrayLike, X: ArrayLike, U: ArrayLike) -> NDArray[np.float64]:
        """The outputs at many samples, in one compiled loop.

        Parameters
        ----------
        t : (n,) array
            Times at which the sources are read [s].
        X : (nstates, n) array
            States.
        U : (ninputs, n) array
            External inputs.

        Returns
        -------
        (noutputs, n) array
        """
        t = np.ascontiguousarray(t, dtype=float)
        if self.has_python_sources:
            PY = np.stack([self.python_source_values(float(tk)) for tk in t], axis=1)
        else:
            PY = np.empty((0, t.size))
        return loop_outputs(
            t,
            np.ascontiguousarray(X, dtype=float),
            np.ascontiguousarray(U, dtype=float),
            PY,
            self.python_slots,
            self.program,
            self.data,
            self.work,
            self.scratch,
        )

    def system(self, name: str | None = None) -> ct.NonlinearIOSystem:
        """This loop as a ``ct.nlsys`` with the diagram's names.

        Parameters
        ----------
        name : str, optional
            System name; default the diagram's.

        Returns
        -------
        ct.NonlinearIOSystem
            With the attribute ``compiled`` (this object).
        """

        def updfcn(t, x, u, params):
            return self.rhs(t, x, u)

        def outfcn(t, x, u, params):
            return self.output(t, x, u)

        sys = ct.nlsys(
            updfcn,
            outfcn,
            inputs=list(self.input_labels),
            outputs=list(self.output_labels),
            states=list(self.state_labels),
            name=name or self.diagram_name,
        )
        sys.compiled = self
        return sys


def compile_loop(
    diagram: ct.InterconnectedSystem, *, name: str | None = None
) -> ct.NonlinearIOSystem:
    """Compile a diagram into one ``ct.nlsys`` that runs its blocks' kernels.

    Parameters
    ----------
    diagram : ct.InterconnectedSystem
        A diagram of blocks with kernels, e.g. :func:`auvblocks.closed_loop`'s, a
        re-wired one, or :func:`auvblocks.sim.diagram.break_loop`'s.
    name : str, optional
        System name; default the diagram's.

    Returns
    -------
    ct.NonlinearIOSystem
        Same inputs, outputs and states (names and order) as ``diagram``;
        attribute ``compiled``: the :class:`CompiledLoop`.
    """
    return CompiledLoop(diagram).system(name)


#: wiring already compiled, by structure (see :func:`compile_blocks`): templates that are
#: never handed out (every caller gets a rebound copy); bounded, oldest dropped first
_WIRING: dict[tuple, CompiledLoop] = {}
_WIRING_MAX = 64
_WIRING_LOCK = threading.Lock()


def _structure(blocks, inputs, outputs) -> tuple:
    """What a diagram's wiring depends on: every block's name, signals, states and
    kernel layout, and the diagram's inputs and outputs (connection is by name)."""
    parts = []
    for blk in blocks:
        kern = getattr(blk, "kernel", None)
        layout = None
        if kern is not None:
            ft = kern.feedthrough
            ft = tuple(ft) if isinstance(ft, (list, tuple, np.ndarray)) else ft
            layout = (int(kern.kind), int(np.size(kern.params)), int(kern.nwork), ft)
        parts.append(
            (
                blk.name,
                tuple(blk.input_labels),
                tuple(blk.output_labels),
                tuple(blk.state_labels),
                layout,
            )
        )
    # python-control names the diagram's states <block><delimiter><state> from its config
    delimiter = ct.config.defaults.get("iosys.state_name_delim")
    return tuple(parts), tuple(inputs), tuple(outputs), delimiter


def compile_blocks(
    blocks: Iterable[ct.InputOutputSystem],
    *,
    inputs: Iterable[str],
    outputs: Iterable[str],
    name: str = "auv",
) -> ct.NonlinearIOSystem:
    """``compile_loop(checked_interconnect(blocks, ...))``, the wiring reused by structure.

    The first diagram of a structure (block names, signals, states, kernel kinds and
    parameter sizes, the inputs and outputs) is built with
    :func:`auvblocks.sim.diagram.checked_interconnect` and compiled; later blocks of
    the same structure -- other parameters, another fault time, another vehicle --
    reuse that program and bring only their parameters. The result is the same as
    compiling their own diagram (tested), without building it: this is what keeps a
    campaign's per-case set-up short.

    Parameters
    ----------
    blocks : iterable of ct.InputOutputSystem
        The blocks, connected by signal name.
    inputs, outputs : iterable of str
        The diagram's external inputs and outputs.
    name : str
        System name.

    Returns
    -------
    ct.NonlinearIOSystem
        As :func:`compile_loop`.
    """
    blocks, inputs, outputs = list(blocks), list(inputs), list(outputs)
    key = _structure(blocks, inputs, outputs)
    with _WIRING_LOCK:
        template = _WIRING.get(key)
    if template is None:
        diagram = checked_interconnect(blocks, inputs=inputs, outputs=outputs, name=name)
        template = CompiledLoop(diagram)
        with _WIRING_LOCK:
            while len(_WIRING) >= _WIRING_MAX:
                _WIRING.pop(next(iter(_WIRING)), None)
            _WIRING[key] = template
    return template.rebound(blocks, name).system(name)


def compiled_closed_loop(
    options: LoopOptions | None = None, *, name: str = "auv", **fields: Any
) -> ct.NonlinearIOSystem:
    """The closed loop of Figure 5, compiled: ``compile_loop(closed_loop(...))``.

    Parameters
    ----------
    options : LoopOptions, optional
        The loop description (a :class:`auvblocks.Scenario` is one).
    name : str
        System name.
    **fields
        Fields of :class:`LoopOptions` to set or override.

    Returns
    -------
    ct.NonlinearIOSystem
    """
    opts = loop_options(options, **fields)
    return compile_blocks(
        diagram_blocks(opts).values(), inputs=DELTA, outputs=diagram_outputs(opts), name=name
    )
