"""The fused closed loop against the ten-block diagram it replaces.

The fused system calls the same compiled kernels as the blocks, wired as in the
diagram, so its right-hand side and outputs are the same arithmetic as the
interconnect's and an adaptive solver takes the same steps on both (today the
trajectories are bitwise equal). The tests bound the difference instead of
asserting equality - 1e-6 m and 1e-6 rad on the pose (issue 4), 10 rtol of each
state's range - so that a harmless change in the order of a block's operations,
which the solver amplifies to about its tolerance, does not fail them.

The diagram costs ~0.5-1 ms per right-hand-side evaluation, so the proposed
controller (~100 000 evaluations over 300 s at its default rtol 1e-8) is
compared over a shortened horizon in the fast tests: 8 s with the fault at 6 s, which covers the
actuator-limit crossings at t = 5 s (where Eq. 30's barrier term is active and
stiff) and a fault switch. The full paper scenarios run in the slow tests.
"""

from __future__ import annotations

import dataclasses

import control as ct
import numpy as np
import pytest

from auvblocks.blocks.faults import FaultSchedule
from auvblocks.exceptions import ParameterError, SingularityError
from auvblocks.sim.compiled import FUSED_STATES, FusedLoop, fused_closed_loop
from auvblocks.sim.diagram import DIAGRAM_OUTPUTS, closed_loop
from auvblocks.sim.simulate import Scenario, paper_scenarios, simulate

CONFIGS = [
    dict(controller="baseline"),
    dict(controller="proposed"),
    dict(controller="baseline", allocation="fault_tolerant", faults=FaultSchedule("aft", 1.0)),
    dict(controller="proposed", allocation="pseudo_inverse", faults=FaultSchedule("surface", 1.0)),
    dict(
        controller="proposed",
        actuator_model="saturate_then_filter",
        faults=FaultSchedule("aft", 1.0),
    ),
    dict(controller="baseline", coriolis="m2c", restoring="gvect"),
]


def _ids(cfg):
    return "-".join(
        f"{v.fault}@{v.fault_time}" if isinstance(v, FaultSchedule) else str(v)
        for v in cfg.values()
    )


@pytest.mark.parametrize("cfg", CONFIGS, ids=_ids)
def test_same_signals_as_the_diagram(cfg):
    fused, diagram = fused_closed_loop(**cfg), closed_loop(**cfg)
    assert fused.input_labels == diagram.input_labels
    assert fused.output_labels == diagram.output_labels == list(DIAGRAM_OUTPUTS)
    assert fused.state_labels == diagram.state_labels == list(FUSED_STATES)
    assert isinstance(fused.fused, FusedLoop)


@pytest.mark.parametrize("cfg", CONFIGS, ids=_ids)
def test_same_dynamics_and_outputs_as_the_diagram(cfg):
    fused, diagram = fused_closed_loop(**cfg), closed_loop(**cfg)
    rng = np.random.default_rng(7)
    for t in (0.002, 0.5, 2.0, 5.004, 40.0):  # inside the pulses, ramp, after the fault
        x = 0.3 * rng.standard_normal(24)
        x[6], x[8], x[10] = 49.7, -51.0, 29.9  # actuators near and past their limits
        u = rng.standard_normal(6)
        np.testing.assert_allclose(
            fused.dynamics(t, x, u), diagram.dynamics(t, x, u), rtol=1e-12, atol=1e-12
        )
        np.testing.assert_allclose(
            fused.output(t, x, u), diagram.output(t, x, u), rtol=1e-12, atol=1e-12
        )


def _compare(scenario: Scenario):
    fused = simulate(dataclasses.replace(scenario, path="fused"))
    diagram = simulate(dataclasses.replace(scenario, path="diagram"))
    assert fused.t.shape == diagram.t.shape
    np.testing.assert_array_equal(fused.t, diagram.t)
    pos = np.abs(fused.states[12:15] - diagram.states[12:15]).max()
    ang = np.abs(fused.states[15:18] - diagram.states[15:18]).max()
    assert pos < 1e-6, f"position differs by {pos:.3g} m"
    assert ang < 1e-6, f"attitude differs by {ang:.3g} rad"
    # Every state: the two right-hand sides differ only in the last bits, which an
    # adaptive solver amplifies to about its own tolerance (rtol = 1e-6 here); the
    # actuator filter states (up to 2e5 N/s at t = 5 s) show it most. Bound: 10 rtol.
    rtol = scenario.solver.rtol
    scale = 1.0 + np.abs(diagram.states).max(axis=1, keepdims=True)
    assert np.all(np.abs(fused.states - diagram.states) <= 10 * rtol * scale)
    # Outputs: the fused path's vectorised evaluation against the diagram's own output
    # function on the same states (some outputs, e.g. F_dot at a limit, are discontinuous
    # in the state, so comparing two trajectories' outputs would test the solver instead).
    # At an event the sample ending a segment reads the signals just before it, the one
    # starting the next just after.
    sys = scenario.system("diagram")
    first = np.flatnonzero(np.diff(fused.t) == 0) + 1
    t_sig = fused.t.copy()
    t_sig[first] = np.nextafter(t_sig[first], np.inf)
    t_sig[first - 1] = np.nextafter(t_sig[first - 1], -np.inf)
    expect = np.stack(
        [sys.output(tk, fused.states[:, k], fused.inputs[:, k]) for k, tk in enumerate(t_sig)],
        axis=1,
    )
    np.testing.assert_allclose(fused.outputs, expect, rtol=1e-12, atol=1e-9)
    return fused, diagram


def test_trajectories_match_baseline_aft_short():
    base = paper_scenarios()["baseline_aft"]
    _compare(dataclasses.replace(base, duration=60.0))


@pytest.mark.parametrize("fault", ["aft", "surface"])
def test_trajectories_match_proposed_short(fault):
    """8 s: the limit crossings near t = 5 s and a fault at 6 s."""
    _compare(Scenario(controller="proposed", fault=fault, fault_time=6.0, duration=8.0))


@pytest.mark.slow
@pytest.mark.parametrize("name", list(paper_scenarios()))
def test_trajectories_match_paper_scenarios(name):
    _compare(paper_scenarios()[name])


def test_explicit_system_argument_is_used():
    sc = Scenario(controller="baseline", fault="aft", fault_time=2.0, duration=4.0)
    a = simulate(sc, system=sc.system("diagram"))
    b = simulate(sc)
    assert b.scenario.path == "fused"
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_allclose(a.states, b.states, rtol=1e-6, atol=1e-9)


def test_linearize_matches_the_diagram():
    """Hover at the final depth, after the ramp: A, B, C, D agree."""
    cfg = dict(controller="proposed", faults=FaultSchedule("aft", 1.0))
    fused, diagram = fused_closed_loop(**cfg), closed_loop(**cfg)
    x0 = np.zeros(24)
    x0[fused.state_labels.index("plant_z")] = 50.0
    lin_f = ct.linearize(fused, x0, np.zeros(6), t=100.0)
    lin_d = ct.linearize(diagram, x0, np.zeros(6), t=100.0)
    for m in "ABCD":
        np.testing.assert_allclose(getattr(lin_f, m), getattr(lin_d, m), rtol=1e-6, atol=1e-8)
    assert lin_f.state_labels == lin_d.state_labels


def test_fused_system_interconnects():
    """The fused loop is an ordinary block: wire a disturbance source to it."""
    fused = fused_closed_loop(controller="baseline")
    source = ct.nlsys(
        None,
        lambda t, x, u, params: np.zeros(6),
        inputs=0,
        outputs=[f"Delta_{d}" for d in "XYZKMN"],
        name="disturbance",
    )
    sys = ct.interconnect([source, fused], inputs=[], outputs=list(DIAGRAM_OUTPUTS))
    resp = ct.input_output_response(
        sys, np.linspace(0.0, 0.5, 6), 0, solve_ivp_kwargs=dict(rtol=1e-8, atol=1e-10)
    )
    assert resp.outputs.shape == (len(DIAGRAM_OUTPUTS), 6)
    assert np.all(np.isfinite(resp.outputs))


def test_singularity_names_plant_and_time():
    fused = fused_closed_loop()
    x = np.zeros(24)
    x[16] = np.pi / 2
    with pytest.raises(SingularityError, match=r"plant.*t = 1\.5"):
        fused.dynamics(1.5, x, np.zeros(6))


def test_bad_path_is_refused():
    with pytest.raises(ParameterError, match="path"):
        Scenario(path="compiled")
    with pytest.raises(ParameterError, match="path"):
        Scenario().system("compiled")


def test_bad_block_argument_is_refused():
    with pytest.raises(ParameterError, match="controller"):
        fused_closed_loop(controller="lqr")
    with pytest.raises(TypeError, match="faults"):
        fused_closed_loop(faults="aft")


@pytest.mark.parametrize("path", ["fused", "diagram"])
def test_event_samples_see_left_and_right_signals(path):
    """At the fault time the response holds the pre-fault and the post-fault sample."""
    resp = simulate(
        Scenario(controller="proposed", fault="aft", fault_time=2.0, duration=3.0, path=path)
    )
    k = np.flatnonzero(resp.time == 2.0)
    assert k.size == 2
    health = resp.outputs[list(resp.output_labels).index("health_a")]
    delta = resp.outputs[list(resp.output_labels).index("delta")]
    assert health[k].tolist() == [1.0, 0.0]
    assert delta[k].tolist() == [0.0, 1.0]


@pytest.mark.parametrize(
    "option", [dict(surface_authority="speed_squared"), dict(remove_failed=True)]
)
def test_unfused_diagram_options_are_refused(option):
    with pytest.raises(ParameterError, match=next(iter(option))):
        fused_closed_loop(**option)
