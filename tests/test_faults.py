"""The fault library: fault kinds, the detector, the schedule and their blocks.

The identities of issue 8 are checked on full simulations: a loss of
effectiveness 1 is the fault-free run, a loss of 0 is the paper's total failure,
a detector without delay is the ideal one; a stuck output is constant; moving a
fault's onset by 1 ms moves the response by about 1 ms.
"""

import dataclasses
import math

import numpy as np
import pytest

from auvblocks import Scenario, simulate
from auvblocks.exceptions import ParameterError
from auvblocks.faults import (
    Bias,
    Detector,
    FaultSchedule,
    Intermittent,
    Loss,
    Slowed,
    Stuck,
    detect,
    fault_detector,
    fault_schedule,
    fault_spec,
    parse_fault,
)
from auvblocks.model.signals import DECLARED, FAULT_SIGNALS, K_HAT

HEALTHY = [1.0, 1.0, 1.0]


def _signals(schedule: FaultSchedule, t: float) -> dict:
    sys = fault_schedule(schedule)
    return dict(zip(sys.output_labels, sys.output(t, [], []), strict=True))


@pytest.mark.parametrize(
    "faults, t, health",
    [
        ((), 1e6, HEALTHY),
        ((Loss("aft", at=50.0),), 49.999999, HEALTHY),
        ((Loss("aft", at=50.0),), 50.0, [1.0, 0.0, 1.0]),  # from the onset on (inclusive)
        ((Loss("surface", at=0.0),), 0.0, [1.0, 1.0, 0.0]),
        ((Loss("front", at=10.0, effectiveness=0.5),), 20.0, [0.5, 1.0, 1.0]),
        ((Loss("aft", at=1.0, effectiveness=0.5, until=5.0),), 5.0, HEALTHY),
        (
            (Loss("aft", at=1.0, effectiveness=0.5), Loss("aft", at=2.0, effectiveness=0.5)),
            3.0,
            [1.0, 0.25, 1.0],
        ),  # losses on one actuator multiply
        ((Intermittent("front", windows=[(1.0, 2.0), (3.0, 4.0)]),), 3.5, [0.0, 1.0, 1.0]),
        ((Intermittent("front", windows=[(1.0, 2.0), (3.0, 4.0)]),), 2.5, HEALTHY),
    ],
)
def test_health(faults, t, health):
    np.testing.assert_array_equal(FaultSchedule(faults).health(t), health)


def test_schedule_block_signals():
    sched = FaultSchedule(
        (
            Stuck("surface", at=1.0, value=4.0),
            Bias("front", at=1.0, offset=-3.0),
            Slowed("aft", at=1.0, factor=2.0),
        )
    )
    s = _signals(sched, 2.0)
    assert (s["stuck_y"], s["stuck_value_y"], s["bias_f"], s["lag_scale_a"]) == (2, 4, -3, 2)
    assert (s["declared_f"], s["declared_a"], s["declared_y"]) == (1.0, 1.0, 0.0)
    before = _signals(sched, 0.5)
    assert before["stuck_y"] == 0 and before["bias_f"] == 0 and before["lag_scale_a"] == 1
    assert tuple(fault_schedule(sched).output_labels) == FAULT_SIGNALS + DECLARED


@pytest.mark.parametrize(
    "detector, t, declared",
    [
        (Detector(), 10.0, [1.0, 0.0, 1.0]),
        (Detector(delay=2.0), 11.999, HEALTHY),
        (Detector(delay=2.0), 12.0, [1.0, 0.0, 1.0]),
        (Detector(misidentify={"aft": "front"}), 10.0, [0.0, 1.0, 1.0]),
        (Detector(false_alarms=[(5.0, "surface")]), 6.0, [1.0, 1.0, 0.0]),
    ],
)
def test_detector_declarations(detector, t, declared):
    s = _signals(FaultSchedule((Loss("aft", at=10.0),), detector), t)
    assert [s[n] for n in DECLARED] == declared


@pytest.mark.parametrize(
    "declared, threshold, k_hat, delta",
    [
        ([1, 1, 1], 0.0, [1, 1, 1], 0),
        ([1, 0, 1], 0.0, [1, 0, 1], 1),
        ([1, 1, 0], 0.0, [1, 1, 0], 2),
        ([0, 1, 1], 0.0, [0, 1, 1], 3),
        ([1, 0.6, 1], 0.0, [1, 0.6, 1], 0),  # a partial loss above one half: no switch
        ([1, 0.6, 1], 0.7, [1, 0, 1], 1),  # ... unless below the threshold
    ],
)
def test_detector_block(declared, threshold, k_hat, delta):
    sys = fault_detector(Detector(threshold=threshold))
    assert tuple(sys.input_labels) == DECLARED
    assert tuple(sys.output_labels) == K_HAT + ("delta",)
    out = sys.output(0.0, [], np.array(declared, dtype=float))
    np.testing.assert_array_equal(out, [*k_hat, delta])
    assert detect(np.array(k_hat, dtype=float)) == delta


def test_events_are_onsets_ends_and_declarations():
    sched = FaultSchedule(
        (Loss("aft", at=10.0, until=20.0), Intermittent("surface", windows=[(30.0, 31.0)])),
        Detector(delay=0.5),
    )
    assert sched.events == (10.0, 10.5, 20.0, 20.5, 30.0, 30.5, 31.0, 31.5)


# --------------------------------------------------------------- on simulations
SHORT = dict(duration=80.0, dt=0.5)


def _z_theta(resp):
    y = dict(zip(resp.output_labels, resp.outputs, strict=True))
    return resp.time, y["z"], y["theta"]


def test_loss_of_effectiveness_one_is_no_fault():
    ref = simulate(Scenario(controller="baseline", **SHORT))
    run = simulate(Scenario(controller="baseline", faults=[Loss("aft", 50.0, 1.0)], **SHORT))
    np.testing.assert_array_equal(run.time, ref.time)
    assert np.abs(run.states - ref.states).max() <= 1e-9


def test_total_loss_is_the_short_form():
    ref = simulate(Scenario(controller="proposed", fault="aft", fault_time=50.0, **SHORT))
    run = simulate(Scenario(controller="proposed", faults=[Loss("aft", at=50.0)], **SHORT))
    assert np.abs(run.states - ref.states).max() <= 1e-9


def test_zero_delay_detector_is_ideal():
    kw = dict(controller="proposed", fault="surface", fault_time=25.0, duration=60.0, dt=0.5)
    ref = simulate(Scenario(**kw))
    run = simulate(Scenario(detector=Detector(delay=0.0), **kw))
    assert np.abs(run.states - ref.states).max() <= 1e-9


def test_stuck_output_is_constant():
    resp = simulate(Scenario(controller="baseline", faults=[Stuck("surface", at=20.0)], **SHORT))
    y = dict(zip(resp.output_labels, resp.outputs, strict=True))
    after = resp.time >= 20.0
    stuck = y["M_y"][after]
    assert np.ptp(stuck[1:]) == 0.0 and np.all(y["M_y_dot"][after][1:] == 0.0)
    before = np.flatnonzero(resp.time == 20.0)[0]
    assert stuck[1] == y["M_y"][before]  # frozen at its value just before the onset


def test_detection_delay_switches_the_allocation_late():
    resp = simulate(
        Scenario(
            controller="proposed",
            fault="aft",
            fault_time=30.0,
            detector=Detector(delay=2.0),
            **SHORT,
        )
    )
    y = dict(zip(resp.output_labels, resp.outputs, strict=True))
    t = resp.time
    assert np.all(y["delta"][(t > 30.0) & (t < 32.0)] == 0)
    assert np.all(y["delta"][t > 32.0] == 1)
    assert np.all(y["health_a"][t > 30.0] == 0)


def test_bias_is_added_after_the_clip():
    resp = simulate(
        Scenario(
            controller="baseline", faults=[Bias("front", at=0.0, offset=5.0)], duration=3.0, dt=0.1
        )
    )
    y = dict(zip(resp.output_labels, resp.outputs, strict=True))
    assert y["F_f"].max() == pytest.approx(55.0)  # saturated at 50 N, plus the offset


@pytest.mark.parametrize(
    "fault",
    [
        Loss("aft", at=40.0, effectiveness=0.5),
        Stuck("surface", at=40.0),
        Bias("front", at=40.0, offset=3.0),
        Slowed("aft", at=40.0, factor=3.0),
        Intermittent("aft", windows=[(40.0, 45.0)]),
    ],
    ids=lambda f: type(f).__name__,
)
def test_moving_the_onset_by_1ms_moves_the_response_by_about_1ms(fault):
    def run(shift):
        moved = (
            dataclasses.replace(fault, at=fault.at + shift)
            if not isinstance(fault, Intermittent)
            else Intermittent("aft", windows=[(40.0 + shift, 45.0 + shift)])
        )
        return _z_theta(
            simulate(Scenario(controller="baseline", faults=[moved], duration=70.0, dt=0.05))
        )

    t0, z0, th0 = run(0.0)
    t1, z1, th1 = run(1e-3)
    grid = np.linspace(41.0, 69.0, 200)
    dz = np.interp(grid, t1, z1) - np.interp(grid, t0, z0)
    # a 1 ms shift moves the response by about 1 ms times its rate; bound by 3 ms of rate
    rate = np.abs(np.gradient(np.interp(grid, t0, z0), grid)).max()
    assert np.abs(dz).max() <= 3e-3 * rate + 1e-6


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: Loss("rudder", at=1.0), "actuator"),
        (lambda: Loss("aft", at=-1.0), "at"),
        (lambda: Loss("aft", at=math.nan), "at"),
        (lambda: Loss("aft", at=1.0, effectiveness=1.5), "effectiveness"),
        (lambda: Loss("aft", at=1.0, effectiveness=True), "effectiveness"),
        (lambda: Loss("aft", at=5.0, until=4.0), "until"),
        (lambda: Stuck("aft", at=1.0, value="3"), "value"),
        (lambda: Bias("aft", at=1.0, offset=math.inf), "offset"),
        (lambda: Slowed("aft", at=1.0, factor=0.0), "factor"),
        (lambda: Intermittent("aft", windows=[(2.0, 1.0)]), "windows"),
        (lambda: Intermittent("aft", windows=[]), "windows"),
        (lambda: Intermittent("aft", windows=[(1.0, 3.0), (2.0, 4.0)]), "windows"),
        (lambda: Detector(delay=-1.0), "delay"),
        (lambda: Detector(threshold=2.0), "threshold"),
        (lambda: Detector(misidentify={"aft": "keel"}), "actuator"),
        (lambda: Detector(false_alarms=[(1.0,)]), "false_alarms"),
        (lambda: FaultSchedule(("aft", 50.0)), "faults"),
        (lambda: FaultSchedule((), detector=0.5), "detector"),
        (lambda: fault_schedule(("aft", 50.0)), "FaultSchedule"),
        (lambda: Scenario(faults=[Loss("aft", 1.0), "stuck"]), "faults"),
        (lambda: Scenario(detector="ideal"), "detector"),
    ],
)
def test_bad_fault_arguments_raise(make, match):
    with pytest.raises(ParameterError, match=match):
        make()


@pytest.mark.parametrize(
    "spec, fault",
    [
        ("loss:aft@50", Loss("aft", at=50.0)),
        ("loss:aft:0.5@40", Loss("aft", at=40.0, effectiveness=0.5)),
        ("loss:front:0.5@40-80", Loss("front", at=40.0, effectiveness=0.5, until=80.0)),
        ("stuck:surface@33", Stuck("surface", at=33.0)),
        ("stuck:surface:5@33", Stuck("surface", at=33.0, value=5.0)),
        ("bias:front:2.5@10", Bias("front", at=10.0, offset=2.5)),
        ("slowed:aft:3@40", Slowed("aft", at=40.0, factor=3.0)),
        ("intermittent:aft@10-20,30-40", Intermittent("aft", windows=[(10, 20), (30, 40)])),
    ],
)
def test_fault_specs_round_trip(spec, fault):
    assert parse_fault(spec) == fault
    assert parse_fault(fault_spec(fault)) == fault


@pytest.mark.parametrize(
    "spec, match",
    [
        ("loss:aft", "@WHEN"),
        ("leak:aft@3", "kind 'leak'"),
        ("loss:keel@3", "actuator 'keel'"),
        ("loss:aft:half@3", "the value"),
        ("loss:aft@soon", "the onset"),
        ("loss:aft:2@3", "effectiveness"),
        ("bias:aft@3", "needs a value"),
        ("intermittent:aft@10", "START-END"),
        ("loss:aft@1-2,3-4", "only intermittent"),
    ],
)
def test_bad_fault_specs_name_the_bad_part(spec, match):
    with pytest.raises(ParameterError, match=match):
        parse_fault(spec)
