"""The model-based detector and the detection interface (auvblocks.blocks.detection)."""

import functools

import numpy as np
import pytest
from test_observer import T, _commands, _truth

from auvblocks.blocks import detection as dt
from auvblocks.blocks.faults import Detector
from auvblocks.exceptions import ParameterError
from auvblocks.model.allocation import declared_fault_state
from auvblocks.model.decisions import Cusum, Glr, SignatureMatrix, Threshold
from auvblocks.model.observer import EffectivenessObserver
from auvblocks.model.random import normals, stream_key
from auvblocks.model.signals import K_HAT

N = 1500  # 30 s at 50 Hz
ONSET = 750  # 15 s


@functools.cache
def _truth_run(actuator, k_after, seed):
    k = np.ones((N, 3))
    if actuator is not None:
        k[ONSET:, actuator] = k_after
    cmds = _commands(N, seed=seed)
    return cmds, _truth(k, cmds)


def _fault_run(actuator, k_after, seed=1, noise=0.0):
    cmds, truth = _truth_run(actuator, k_after, seed)
    y = truth[:, :6].copy()
    if noise:
        sd = np.sqrt([1e-4] * 3 + [1e-6] * 3) * noise
        for j in range(6):
            y[:, j] += sd[j] * normals(stream_key(seed, "test", "noise", j), np.arange(N))
    return np.arange(N) * T, cmds, y


@pytest.mark.parametrize(("actuator", "name"), [(0, "front"), (1, "aft"), (2, "surface")])
def test_loss_detected_and_isolated(actuator, name):
    t, cmds, y = _fault_run(actuator, 0.5, noise=1.0)
    det = dt.ModelBasedDetector()
    rec = dt.detect_offline(det, time=t, commands=cmds, measurements=y)
    assert rec.isolation == name
    onset = ONSET * T
    assert onset <= rec.detection_time < onset + 3.0
    assert rec.detection_time < rec.isolation_time < onset + 4.0
    # the declaration: the isolated actuator's estimate, the others healthy
    k = rec.k_hat[-1]
    assert abs(k[actuator] - 0.5) < 0.05
    assert np.all(np.delete(k, actuator) == 1.0)
    assert all(rec.delta[i] == declared_fault_state(rec.k_hat[i]) for i in range(0, N, 50))
    assert not rec.fired[: ONSET - 1].any()


def test_total_loss_declares_delta():
    t, cmds, y = _fault_run(1, 0.0, noise=1.0)
    rec = dt.detect_offline(
        dt.ModelBasedDetector(threshold=0.2), time=t, commands=cmds, measurements=y
    )
    assert rec.isolation == "aft"
    assert rec.k_hat[-1, 1] == 0.0 and rec.delta[-1] == 1
    assert np.all(rec.delta[:ONSET] == 0)


def test_fault_free_noisy_run_raises_no_alarm():
    t, cmds, y = _fault_run(None, 1.0, noise=1.0, seed=3)
    for decision in (Cusum(0.5, 10.0, two_sided=False), Glr(50, 12.0), Threshold(6.0, 3.0)):
        rec = dt.detect_offline(
            dt.ModelBasedDetector(decision=decision), time=t, commands=cmds, measurements=y
        )
        assert rec.detection_time is None, decision
        assert np.all(rec.k_hat == 1.0) and np.all(rec.delta == 0)


def test_without_latch_the_isolation_follows_the_residuals():
    t, cmds, y = _fault_run(1, 0.5)
    latched = dt.detect_offline(dt.ModelBasedDetector(), time=t, commands=cmds, measurements=y)
    free = dt.detect_offline(
        dt.ModelBasedDetector(latch=False), time=t, commands=cmds, measurements=y
    )
    np.testing.assert_array_equal(latched.estimate.state, free.estimate.state)
    assert np.all(latched.isolated[latched.isolated >= 0] == 1)
    assert set(np.unique(free.isolated)) <= {-1, 1}


def test_default_signatures():
    s = dt.default_signature()
    assert s.faults == ("front", "aft", "surface")
    b = dt.default_signature(estimate_bias=True)
    assert len(b.faults) == 9 and b.isolate([0, 1, 0, 0, 1, 0]) == "aft_stuck"
    assert b.isolate([0, 0, 0, 0, 0, 1]) == "surface_bias"


def test_interface():
    assert Detector().uses_truth and Detector().required_signals() == ()
    det = dt.ModelBasedDetector()
    assert isinstance(det, dt.FaultDetection) and isinstance(Detector(), dt.FaultDetection)
    assert not det.uses_truth
    assert det.required_signals() == ("u", "v", "w", "p", "q", "r")
    det.check_sensors(None)  # velocities are read exactly without sensors
    g = dt.ModelBasedDetector(observer=EffectivenessObserver(restoring="gvect"))
    assert g.required_signals()[-2:] == ("phi", "theta")


def test_detector_needing_a_missing_sensor_refused():
    det = dt.ModelBasedDetector(observer=EffectivenessObserver(measure=("w", "q", "F_a")))
    with pytest.raises(ParameterError, match="'F_a', which needs the loop's 'thrusters' sensor"):
        det.check_sensors(None)

    class Suite:
        thrusters = object()
        dvl = imu = depth = None

    det.check_sensors(Suite())


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (
            lambda: dt.ModelBasedDetector(observer=EffectivenessObserver(velocity_noise=0.0)),
            "velocity_noise",
        ),
        (
            lambda: dt.ModelBasedDetector(
                observer=EffectivenessObserver(measurement_noise={"w": -1.0})
            ),
            "measurement_noise",
        ),
        (lambda: dt.ModelBasedDetector(decision=Cusum(0.5, 0.0)), "Cusum.threshold"),
        (lambda: dt.ModelBasedDetector(decision=Glr(0, 3.0)), "Glr.window"),
        (lambda: dt.ModelBasedDetector(decision="cusum"), "decision"),
        (lambda: dt.ModelBasedDetector(threshold=1.5), "threshold"),
        (lambda: dt.ModelBasedDetector(min_change=-0.1), "min_change"),
        (
            lambda: dt.ModelBasedDetector(
                signature=SignatureMatrix(("a", "b", "c"), ("front", "aft", "surface"), np.eye(3))
            ),
            "rows",
        ),
        (
            lambda: dt.ModelBasedDetector(
                signature=SignatureMatrix(
                    ("r_k_f", "r_k_a", "r_k_y"), ("front", "aft", "rudder"), np.eye(3)
                )
            ),
            "rudder",
        ),
        (
            lambda: SignatureMatrix(
                ("r_k_f", "r_k_a", "r_k_y"),
                ("front", "aft", "surface"),
                [[1, 1, 0], [0, 0, 1], [0, 0, 0]],
            ),
            "'front' and 'aft'",
        ),
    ],
)
def test_bad_detector_refused(make, match):
    with pytest.raises(ParameterError, match=match):
        make()


def test_detect_offline_checks_input():
    det = dt.ModelBasedDetector()
    with pytest.raises(ParameterError, match="spaced"):
        dt.detect_offline(
            det, time=np.arange(5) * 0.1, commands=np.zeros((5, 3)), measurements=np.zeros((5, 6))
        )
    with pytest.raises(ParameterError, match="needs a response"):
        dt.detect_offline(det, time=np.arange(5) * T)
    with pytest.raises(ParameterError, match="response with time"):
        dt.detect_offline(det, object())


def test_innovations_are_white_unit_normal_in_a_fault_free_noisy_run():
    t, cmds, y = _fault_run(None, 1.0, noise=1.0, seed=3)
    rec = dt.detect_offline(dt.ModelBasedDetector(), time=t, commands=cmds, measurements=y)
    e = rec.estimate.innovations[100:]
    assert np.all(np.abs(e.std(axis=0) - 1) < 0.05), e.std(axis=0)
    # lag-1 autocorrelation of each channel near 0 (white)
    rho = [np.corrcoef(e[1:, j], e[:-1, j])[0, 1] for j in range(6)]
    assert np.max(np.abs(rho)) < 4 / np.sqrt(len(e)), rho
    # the threshold's designed exceedance rate, within 20 %
    d = Threshold(2.0)
    rate = (np.abs(e) > d.on).mean()
    assert abs(rate / d.false_alarm_probability() - 1) < 0.2


# ------------------------------------------------------------------ in the loop
@functools.cache
def _loop_run(fault_at=30.0):
    import auvblocks as ab
    from auvblocks.faults import Loss, ModelBasedDetector

    det = ModelBasedDetector()
    sc = ab.Scenario(
        controller="proposed",
        faults=[Loss("aft", at=fault_at, effectiveness=0.5)],
        duration=45.0,
        dt=0.02,
        detector=det,
        controller_rate=50.0,
        seed=1,
    )
    return det, ab.simulate(sc)


def test_model_based_detector_runs_in_the_loop():
    det, r = _loop_run()
    out = dict(zip(r.output_labels, r.outputs, strict=True))
    before, after = r.time < 30.0, r.time > 33.0
    assert np.all(out["k_hat_a"][before] == 1.0) and np.all(out["delta"][before] == 0)
    assert np.all(np.abs(out["k_hat_a"][after] - 0.5) < 0.05)
    assert np.all(out["k_hat_f"] == 1.0) and np.all(out["k_hat_y"] == 1.0)
    # the loop's declaration is the offline detector's on the recorded commands and states,
    # at each tick the loop ran; without sensors the block reads the exact states, which
    # the response holds to rounding (see the test without a DVL below)
    rec = dt.detect_offline(det, r)
    assert rec.isolation == "aft" and 30.0 < rec.isolation_time < 32.0
    k_loop, delta_loop = _loop_declaration(r)
    np.testing.assert_array_equal(rec.time, np.arange(len(k_loop)) * T)
    np.testing.assert_allclose(rec.k_hat, k_loop, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(rec.delta, delta_loop)


def test_loop_refuses_a_detector_it_cannot_run():
    import auvblocks as ab
    from auvblocks.faults import ModelBasedDetector

    det = ModelBasedDetector()
    with pytest.raises(ParameterError, match="set controller_rate"):
        ab.Scenario(detector=det)
    with pytest.raises(ParameterError, match="sample_time"):
        ab.Scenario(detector=det, controller_rate=100.0)
    with pytest.raises(ParameterError, match="controller_delay"):
        ab.Scenario(detector=det, controller_rate=50.0, controller_delay=0.01)
    feedback = ModelBasedDetector(observer=EffectivenessObserver(measure=("w", "q", "F_a")))
    with pytest.raises(ParameterError, match="'thrusters' sensor"):
        ab.Scenario(detector=feedback, controller_rate=50.0)
    with pytest.raises(ParameterError, match="detector must be"):
        ab.Scenario(detector="ekf")


def test_a_silent_detector_leaves_the_loop_bit_for_bit():
    # fault-free: the model-based detector never declares, so the run equals the ideal
    # detector's to the last digit (its block adds no state and no integration event)
    import auvblocks as ab
    from auvblocks.faults import Detector, ModelBasedDetector

    runs = [
        ab.simulate(
            ab.Scenario(
                controller="proposed", duration=20.0, detector=d, controller_rate=50.0, seed=2
            )
        )
        for d in (Detector(), ModelBasedDetector())
    ]
    np.testing.assert_array_equal(runs[0].time, runs[1].time)
    np.testing.assert_array_equal(runs[0].states, runs[1].states)
    np.testing.assert_array_equal(runs[0].outputs, runs[1].outputs)


# ------------------------------------------------------- in the loop, on measurements
@functools.cache
def _measured_run(fault: bool, seed: int, duration: float):
    import auvblocks as ab
    from auvblocks.faults import Loss, ModelBasedDetector

    faults = [Loss("aft", at=30.0, effectiveness=0.5)] if fault else []
    sc = ab.Scenario(
        controller="proposed",
        faults=faults,
        duration=duration,
        dt=0.02,
        detector=ModelBasedDetector(),
        controller_rate=50.0,
        seed=seed,
        sensors="typical",
    )
    return ab.simulate(sc)


def test_noisy_measured_loss_is_detected_and_isolated_reproducibly():
    # the detector reads the typical suite's noisy DVL, IMU and thruster feedback
    r = _measured_run(True, 1, 40.0)
    d = r.detection
    assert d.fault_time == 30.0 and d.false_alarms == 0
    assert d.isolated_actuator == 1  # aft
    assert 0.0 < d.reconfiguration_window_s <= 2.0
    out = dict(zip(r.output_labels, r.outputs, strict=True))
    after = r.time > d.detection_time
    assert np.all(out["k_hat_f"] == 1.0) and np.all(out["k_hat_y"] == 1.0)
    # the estimate from noisy measurements: near the true 0.5, not exact
    assert np.all(np.abs(out["k_hat_a"][after][-50:] - 0.5) < 0.15)
    # the noise comes from the seed: the same seed, the same run; another, another
    again = _measured_run.__wrapped__(True, 1, 40.0)
    np.testing.assert_array_equal(r.outputs, again.outputs)
    other = _measured_run(True, 2, 40.0)
    assert not np.array_equal(out["k_hat_a"], other.outputs[r.output_labels.index("k_hat_a")])
    assert other.detection.isolated_actuator == 1


def test_fault_free_noisy_measured_run_raises_no_alarm():
    r = _measured_run(False, 3, 120.0)
    d = r.detection
    assert d.fault_time is None and d.detection_time is None
    assert d.false_alarms == 0 and d.false_alarm_time is None
    out = dict(zip(r.output_labels, r.outputs, strict=True))
    assert np.all(out["delta"] == 0)
    # the detector saw noise: its measured inputs are not the exact states
    assert np.max(np.abs(out["w_m"] - out["w"])) > 1e-3


def test_for_sensors_takes_r_from_the_suite():
    import auvblocks as ab
    from auvblocks.faults import ModelBasedDetector

    suite = ab.typical_sensors()
    det = ModelBasedDetector()
    var = suite.noise_variances(det.sample_time)
    r = det.for_sensors(suite).observer.measurement_variances()
    got = dict(zip(det.observer.measure, r, strict=True))
    for m in det.observer.measure:
        assert got[m] == var[m]
    # a variance the user gave is kept; the others come from the suite
    mine = ModelBasedDetector(observer=EffectivenessObserver(measurement_noise={"u": 0.5}))
    r = mine.for_sensors(suite).observer.measurement_variances()
    got = dict(zip(mine.observer.measure, r, strict=True))
    assert got["u"] == 0.5 and got["w"] == var["w"]
    with pytest.raises(ParameterError, match="for_sensors: sensors must be a SensorSuite"):
        det.for_sensors("typical")


def test_loop_with_sensors_gives_the_detector_the_suites_noise():
    import auvblocks as ab
    from auvblocks.faults import ModelBasedDetector
    from auvblocks.sim.diagram import diagram_blocks
    from auvblocks.sim.options import LoopOptions

    base = dict(controller_rate=50.0, sensors="typical", seed=0)
    blocks = diagram_blocks(LoopOptions(detector=ModelBasedDetector(), **base))
    expect = ModelBasedDetector().for_sensors(ab.typical_sensors())
    np.testing.assert_array_equal(blocks["detector"].kernel.params, dt.block_parameters(expect))
    # the default R is not what the loop runs with sensors
    default = dt.block_parameters(ModelBasedDetector())
    assert not np.array_equal(blocks["detector"].kernel.params, default)
    # an explicit R is the user's: the loop leaves it alone
    mine = ModelBasedDetector(observer=EffectivenessObserver(measurement_noise={"u": 0.5}))
    blocks = diagram_blocks(LoopOptions(detector=mine, **base))
    np.testing.assert_array_equal(blocks["detector"].kernel.params, dt.block_parameters(mine))


# ------------------------------------------- the replay of a run is its loop's detector
_SEA = {"waves": (0.3, 7.5, np.pi), "current": 0.2}  # Hs [m], Tp [s], heading; speed [m/s]


def _loop_declaration(r):
    """The loop's k_hat (n, 3) and delta (n,) at each tick it ran: the last sample at every
    tick time (a sample at a tick is written after the tick), the run's end excluded (the
    tick there never ran)."""
    t = np.asarray(r.time)
    out = dict(zip(r.output_labels, np.asarray(r.outputs), strict=True))
    ticks = np.round(t / T)
    on = np.abs(t / T - ticks) < 1e-9
    last = {int(k): i for k, i in zip(ticks[on], np.flatnonzero(on), strict=True)}
    assert last.pop(max(last)) == t.size - 1
    idx = np.array([last[j] for j in range(len(last))])
    return np.column_stack([out[s][idx] for s in K_HAT]), out["delta"][idx]


def _sea_run(detector, suite, seed, faults=(), duration=8.0):
    import auvblocks as ab
    from auvblocks.sea import Current, Waves

    hs, tp, heading = _SEA["waves"]
    sc = ab.Scenario(
        controller="proposed",
        detector=detector,
        controller_rate=50.0,
        sensors=suite,
        seed=seed,
        faults=list(faults),
        duration=duration,
        dt=T,
        waves=Waves(Hs=hs, Tp=tp, heading=heading),
        current=Current(speed=_SEA["current"]),
    )
    return ab.simulate(sc)


def _sensitive_detector(**observer):
    # declares at sea without a fault, and its declaration is the estimate itself (no latch,
    # a gate and a confirmation of one tick): a replay that differs anywhere shows
    return dt.ModelBasedDetector(
        observer=EffectivenessObserver(**observer),
        decision=Cusum(0.2, 2.0),
        min_change=0.02,
        latch=False,
        confirm=T,
    )


def test_replay_at_sea_with_sensors_is_the_loops_declaration_bit_for_bit():
    # sensors with whole-sample and fractional delays and lost messages, the attitude and
    # the thruster feedback measured: the replay reads the same measurements as the block
    import dataclasses

    import auvblocks as ab

    typical = ab.typical_sensors()
    suite = dataclasses.replace(
        typical,
        dvl=dataclasses.replace(typical.dvl, delay=0.07, dropout=0.1),
        imu=dataclasses.replace(typical.imu, delay=0.003),
    )
    det = _sensitive_detector(restoring="gvect", measure=("u", "v", "w", "p", "q", "r", "F_a"))
    r = _sea_run(det, suite, seed=4)
    k_loop, delta_loop = _loop_declaration(r)
    assert np.sum(np.any(k_loop < 1.0, axis=1)) > 10  # the loop declared, often
    assert len(np.unique(k_loop)) > 10
    rec = dt.detect_offline(det.for_sensors(suite), r)
    np.testing.assert_array_equal(rec.time, np.arange(len(k_loop)) * T)
    np.testing.assert_array_equal(rec.k_hat, k_loop)
    np.testing.assert_array_equal(rec.delta, delta_loop)


def test_replay_of_a_fault_at_sea_is_the_loops_declaration_bit_for_bit():
    import auvblocks as ab
    from auvblocks.faults import Loss

    det = dt.ModelBasedDetector()
    r = _sea_run(det, "typical", seed=1, faults=[Loss("aft", at=2.0, effectiveness=0.5)])
    k_loop, delta_loop = _loop_declaration(r)
    rec = dt.detect_offline(det.for_sensors(ab.typical_sensors()), r)
    assert rec.isolation == "aft" and 2.0 < rec.isolation_time < 4.0
    assert np.sum(k_loop[:, 1] < 1.0) > 100  # the estimate, declared tick after tick
    np.testing.assert_array_equal(rec.k_hat, k_loop)
    np.testing.assert_array_equal(rec.delta, delta_loop)


def test_replay_of_a_signal_no_sensor_measures_is_the_loops_to_rounding():
    # without a DVL the block reads u, v, w exactly at its tick; the response's sample there
    # is the integrator's dense output one ulp later at the ticks where the output grid's
    # dt * j rounds above the clock's j / 50 (about one in eight): the replay sees states
    # that differ in the last bits, and its k_hat differs from the loop's at that level
    import dataclasses

    import auvblocks as ab

    suite = dataclasses.replace(ab.typical_sensors(), dvl=None)
    det = _sensitive_detector()
    r = _sea_run(det, suite, seed=4)
    k_loop, delta_loop = _loop_declaration(r)
    assert np.sum(np.any(k_loop < 1.0, axis=1)) > 10
    rec = dt.detect_offline(det.for_sensors(suite), r)
    np.testing.assert_allclose(rec.k_hat, k_loop, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(rec.delta, delta_loop)


def test_replay_refuses_a_jittered_run():
    from types import SimpleNamespace

    import auvblocks as ab

    sc = ab.Scenario(controller_rate=50.0, controller_jitter=0.001, duration=1.0, dt=T)
    fake = SimpleNamespace(
        time=np.arange(3) * T, outputs=np.zeros((1, 3)), output_labels=["u_f"], scenario=sc
    )
    with pytest.raises(ParameterError, match="controller_jitter = 0.001 s"):
        dt.detect_offline(dt.ModelBasedDetector(), fake)


def test_arm_time_holds_the_decisions_at_rest_until_it_arms():
    t, cmds, y = _fault_run(1, 0.5, noise=1.0)
    free = dt.detect_offline(dt.ModelBasedDetector(), time=t, commands=cmds, measurements=y)
    # armed after the onset (at 20 s): nothing fires or accumulates before, and the fault
    # is still declared once it is armed, from statistics that start at zero
    det = dt.ModelBasedDetector(arm_time=20.0)
    assert det.arm_ticks == 1000
    rec = dt.detect_offline(det, time=t, commands=cmds, measurements=y)
    assert not rec.fired[:1000].any() and np.all(rec.statistics[:1000] == 0.0)
    assert rec.statistics[1000].max() > 0.0
    assert rec.isolation == "aft" and rec.detection_time >= 20.0
    # the observer ran all along: its estimates are those of the unarmed detector's
    np.testing.assert_array_equal(rec.estimate.state[:900], free.estimate.state[:900])
    # armed before the onset: the same declaration as armed at once
    early = dt.detect_offline(
        dt.ModelBasedDetector(arm_time=5.0), time=t, commands=cmds, measurements=y
    )
    assert early.isolation == free.isolation and early.detection_time == free.detection_time
    with pytest.raises(ParameterError, match="ModelBasedDetector.arm_time"):
        dt.ModelBasedDetector(arm_time=-1.0)
