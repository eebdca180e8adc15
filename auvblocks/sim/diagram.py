"""The Figure 5 block diagram, wired by signal name with ``ct.interconnect``.

::

    reference --eta_d--> controller --tauc--> allocation --u--> actuators --F--> map --tau--> plant
                          ^    ^                 ^ delta         | F, F_dot                  |
                          |    +-----------------|---------------+                           |
                          |                  detector <-- faults (health)                    |
                          +------------------------ eta, nu (ideal sensors) -----------------+
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import control as ct

from ..blocks.actuators import actuator, actuator_estimate, removed_actuator
from ..blocks.allocation import actuator_map, allocation_block
from ..blocks.controllers import model_based_pid, saturation_aware_pid
from ..blocks.detection import ModelBasedDetector, model_based_detector
from ..blocks.disturbance import disturbance_block
from ..blocks.faults import fault_detector, fault_schedule
from ..blocks.main_thruster import main_thruster as main_thruster_block
from ..blocks.plant import fossen_plant
from ..blocks.reference import reference_block
from ..blocks.sampling import Sampling, sampled
from ..blocks.sensors import feedback_filter, sensor_blocks
from ..exceptions import ParameterError, SignalError
from ..model.random import stream_key
from ..model.signals import (
    ACTUATOR_TABLE,
    COMMANDS,
    DISTURBANCE,
    DISTURBANCE_TOTAL,
    ETA,
    ETA_D,
    ETA_D_DOT,
    FAULT_STATE,
    HEALTH,
    K_HAT,
    MAIN_THRUST,
    NU,
    OUTPUTS,
    OUTPUTS_HAT,
    RATES,
    RATES_HAT,
    TAU,
    TAUC,
    fault_index,
)
from ..sea.block import DEFAULT_HORIZON, sea_block
from .options import LoopOptions

__all__ = [
    "DIAGRAM_OUTPUTS",
    "LOOP_SIGNALS",
    "diagram_blocks",
    "closed_loop",
    "checked_interconnect",
    "loop_options",
    "diagram_outputs",
    "break_loop",
    "cut_input_name",
    "insert_block",
    "parameter_names",
]

#: Signals at which :func:`break_loop` can cut the diagram: the actuator commands
#: and the heave and pitch controller outputs.
LOOP_SIGNALS = ("u_f", "u_a", "u_y", "tauc_Z", "tauc_M")

#: Outputs of the closed loop, in this order (and ``X_main`` last in flight).
DIAGRAM_OUTPUTS = (
    ETA
    + NU
    + ETA_D
    + ETA_D_DOT
    + TAUC
    + COMMANDS
    + OUTPUTS
    + RATES
    + TAU
    + HEALTH
    + (FAULT_STATE,)
    + K_HAT
)


def loop_options(options: LoopOptions | None = None, **fields: Any) -> LoopOptions:
    """A :class:`LoopOptions` from an options object and/or its fields.

    Parameters
    ----------
    options : LoopOptions, optional
        A description to start from (a :class:`auvblocks.Scenario` is one).
    **fields
        Fields of :class:`LoopOptions` to set or override.

    Returns
    -------
    LoopOptions
    """
    if options is None:
        return LoopOptions(**fields)
    if not isinstance(options, LoopOptions):
        raise ParameterError(f"options must be a LoopOptions, got {options!r}")
    base = options.loop_options()
    if not fields:
        return base
    unknown = sorted(set(fields) - set(LoopOptions.__dataclass_fields__))
    if unknown:
        raise ParameterError(
            f"unknown loop option(s) {unknown}; the options are "
            f"{', '.join(LoopOptions.__dataclass_fields__)}"
        )
    return LoopOptions(
        **{**{k: getattr(base, k) for k in LoopOptions.__dataclass_fields__}, **fields}
    )


def diagram_outputs(options: LoopOptions) -> tuple[str, ...]:
    """The closed loop's outputs for ``options``.

    Parameters
    ----------
    options : LoopOptions
        The loop description.

    Returns
    -------
    tuple of str
        :data:`DIAGRAM_OUTPUTS`, ``X_main`` in flight, with sensors their
        measurements (``z_m``, ``phi_m`` .. ``r_m``, ``u_m`` .. ``w_m``, ``F_f_m`` ..
        ``M_y_m``: :meth:`auvblocks.sensors.SensorSuite.measured`), and ``Delta_total_X ..
        Delta_total_N`` with a declared disturbance.
    """
    out = DIAGRAM_OUTPUTS + ((MAIN_THRUST,) if options.main_thruster is not None else ())
    if options.sensors is not None:
        out += tuple(options.sensors.measured().values())
    return out + (DISTURBANCE_TOTAL if options.disturbance is not None else ())


def diagram_blocks(
    options: LoopOptions | None = None,
    *,
    insert: Mapping[str, ct.InputOutputSystem] | None = None,
    **fields: Any,
) -> dict[str, ct.NonlinearIOSystem]:
    """The blocks of Figure 5, by name, before they are wired.

    Parameters
    ----------
    options : LoopOptions, optional
        The loop description (a :class:`auvblocks.Scenario` is one).
    insert : mapping of str to ct.InputOutputSystem, optional
        Signal -> block to insert on it (:func:`insert_block`: the block reads the
        signal, and the signal's readers read the block's output instead).
    **fields
        Fields of :class:`LoopOptions` (set or override).

    Returns
    -------
    dict of str to ct.NonlinearIOSystem
        Swap or re-wire a block and pass the values to :func:`checked_interconnect`.
    """
    opts = loop_options(options, **fields)
    # the Gauss-Markov current is tabulated over the run: a scenario's horizon
    horizon = float(getattr(options, "duration", None) or DEFAULT_HORIZON)
    vehicle, model, gains = opts.plant_vehicle, opts.controller_vehicle, opts.loop_gains
    failed = fault_index(opts.fault)
    law = model_based_pid if opts.controller == "baseline" else saturation_aware_pid
    blocks = {
        "reference": reference_block(opts.trajectory),
        "controller": law(model, gains, coriolis=opts.coriolis),
        "allocation": allocation_block(model, opts.allocation_method),
    }
    for act in ACTUATOR_TABLE:
        if opts.remove_failed and failed == act.index:
            blocks[act.block] = removed_actuator(act.key)
        else:
            blocks[act.block] = actuator(act.key, vehicle, model=opts.actuator_model)
    loop = opts.main_thruster
    blocks["actuator_map"] = actuator_map(
        vehicle, main_thruster=loop is not None, surface_authority=opts.surface_authority
    )
    if loop is not None:
        blocks["main_thruster"] = main_thruster_block(vehicle, loop)
    blocks["plant"] = fossen_plant(
        vehicle, coriolis=opts.coriolis, restoring=opts.restoring, sea=opts.at_sea
    )
    if opts.at_sea:
        blocks["sea"] = sea_block(
            opts.current, opts.waves, vehicle=vehicle, seed=opts.seed, horizon=horizon
        )
    blocks["faults"] = fault_schedule(opts.schedule)
    if isinstance(opts.detector, ModelBasedDetector):
        blocks["detector"] = model_based_detector(opts.detector)
    else:
        blocks["detector"] = fault_detector(opts.detector)
    if opts.disturbance is not None:
        # between the loop's inputs Delta_* and the plant, which reads their sum with it
        plant = blocks["plant"].copy(name="plant", use_prefix_suffix=False)
        total = dict(zip(DISTURBANCE, DISTURBANCE_TOTAL, strict=True))
        plant.update_names(inputs=[total.get(s, s) for s in plant.input_labels])
        blocks["plant"] = plant
        blocks["disturbance"] = disturbance_block(opts.disturbance)
    if opts.sensors is not None:
        _sensors(blocks, opts)
    if opts.actuator_feedback == "model" and opts.controller == "proposed":
        _estimated_actuator_outputs(blocks, opts)
    if opts.actuator_feedback == "measured" and opts.controller == "proposed":
        _filtered_actuator_outputs(blocks, opts)
    if opts.controller_rate is not None:
        _digital(blocks, opts)
    for signal, block in (insert or {}).items():
        blocks = insert_block(blocks, block, signal=signal)
    return blocks


#: The blocks that run on the vehicle's computer: with sensors they read the measurements.
_COMPUTER = ("controller", "main_thruster")


def _sensors(blocks: dict, opts: LoopOptions) -> None:
    """The suite's sampled sensor blocks; the computer's blocks read their measurements.

    The controller and the surge loop read ``z_m``, ``theta_m``, ``u_m`` ... for every
    channel of eta and nu a sensor measures (the others, ``x`` and ``y`` always, stay
    exact). The thruster feedback ``F_*_m`` is an output of the loop (and what
    ``actuator_feedback="measured"`` filters, :func:`_filtered_actuator_outputs`); the
    law reads F itself otherwise. A model-based detector reads the measurement of every
    signal it uses that the suite measures (velocities, attitude, and the thruster
    feedback ``F_*_m``).
    """
    measured = opts.sensors.measured()
    rename = {sig: m for sig, m in measured.items() if sig in ETA + NU}
    if isinstance(opts.detector, ModelBasedDetector):
        det = opts.detector
        if not det.observer.measurement_noise:  # R from the suite's noise
            det = det.for_sensors(opts.sensors)
        blocks["detector"] = model_based_detector(det, measured=measured)
    for name in _COMPUTER:
        if name in blocks and any(lab in rename for lab in blocks[name].input_labels):
            blk = blocks[name].copy(name=name, use_prefix_suffix=False)
            blk.update_names(inputs=[rename.get(lab, lab) for lab in blk.input_labels])
            blocks[name] = blk
    blocks.update(sensor_blocks(opts.sensors, seed=opts.seed, faults=opts.all_faults))


def _estimated_actuator_outputs(blocks: dict, opts: LoopOptions) -> None:
    """The law reads an on-board actuator model's F_hat, F_dot_hat instead of F, F_dot."""
    for act in ACTUATOR_TABLE:
        blocks[f"{act.block}_hat"] = actuator_estimate(
            act.key, opts.controller_vehicle, model=opts.actuator_model
        )
    _read_estimates(blocks)


def _filtered_actuator_outputs(blocks: dict, opts: LoopOptions) -> None:
    """The law reads the filtered thruster feedback's F_hat, F_dot_hat instead of F, F_dot."""
    blocks["feedback_filter"] = feedback_filter(opts.feedback_bandwidth, opts.feedback_damping)
    _read_estimates(blocks)


def _read_estimates(blocks: dict) -> None:
    """The controller reads F_hat, F_dot_hat where it read F, F_dot."""
    ctrl = blocks["controller"].copy(name="controller", use_prefix_suffix=False)
    rename = dict(zip(OUTPUTS + RATES, OUTPUTS_HAT + RATES_HAT, strict=True))
    ctrl.update_names(inputs=[rename.get(lab, lab) for lab in ctrl.input_labels])
    blocks["controller"] = ctrl


def _digital(blocks: dict, opts: LoopOptions) -> None:
    """The controller, the allocation (and the reference at its own rate) run at ticks."""
    rate, jitter = opts.controller_rate, opts.controller_jitter
    key = stream_key(0 if opts.seed is None else opts.seed, "jitter", "computer")
    quanta = ()
    if opts.dac_bits is not None:
        v = opts.controller_vehicle
        limits = {"thruster": v.F_lim, "surface": v.M_lim}
        quanta = tuple(2.0 * limits[a.kind] / 2.0**opts.dac_bits for a in ACTUATOR_TABLE)
    blocks["controller"] = sampled(blocks["controller"], Sampling(rate, jitter=jitter, key=key))
    if isinstance(opts.detector, ModelBasedDetector):  # on the same computer, same ticks
        blocks["detector"] = sampled(blocks["detector"], Sampling(rate, jitter=jitter, key=key))
    blocks["allocation"] = sampled(
        blocks["allocation"],
        Sampling(rate, delay=opts.controller_delay, jitter=jitter, quanta=quanta, key=key),
    )
    if opts.reference_rate is not None:
        ref = blocks["reference"]
        if getattr(ref, "kernel", None) is None:
            raise ParameterError(
                "reference_rate needs a compiled reference (a built-in trajectory); "
                f"{type(opts.trajectory).__name__} is evaluated in Python"
            )
        blocks["reference"] = sampled(ref, Sampling(opts.reference_rate, jitter=jitter, key=key))


def checked_interconnect(
    blocks: Iterable[ct.InputOutputSystem],
    *,
    inputs: Iterable[str],
    outputs: Iterable[str],
    name: str = "auv",
    **kwargs: Any,
) -> ct.InterconnectedSystem:
    """``ct.interconnect`` by signal name, with unused or unconnected signals as errors.

    python-control only warns when a subsystem input is left unconnected or a
    subsystem output is used nowhere; here that raises :class:`SignalError`
    listing the signals.

    Parameters
    ----------
    blocks : iterable of ct.InputOutputSystem
        The blocks, connected by signal name.
    inputs, outputs : iterable of str
        The external inputs and outputs of the interconnection.
    name : str
        System name.
    **kwargs
        Passed to ``ct.interconnect``.

    Returns
    -------
    ct.InterconnectedSystem

    Raises
    ------
    SignalError
        A block input is left unconnected or a block output is used nowhere.
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sys = ct.interconnect(
            list(blocks), inputs=list(inputs), outputs=list(outputs), name=name, **kwargs
        )
    problems = [
        str(w.message)
        for w in caught
        if "unused" in str(w.message).lower() or "unconnected" in str(w.message).lower()
    ]
    if problems:
        raise SignalError("block diagram has unconnected or unused signals: " + "; ".join(problems))
    for w in caught:  # anything else python-control had to say goes back out unchanged
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    _check_params_on_update(sys)
    return sys


def parameter_names(diagram: ct.InterconnectedSystem) -> tuple[str, ...]:
    """The python-control ``params`` names that ``diagram``'s blocks take.

    A block with a registered kernel takes ``"<block>.<field>"`` for each of its named
    parameter fields (:func:`auvblocks.blocks.registry.fields`) that is not part of its
    structure; a Python block takes the keys of its own ``params``.

    Parameters
    ----------
    diagram : ct.InterconnectedSystem
        A diagram.

    Returns
    -------
    tuple of str
    """
    names = []
    for blk in getattr(diagram, "syslist", ()):
        names += list(getattr(blk, "params", {}) or {})
        bt = getattr(getattr(blk, "kernel", None), "block_type", None)
        if bt is not None and bt.params is not None:
            names += [f"{blk.name}.{f}" for f in bt.params._fields if f not in bt.fixed]
    return tuple(names)


def _check_params_on_update(sys: ct.InterconnectedSystem) -> None:
    """Make python-control's ``params`` of ``sys`` an error where they name nothing.

    python-control pushes one merged ``params`` dict into every block and ignores keys
    that no block reads; here every key must be one of :func:`parameter_names` (checked
    when python-control applies them: ``input_output_response``, ``linearize``,
    ``find_operating_point``, ...). The blocks themselves apply their keys.
    """
    apply = sys._update_params
    known = frozenset(parameter_names(sys))
    fixed = {
        f"{blk.name}.{f}"
        for blk in sys.syslist
        for bt in [getattr(getattr(blk, "kernel", None), "block_type", None)]
        if bt is not None
        for f in bt.fixed
    }

    def update_params(params):
        unknown = sorted(str(k) for k in (params or {}) if k not in known)
        if unknown:
            structural = [k for k in unknown if k in fixed]
            if structural:
                raise ParameterError(
                    f"params {structural} of {sys.name!r} are part of the blocks' structure "
                    "(flags, codes, indices) and cannot be set; build the block with another "
                    "value instead"
                )
            raise ParameterError(
                f"unknown params {unknown} for {sys.name!r}: names are '<block>.<field>'; "
                f"this diagram takes {', '.join(sorted(known))}"
            )
        apply(params)

    sys._update_params = update_params


def insert_block(
    blocks: Mapping[str, ct.InputOutputSystem],
    block: ct.InputOutputSystem,
    *,
    signal: str,
    readers: Iterable[str] | None = None,
) -> dict[str, ct.InputOutputSystem]:
    """``blocks`` with ``block`` inserted on ``signal``, between its maker and its readers.

    ``block`` reads ``signal`` (one of its inputs has that name) and makes one output,
    say ``signal_m``; every reader of ``signal`` (or those named in ``readers``) is
    renamed, by python-control's ``update_names`` on a copy, to read ``signal_m``
    instead. The maker and every other block are unchanged; ``block`` comes last, so
    the states of the other blocks keep their indices.

    Parameters
    ----------
    blocks : mapping of str to ct.InputOutputSystem
        Blocks by name, e.g. :func:`diagram_blocks`'s.
    block : ct.InputOutputSystem
        The block to insert: an input named ``signal`` and exactly one output.
    signal : str
        The signal to insert it on.
    readers : iterable of str, optional
        Names of the blocks that should read ``block``'s output; default every block
        that reads ``signal``.

    Returns
    -------
    dict of str to ct.InputOutputSystem
        For :func:`checked_interconnect` (or :func:`auvblocks.sim.compiled.compile_blocks`).

    Raises
    ------
    SignalError
        ``block`` does not read ``signal`` or has not exactly one output; a reader does
        not read ``signal``; no block reads it.
    ParameterError
        A block of that name is already in ``blocks``.
    """
    if block.name in blocks:
        raise ParameterError(f"a block named {block.name!r} is already in the diagram")
    if signal not in block.input_labels:
        raise SignalError(
            f"block {block.name!r} must read {signal!r} to be inserted on it; its inputs are "
            f"{list(block.input_labels)}"
        )
    if block.noutputs != 1:
        raise SignalError(
            f"block {block.name!r} must make exactly one output to be inserted on "
            f"{signal!r}; it makes {list(block.output_labels)}"
        )
    new = block.output_labels[0]
    readers = (
        [n for n, b in blocks.items() if signal in b.input_labels]
        if readers is None
        else list(readers)
    )
    if not readers:
        raise SignalError(f"no block reads {signal!r}: nothing to insert {block.name!r} into")
    unknown = sorted(set(readers) - set(blocks))
    if unknown:
        raise SignalError(f"readers {unknown} are not blocks of the diagram")
    out = {}
    for name, blk in blocks.items():
        if name in readers:
            if signal not in blk.input_labels:
                raise SignalError(f"block {name!r} does not read {signal!r}")
            blk = blk.copy(name=blk.name, use_prefix_suffix=False)
            blk.update_names(inputs=[new if lab == signal else lab for lab in blk.input_labels])
        out[name] = blk
    out[block.name] = block
    return out


def closed_loop(
    options: LoopOptions | None = None, *, name: str = "auv", **fields: Any
) -> ct.InterconnectedSystem:
    """The closed loop of Figure 5 as one python-control system.

    Parameters
    ----------
    options : LoopOptions, optional
        The loop description (a :class:`auvblocks.Scenario` is one); default the
        paper's loop with the baseline controller and no fault.
    name : str
        Name of the interconnected system.
    **fields
        Fields of :class:`LoopOptions` to set or override: ``controller``,
        ``allocation``, ``actuator_model``, ``fault``, ``fault_time``,
        ``reference``, ``vehicle``, ``gains``, ``coriolis``, ``restoring``,
        ``speed``, ``surge_loop``, ``surface_authority``, ``remove_failed``.

    Returns
    -------
    ct.InterconnectedSystem
        Inputs: the disturbance ``Delta_X .. Delta_N`` [N, N m]. Outputs:
        :data:`DIAGRAM_OUTPUTS` (and ``X_main`` in flight). States:
        ``controller_Delta_hat_*``, ``act_f_xi``, ..., ``plant_*`` (and
        ``main_thruster_surge_int`` in flight).

    Raises
    ------
    ParameterError
        With ``controller_rate`` set: python-control's interconnect cannot run a
        digital controller's ticks (use :func:`auvblocks.sim.compiled.compiled_closed_loop`).
    """
    opts = loop_options(options, **fields)
    if opts.sensors is not None:
        raise ParameterError(
            "sensors: a sensor samples at its own ticks, which run in the compiled loop only "
            "(python-control's interconnect runs every block continuously); use "
            "compiled_closed_loop / Scenario(path='compiled') and auvblocks.simulate"
        )
    if opts.controller_rate is not None:
        raise ParameterError(
            f"controller_rate = {opts.controller_rate:g} Hz: a digital controller's ticks run "
            "in the compiled loop only (python-control's interconnect runs every block "
            "continuously); use compiled_closed_loop / Scenario(path='compiled') and "
            "auvblocks.simulate"
        )
    blocks = diagram_blocks(options, **fields)  # options: a scenario's horizon counts
    return checked_interconnect(
        blocks.values(), inputs=DISTURBANCE, outputs=diagram_outputs(opts), name=name
    )


def cut_input_name(signal: str) -> str:
    """Name of the input that :func:`break_loop` adds where ``signal`` is cut.

    Parameters
    ----------
    signal : str
        A loop signal.

    Returns
    -------
    str
        ``<signal>_in``.
    """
    return f"{signal}_in"


def break_loop(
    diagram: ct.InterconnectedSystem, at: str | Sequence[str], *, name: str | None = None
) -> ct.InterconnectedSystem:
    """The same diagram with the connection at one or more named signals cut.

    Every block that reads ``signal`` reads a new external input
    ``<signal>_in`` instead (see :func:`cut_input_name`); the block that makes
    ``signal`` still makes it, and it stays (or becomes) an output. Everything
    else -- blocks, their order, the states -- is unchanged, so an operating
    point of ``diagram`` is one of the cut diagram with ``<signal>_in`` set to
    the signal's value there.

    Parameters
    ----------
    diagram : ct.InterconnectedSystem
        A diagram built by :func:`closed_loop` (or :func:`checked_interconnect`).
    at : str or sequence of str
        Signals to cut, from :data:`LOOP_SIGNALS`.
    name : str, optional
        System name; default ``<diagram name>_cut``.

    Returns
    -------
    ct.InterconnectedSystem
        Inputs: those of ``diagram`` followed by ``<signal>_in`` for each cut.

    Raises
    ------
    SignalError
        If a name is not in :data:`LOOP_SIGNALS` (the message lists them) or no
        block of ``diagram`` reads it.
    """
    at = (at,) if isinstance(at, str) else tuple(at)
    if not at:
        raise SignalError("at must name at least one signal to cut, got an empty list")
    for sig in at:
        if sig not in LOOP_SIGNALS:
            raise SignalError(
                f"cannot cut the loop at {sig!r}: valid loop signals are {', '.join(LOOP_SIGNALS)}"
            )
    syslist = getattr(diagram, "syslist", None)
    if syslist is None:
        raise SignalError(f"diagram must be an interconnected system, got {type(diagram).__name__}")
    blocks, readers = [], {sig: 0 for sig in at}
    for blk in syslist:
        labels = list(blk.input_labels)
        if any(sig in labels for sig in at):
            for sig in at:
                readers[sig] += sig in labels
            blk = blk.copy(name=blk.name, use_prefix_suffix=False)
            blk.update_names(inputs=[cut_input_name(lab) if lab in at else lab for lab in labels])
        blocks.append(blk)
    unread = [sig for sig, n in readers.items() if n == 0]
    if unread:
        raise SignalError(f"no block of diagram {diagram.name!r} reads {unread}: nothing to cut")
    outputs = list(diagram.output_labels) + [s for s in at if s not in diagram.output_labels]
    inputs = list(diagram.input_labels) + [cut_input_name(s) for s in at]
    return checked_interconnect(
        blocks, inputs=inputs, outputs=outputs, name=name or f"{diagram.name}_cut"
    )
