"""Fault schedules and the ideal fault detector."""

import math

import numpy as np
import pytest

from auvblocks.blocks.faults import FaultSchedule, detect, fault_detector, fault_schedule
from auvblocks.exceptions import ParameterError
from auvblocks.model.signals import HEALTH

HEALTHY = [1.0, 1.0, 1.0]


@pytest.mark.parametrize(
    "fault, fault_time, t, health",
    [
        (None, 0.0, 0.0, HEALTHY),
        (None, 0.0, 1e6, HEALTHY),
        ("aft", 50.0, 0.0, HEALTHY),
        ("aft", 50.0, 49.999999, HEALTHY),
        ("aft", 50.0, 50.0, [1.0, 0.0, 1.0]),  # failed from the fault time on (inclusive)
        ("aft", 50.0, 300.0, [1.0, 0.0, 1.0]),
        ("surface", 25.0, 24.9, HEALTHY),
        ("surface", 25.0, 25.0, [1.0, 1.0, 0.0]),
        ("surface", 25.0, 200.0, [1.0, 1.0, 0.0]),
        ("surface", 0.0, 0.0, [1.0, 1.0, 0.0]),  # failed from the start
    ],
)
def test_health(fault, fault_time, t, health):
    np.testing.assert_array_equal(FaultSchedule(fault, fault_time).health(t), health)


@pytest.mark.parametrize(
    "fault, delta, events",
    [
        (None, 0, ()),
        ("aft", 1, (50.0,)),
        ("surface", 2, (50.0,)),
    ],
)
def test_delta_and_events(fault, delta, events):
    sched = FaultSchedule(fault, 50.0)
    assert sched.delta == delta
    assert sched.events == events


@pytest.mark.parametrize(
    "health, delta",
    [
        ([1, 1, 1], 0),
        ([1, 0, 1], 1),
        ([1, 1, 0], 2),
        ([1.0, 0.2, 1.0], 1),  # below one half counts as failed
        ([1.0, 1.0, 0.7], 0),
    ],
)
def test_ideal_detector(health, delta):
    assert detect(health) == delta
    out = fault_detector().output(0.0, [], np.array(health, dtype=float))
    np.testing.assert_array_equal(out, [delta])


@pytest.mark.parametrize("fault", [None, "aft", "surface"])
def test_detector_of_the_schedule_gives_its_delta(fault):
    sched = FaultSchedule(fault, 10.0)
    assert detect(sched.health(9.99)) == 0
    assert detect(sched.health(10.0)) == sched.delta


def test_schedule_block():
    sys = fault_schedule(FaultSchedule("aft", 5.0))
    assert sys.ninputs == 0 and sys.nstates == 0
    assert list(sys.output_labels) == list(HEALTH)
    np.testing.assert_array_equal(sys.output(4.0, [], []), HEALTHY)
    np.testing.assert_array_equal(sys.output(5.0, [], []), [1.0, 0.0, 1.0])


def test_detector_block_names():
    sys = fault_detector()
    assert list(sys.input_labels) == list(HEALTH)
    assert list(sys.output_labels) == ["delta"]


@pytest.mark.parametrize(
    "fault, fault_time, match",
    [
        ("aft", -1.0, "fault_time"),
        ("aft", math.nan, "fault_time"),
        ("aft", math.inf, "fault_time"),
        ("rudder", 10.0, "fault"),
        ("Aft", 10.0, "fault"),
        ("front", 10.0, "fault"),  # the front thruster's failure is not in the paper
    ],
)
def test_bad_schedules_raise(fault, fault_time, match):
    with pytest.raises(ParameterError, match=match):
        FaultSchedule(fault, fault_time)


def test_schedule_block_rejects_other_types():
    with pytest.raises(ParameterError, match="FaultSchedule"):
        fault_schedule(("aft", 50.0))
