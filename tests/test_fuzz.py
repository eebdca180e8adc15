"""Fuzzing the public entry points (issue 10).

The property, for every call: either a result whose numbers are all finite, or an
:class:`~auvblocks.AuvblocksError` whose message names the argument (or the time or
signal); never another exception type, never a hang (every simulation is short and
bounded by ``SolverOptions(max_evaluations=..., wall_time_limit=...)``).

Two hypothesis profiles: ``ci`` (the default; derandomised, a few examples per test)
and ``nightly`` (random, many more), chosen by the environment variable
``AUVBLOCKS_FUZZ_PROFILE``::

    AUVBLOCKS_FUZZ_PROFILE=nightly python -m pytest tests/test_fuzz.py
"""

from __future__ import annotations

import dataclasses
import math
import os
import subprocess
import sys
from collections.abc import Callable, Iterable
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from auvblocks import (
    AuvblocksError,
    Gains,
    LoopOptions,
    Scenario,
    SolverOptions,
    Vehicle,
    paper_gains,
    paper_metrics,
    paper_vehicle,
    simulate,
)
from auvblocks.allocation import ALLOCATION_METHODS, allocate
from auvblocks.faults import Bias, Detector, Loss, Slowed, Stuck
from auvblocks.linear import loop_margins, loop_transfer
from auvblocks.sim.simulate import SOLVERS

_COMMON = dict(
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
settings.register_profile("ci", max_examples=10, derandomize=True, database=None, **_COMMON)
settings.register_profile("nightly", max_examples=300, print_blob=True, **_COMMON)
PROFILE = os.environ.get("AUVBLOCKS_FUZZ_PROFILE", "ci")
BASE = settings.get_profile(PROFILE)
#: How many more examples than its ``ci`` count each test runs under ``nightly``.
SCALE = {"ci": 1, "nightly": 10}[PROFILE]


def fuzz(examples: int) -> settings:
    """The settings of one test: ``examples`` under ``ci``, SCALE times more nightly."""
    return settings(BASE, max_examples=examples * SCALE)


# --- strategies -------------------------------------------------------------------------

SPECIAL = [0.0, -0.0, 1e-300, -1e-300, 1e-12, 1e300, -1e300, 1e12, math.nan, math.inf, -math.inf]
WRONG = [None, True, False, "1", "nan", b"1", [1.0], (1.0, 2.0), {}, 1 + 2j, np.array([1.0, 2.0])]

nasty_floats = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from(SPECIAL),
    st.floats(-1e3, 1e3),
)
wrong_types = st.sampled_from(WRONG)
anything = st.one_of(nasty_floats, wrong_types, st.integers(-(10**20), 10**20))


def vectors(n: int) -> st.SearchStrategy:
    """Arrays of length n (mostly), or of a wrong shape, with nasty entries."""
    entries = st.one_of(st.floats(-1e3, 1e3), st.sampled_from(SPECIAL))
    good = st.lists(entries, min_size=n, max_size=n).map(np.array)
    wrong_shape = st.lists(st.floats(-10, 10), min_size=0, max_size=n + 2).map(np.array)
    return st.one_of(good, good, wrong_shape, wrong_types, nasty_floats)


def _finite_numbers(value: Any) -> bool:
    """All the numbers in a result (nested dataclasses, dicts, arrays) are finite."""
    if value is None or isinstance(value, (str, bool)):
        return True
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return all(_finite_numbers(getattr(value, f.name)) for f in dataclasses.fields(value))
    if isinstance(value, dict):
        return all(_finite_numbers(v) for v in value.values())
    if isinstance(value, (list, tuple)):
        return all(_finite_numbers(v) for v in value)
    arr = np.asarray(value)
    if arr.dtype.kind in "fc":
        return bool(np.isfinite(arr).all())
    return True


def outcome(call: Callable[[], Any], names: Iterable[str]) -> Any:
    """Call; return the result, or None after an AuvblocksError naming one of ``names``.

    Any other exception propagates and fails the test.
    """
    try:
        return call()
    except AuvblocksError as exc:
        message = str(exc)
        assert any(name in message for name in names), (
            f"{type(exc).__name__} names none of {sorted(names)}: {message}"
        )
        return None


# --- options and parameters ------------------------------------------------------------

SOLVER_FIELDS = ["method", "rtol", "atol", "max_step", "max_evaluations", "wall_time_limit"]


@fuzz(60)
@given(field=st.sampled_from(SOLVER_FIELDS), value=st.one_of(anything, st.sampled_from(SOLVERS)))
def test_solver_options(field, value):
    opts = outcome(lambda: SolverOptions(**{field: value}), [f"solver.{field}"])
    if opts is not None:
        assert opts.rtol > 0 and 0 < opts.atol and opts.max_step > 0 and opts.max_evaluations >= 1


LOOP_CHOICES = {
    "controller": ["baseline", "proposed"],
    "allocation": [None, *ALLOCATION_METHODS],
    "actuator_model": ["filter_then_saturate", "saturate_then_filter"],
    "fault": [None, "aft", "surface", "front", "none"],
    "coriolis": ["zero", "m2c"],
    "restoring": ["zero", "gvect"],
    "surface_authority": ["constant", "speed_squared"],
    "path": ["compiled", "diagram"],
    "name": ["", "x"],
    "remove_failed": [True, False],
}
LOOP_NUMBERS = ["fault_time", "speed", "duration", "dt"]
OBJECT_FIELDS = ["faults", "detector", "reference", "vehicle", "model_vehicle", "gains", "solver"]


@fuzz(80)
@given(
    cls=st.sampled_from([Scenario, LoopOptions]),
    field=st.sampled_from([*LOOP_CHOICES, *LOOP_NUMBERS, *OBJECT_FIELDS]),
    data=st.data(),
)
def test_loop_description_fields(cls, field, data):
    if cls is LoopOptions and field in ("path", "name", "duration", "dt", "solver"):
        cls = Scenario
    pool = [st.sampled_from(LOOP_CHOICES.get(field, [None])), anything]
    value = data.draw(st.one_of(*pool), label=field)
    names = [field, "solver", "fault", "duration", "samples", "dt"]
    result = outcome(lambda: cls(**{field: value}), names)
    if result is not None:
        assert _finite_numbers(result.fault_time) and _finite_numbers(result.speed)


VEHICLE_SCALARS = ["L_f", "L_a", "F_lim", "M_lim", "W", "B", "surface_ref_speed"]
VEHICLE_ARRAYS = {"M": (6, 6), "D_lin": (6, 6), "D_quad": (6, 6), "r_bg": (3,), "r_bb": (3,)}
GAIN_SCALARS = ["gamma", "k_f", "k_a", "k_y", "lam", "eps"]
GAIN_ARRAYS = ["Kp", "Lambda", "Kd"]


@fuzz(80)
@given(data=st.data())
def test_vehicle_and_gains_fields(data):
    kind = data.draw(st.sampled_from(["vehicle", "gains"]))
    if kind == "vehicle":
        base, cls = paper_vehicle(), "Vehicle"
        fields = VEHICLE_SCALARS + list(VEHICLE_ARRAYS) + ["thruster_tf", "surface_tf"]
    else:
        base, cls = paper_gains(), "Gains"
        fields = GAIN_SCALARS + GAIN_ARRAYS
    field = data.draw(st.sampled_from(fields), label="field")
    if field in VEHICLE_ARRAYS:
        shape = VEHICLE_ARRAYS[field]
        scale = data.draw(st.sampled_from([1.0, 1e-12, 1e12, -1.0, 0.0, math.nan]))
        value = data.draw(
            st.one_of(
                st.just(np.asarray(getattr(base, field)) * scale), vectors(int(np.prod(shape)))
            )
        )
    elif field in GAIN_ARRAYS:
        value = data.draw(vectors(6))
    elif field.endswith("_tf"):
        value = data.draw(st.one_of(st.tuples(nasty_floats, nasty_floats), anything))
    else:
        value = data.draw(anything)
    result = outcome(lambda: dataclasses.replace(base, **{field: value}), [f"{cls}.{field}"])
    if result is not None:
        assert isinstance(result, (Vehicle, Gains)) and _finite_numbers(result)


ACTUATORS = st.one_of(st.sampled_from(["front", "aft", "surface"]), anything)


@fuzz(60)
@given(
    kind=st.sampled_from([Loss, Stuck, Bias, Slowed]),
    actuator=ACTUATORS,
    at=st.one_of(nasty_floats, st.sampled_from([0.0, 5.0, 10.0])),
    number=nasty_floats,
    until=st.one_of(st.none(), nasty_floats),
)
def test_fault_kinds(kind, actuator, at, number, until):
    extra = {Loss: "effectiveness", Stuck: "value", Bias: "offset", Slowed: "factor"}[kind]
    names = ["actuator", "at", "until", extra, kind.__name__]
    outcome(lambda: kind(actuator, at=at, until=until, **{extra: number}), names)


@fuzz(60)
@given(
    delay=nasty_floats,
    threshold=st.one_of(nasty_floats, wrong_types),
    false_alarms=st.one_of(
        st.just(()),
        st.lists(st.tuples(nasty_floats, ACTUATORS), max_size=2).map(tuple),
        wrong_types,
    ),
    misidentify=st.one_of(
        st.just({}), st.just({"aft": "front"}), st.just({"aft": "aft"}), st.just({"x": 1})
    ),
)
def test_detector(delay, threshold, false_alarms, misidentify):
    names = ["delay", "threshold", "false_alarms", "misidentify", "actuator", "Detector"]
    outcome(
        lambda: Detector(
            delay=delay, false_alarms=false_alarms, misidentify=misidentify, threshold=threshold
        ),
        names,
    )


@fuzz(80)
@given(
    tau_c=vectors(2),
    method=st.one_of(st.sampled_from(list(ALLOCATION_METHODS)), wrong_types, st.just("bogus")),
    effectiveness=st.one_of(st.just((1.0, 1.0, 1.0)), st.just((1.0, 0.0, 1.0)), vectors(3)),
    limits=st.one_of(st.none(), vectors(3)),
)
def test_allocate(tau_c, method, effectiveness, limits):
    names = ["tau_c", "method", "effectiveness", "limits"]
    u = outcome(lambda: allocate(tau_c, method, effectiveness=effectiveness, limits=limits), names)
    if u is not None:
        assert np.shape(u) == (3,) and np.isfinite(u).all()


# --- simulation ----------------------------------------------------------------------------


def _disturbances() -> st.SearchStrategy:
    t_bad = st.sampled_from([0.0, 0.5, 1.0, 5.0])
    return st.one_of(
        st.none(),
        vectors(6).map(lambda v: lambda t: v),
        st.tuples(t_bad, st.sampled_from([math.nan, math.inf, 1e300])).map(
            lambda p: lambda t: np.full(6, p[1]) if t >= p[0] else np.zeros(6)
        ),
        st.sampled_from([np.zeros(6), "wind", 1.0]),
        st.just(lambda t: 1 / 0),
    )


@fuzz(20)
@given(
    controller=st.sampled_from(["baseline", "proposed"]),
    fault=st.sampled_from([None, "aft", "surface", "front"]),
    duration=st.sampled_from([2.0, 5.0, 5.01, 7.5, 10.0]),
    edge=st.sampled_from([0.0, 0.01, 5.0, 5.01, 0.5, 1.999999]),
    faults=st.lists(
        st.builds(
            lambda k, a, at, v: k(a, at=at, **{"effectiveness": v} if k is Loss else {}),
            st.sampled_from([Loss, Stuck]),
            st.sampled_from(["front", "aft", "surface"]),
            st.sampled_from([0.0, 1.0, 4.99]),
            st.floats(0, 1),
        ),
        max_size=2,
    ),
    allocation=st.sampled_from([None, *ALLOCATION_METHODS]),
    actuator_model=st.sampled_from(["filter_then_saturate", "saturate_then_filter"]),
    coriolis=st.sampled_from(["zero", "m2c"]),
    restoring=st.sampled_from(["zero", "gvect"]),
    speed=st.sampled_from([0.0, 0.0, 1.0, 4.9]),
    method=st.sampled_from(SOLVERS),
    rtol=st.sampled_from([1e-3, 1e-6, 1e-9]),
    atol=st.sampled_from([1e-2, 1e-8, 1e-12]),
    path=st.sampled_from(["compiled"] * 5 + ["diagram"]),
    disturbance=_disturbances(),
    thruster_scale=st.sampled_from([1.0, 0.2, 1e-3, 1e3]),
)
def test_simulate(
    controller,
    fault,
    duration,
    edge,
    faults,
    allocation,
    actuator_model,
    coriolis,
    restoring,
    speed,
    method,
    rtol,
    atol,
    path,
    disturbance,
    thruster_scale,
):
    solver = SolverOptions(
        method=method, rtol=rtol, atol=atol, max_evaluations=200_000, wall_time_limit=3.0
    )
    fields = dict(
        controller=controller,
        fault=fault,
        fault_time=min(edge, duration),
        faults=faults,
        allocation=allocation,
        actuator_model=actuator_model,
        coriolis=coriolis,
        restoring=restoring,
        speed=speed,
        duration=duration,
        solver=solver,
        path=path,
    )
    base = paper_vehicle()
    tf = tuple(thruster_scale * np.asarray(base.thruster_tf))
    names = ["scenario", "fault", "allocation", "Vehicle", "disturbance", "t = "]
    vehicle = outcome(lambda: dataclasses.replace(base, thruster_tf=tf), names)
    scenario = outcome(lambda: Scenario(vehicle=vehicle, **fields), names)
    if scenario is None:
        event("scenario refused")
        return
    resp = outcome(lambda: simulate(scenario, disturbance=disturbance), names)
    event("simulated" if resp is not None else "simulate refused or stopped")
    if resp is not None:
        assert np.isfinite(resp.outputs).all() and np.isfinite(resp.states).all()
        assert np.isfinite(resp.time).all() and resp.time[-1] == pytest.approx(duration)


@pytest.fixture(scope="module")
def short_response():
    return simulate(Scenario(duration=10.0, fault="aft", fault_time=5.0))


@fuzz(60)
@given(fault_time=st.one_of(anything, st.sampled_from([0.0, 5.0, 10.0, 10.0000001, "auto"])))
def test_paper_metrics(short_response, fault_time):
    metrics = outcome(lambda: paper_metrics(short_response, fault_time=fault_time), ["fault_time"])
    if metrics is not None:
        assert _finite_numbers(metrics.as_dict())


@pytest.fixture(scope="module")
def hover_loop():
    return loop_transfer({}, at="tauc_Z")


@fuzz(60)
@given(
    omega=st.one_of(
        st.none(),
        st.lists(nasty_floats, max_size=6),
        st.lists(st.floats(1e-6, 1e6), min_size=0, max_size=50),
        st.sampled_from([np.logspace(-3, 3, 50), np.ones((3, 2)), "grid", 1.0]),
        anything,
    )
)
def test_loop_margins_grids(hover_loop, omega):
    margins = outcome(lambda: loop_margins(hover_loop, omega), ["omega", "L"])
    if margins is not None:
        assert _finite_numbers(margins)


# --- the command line -------------------------------------------------------------------

_MAIN = "import sys; from auvblocks.cli.command import main; sys.exit(main())"

CLI_VECTORS = [
    ["margins", "--speed", "nan", "--out", "{out}"],
    ["margins", "--speed", "-1", "--out", "{out}"],
    ["margins", "--depth", "inf", "--out", "{out}"],
    ["margins", "--fault", "None", "--out", "{out}"],
    ["margins", "--out", "/proc/x"],
    ["margins", "--out", ""],
    ["reproduce", "--reading", "filter_only"],
    ["reproduce", "--out", "/proc/x"],
    ["sweep", "--fault", "none", "--out", "/proc/x"],
    ["sweep", "--fault-time", "a:b:c", "--out", "{out}"],
    ["sweep", "--fault-time", "nan", "--out", "{out}"],
    ["fly"],
    [],
]


@fuzz(4)
@given(argv=st.sampled_from(CLI_VECTORS))
def test_cli(tmp_path_factory, argv):
    out = str(tmp_path_factory.mktemp("cli"))
    argv = [a.format(out=out) for a in argv]
    proc = subprocess.run(
        [sys.executable, "-c", _MAIN, *argv], capture_output=True, text=True, timeout=300
    )
    assert proc.returncode in (0, 2), proc.stderr
    assert "Traceback" not in proc.stderr, proc.stderr
    if proc.returncode == 2:
        assert proc.stderr.strip(), "an error exit must say why"
