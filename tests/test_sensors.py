"""Sensors: the compiled sampling against its numpy reference, the noise's statistics,
seeds, delays, dropouts, quantisation, the preset's figures, sensor faults, bad input."""

from __future__ import annotations

import dataclasses
import math

import control as ct
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from auvblocks.blocks import sensors as S
from auvblocks.blocks.faults import FAULT_TARGETS, FaultSchedule, parse_fault, schedule_outputs
from auvblocks.exceptions import ParameterError
from auvblocks.faults import Bias, Drift, Dropout, Loss, Slowed, Stuck
from auvblocks.model.random import normals, stream_key
from auvblocks.sim.options import LoopOptions


def compiled(sensor, truth, *, seed, faults=()):
    """The compiled kernel, tick by tick."""
    p = S.sensor_parameters(sensor, seed=seed, faults=faults)
    w = np.zeros(S.SENSOR_WORK_SIZE)
    y = np.empty(truth.shape[1])
    out = np.empty_like(truth)
    for k in range(truth.shape[0]):
        S.sensor_sample(k, truth[k], p, w, y)
        out[k] = y
    return out


def truth_for(sensor, K, phase=0.0):
    k = np.arange(K)[:, None]
    n = len(sensor.signals)
    return np.sin(0.05 * k * (1 + np.arange(n)) + phase) * (1 + np.arange(n))


_NOISE = st.builds(
    S.Noise,
    sigma=st.sampled_from([0.0, 0.01, 0.3]),
    bias=st.sampled_from([0.0, -0.2]),
    gm_sigma=st.sampled_from([0.0, 0.05]),
    gm_time=st.just(2.0),
    resolution=st.sampled_from([None, 1e-3, 0.25]),
)


@st.composite
def _sensor(draw):
    cls = draw(st.sampled_from([S.DepthSensor, S.ImuSensor, S.DvlSensor, S.ThrusterFeedback]))
    rate = draw(st.sampled_from([5.0, 20.0, 200.0]))
    d = draw(st.sampled_from([0, 1, 3]))
    noises = {
        f: draw(_NOISE)
        for f in ("noise", "roll_pitch", "yaw", "gyro", "horizontal", "vertical", "force", "moment")
        if f in cls.__dataclass_fields__
    }
    return cls(rate=rate, delay=d / rate, dropout=draw(st.sampled_from([0.0, 0.3])), **noises)


@st.composite
def _faults(draw, sensor):
    targets = sensor.targets()
    out = []
    for _ in range(draw(st.integers(0, 3))):
        t = draw(st.sampled_from(targets))
        at = draw(st.sampled_from([0.0, 0.2, 1.0]))
        kind = draw(st.sampled_from(["bias", "drift", "stuck", "stuck_at", "dropout", "loss"]))
        if kind == "bias":
            out.append(Bias(t, at=at, value=0.5))
        elif kind == "drift":
            out.append(Drift(t, at=at, rate=0.3, until=at + 1.0))
        elif kind == "stuck":
            out.append(Stuck(t, at=at))
        elif kind == "stuck_at":
            out.append(Stuck(t, at=at, value=2.0, until=at + 0.5))
        elif kind == "loss":
            out.append(Loss(t, at=at, effectiveness=0.5))
        else:
            out.append(Dropout(t, windows=[(at, at + 0.3), (at + 1.0, at + 1.2)]))
    return out


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data(), seed=st.integers(0, 2**63 - 1))
def test_compiled_sampling_equals_the_numpy_reference(data, seed):
    """The compiled kernel and the independent numpy model agree bit for bit."""
    sensor = data.draw(_sensor())
    faults = data.draw(_faults(sensor))
    truth = truth_for(sensor, 80)
    ref = S.reference_measurements(sensor, truth, seed=seed, faults=faults)
    got = compiled(sensor, truth, seed=seed, faults=faults)
    np.testing.assert_array_equal(got, ref)


def test_a_run_is_a_pure_function_of_its_seed():
    sensor = S.typical_sensors().dvl
    truth = truth_for(sensor, 200)
    a = S.reference_measurements(sensor, truth, seed=7)
    np.testing.assert_array_equal(a, S.reference_measurements(sensor, truth, seed=7))
    b = S.reference_measurements(sensor, truth, seed=8)
    assert np.mean(a != b) > 0.9  # another seed, other noise


def test_the_noise_does_not_depend_on_the_signal():
    """Common random numbers: two trajectories (two controllers) see the same draws."""
    sensor = S.ImuSensor(rate=100.0, gyro=S.Noise(sigma=0.01), roll_pitch=S.Noise(sigma=0.02))
    t1, t2 = truth_for(sensor, 300), truth_for(sensor, 300, phase=1.3)
    e1 = S.reference_measurements(sensor, t1, seed=3) - t1
    e2 = S.reference_measurements(sensor, t2, seed=3) - t2
    np.testing.assert_allclose(e1, e2, rtol=0, atol=1e-12)  # only the sum's rounding differs
    # ... and the draws are the documented streams: key (seed, sensor, name, channel, white)
    z = normals(stream_key(3, "sensor", "imu", "q", "white"), np.arange(300))
    np.testing.assert_allclose(e1[:, 4], 0.01 * z, rtol=0, atol=1e-12)


def test_white_noise_and_gauss_markov_statistics():
    K = 40_000
    sensor = S.DepthSensor(rate=10.0, noise=S.Noise(sigma=0.1))
    e = S.reference_measurements(sensor, np.zeros((K, 1)), seed=1)[:, 0]
    # sample std of 40 000 normals: relative standard error 1/sqrt(2K) = 0.35 %
    assert abs(e.std() / 0.1 - 1) < 0.015
    assert abs(e.mean()) < 4 * 0.1 / math.sqrt(K)
    T = 2.0  # Gauss-Markov, stationary from the start: variance and lag-1 correlation
    g = S.DepthSensor(rate=10.0, noise=S.Noise(gm_sigma=0.2, gm_time=T))
    b = S.reference_measurements(g, np.zeros((K, 1)), seed=2)[:, 0]
    phi = math.exp(-0.1 / T)
    # effective sample count K (1 - phi) / (1 + phi) ~ 500: std error ~ 3 %
    assert abs(b.std() / 0.2 - 1) < 0.12
    r1 = np.corrcoef(b[:-1], b[1:])[0, 1]
    assert abs(r1 - phi) < 0.01
    assert abs(b[0]) < 5 * 0.2  # drawn from the stationary law, not zero
    assert b[0] != 0.0


def test_bias_quantisation_delay_and_dropouts():
    K = 400
    truth = np.linspace(0.0, 10.0, K)[:, None]
    q = 0.25
    s = S.DepthSensor(rate=20.0, delay=0.15, noise=S.Noise(bias=0.3, resolution=q))
    y = S.reference_measurements(s, truth, seed=0)[:, 0]
    assert np.all(np.abs(y / q - np.rint(y / q)) < 1e-12)  # multiples of the step
    d = 3  # 0.15 s at 20 Hz
    expect = q * np.rint((truth[np.maximum(np.arange(K) - d, 0), 0] + 0.3) / q)
    np.testing.assert_array_equal(y, expect)
    s8 = S.DepthSensor(noise=S.Noise(bits=8, span=100.0))
    assert s8.noise.quantum == 100.0 / 256
    p = 0.3
    lossy = S.DepthSensor(rate=20.0, dropout=p)
    ramp = np.arange(20_000.0)[:, None]
    y = S.reference_measurements(lossy, ramp, seed=5)[:, 0]
    held = np.mean(y[1:] == y[:-1])
    assert abs(held - p) < 0.015  # binomial std error 0.0032
    assert y[0] == 0.0  # tick 0 is never lost


def test_sensor_faults_act_at_the_sample_times():
    s = S.DepthSensor(rate=10.0)
    truth = np.arange(100.0)[:, None] * 0.1  # z = t
    y = S.reference_measurements(s, truth, seed=0, faults=[Bias("depth", at=5.0, value=0.5)])
    t = np.arange(100) / 10.0
    np.testing.assert_allclose(y[:, 0], t + 0.5 * (t >= 5.0), rtol=0, atol=1e-12)
    y = S.reference_measurements(s, truth, seed=0, faults=[Stuck("depth", at=3.0, until=6.0)])
    assert np.all(y[30:60, 0] == y[29, 0]) and y[60, 0] == truth[60, 0]
    y = S.reference_measurements(s, truth, seed=0, faults=[Drift("depth", at=2.0, rate=1.0)])
    np.testing.assert_allclose(y[:, 0], t + np.where(t >= 2.0, t - 2.0, 0.0), atol=1e-12)
    y = S.reference_measurements(s, truth, seed=0, faults=[Dropout("depth", windows=[(1, 2)])])
    assert np.all(y[10:20, 0] == y[9, 0]) and y[20, 0] == truth[20, 0]


def test_sensor_targets_and_the_fault_vocabulary():
    assert set(S.SENSOR_TARGETS) <= set(FAULT_TARGETS)
    assert "depth" in S.SENSOR_TARGETS and "imu_theta" in S.SENSOR_TARGETS
    # the faults block does not carry them: a loop without sensors is unchanged
    assert not any(":" in s for s in schedule_outputs())
    assert parse_fault("bias:depth:0.5@60") == Bias("depth", at=60.0, value=0.5)
    assert parse_fault("dropout:dvl_u@10-20,30-31") == Dropout(
        "dvl_u", windows=[(10, 20), (30, 31)]
    )
    assert Bias("depth", 60.0, 0.5) == Bias("depth", at=60.0, offset=0.5)
    with pytest.raises(ParameterError, match="not both"):
        Bias("depth", at=1.0, offset=0.5, value=0.5)
    with pytest.raises(ParameterError, match="lag_scale"):
        FaultSchedule([Slowed("depth", at=1.0, factor=2.0)])
    with pytest.raises(ParameterError, match="sensor fault"):
        Dropout("aft", windows=[(1, 2)])
    # the ideal detection reports on actuators only: a stuck sensor declares nothing
    assert FaultSchedule([Stuck("depth", at=1.0)]).declared_records() == []
    assert FaultSchedule([Stuck("depth", at=1.0)]).events == ()


def test_the_loop_options_take_a_suite_a_preset_or_none():
    assert LoopOptions().sensors is None
    typical = LoopOptions(sensors="typical", seed=7)
    assert typical.sensors == S.typical_sensors() and typical.seed == 7
    assert LoopOptions(sensors=S.SensorSuite()).sensors is None
    suite = S.SensorSuite(depth=S.DepthSensor())
    assert LoopOptions(sensors=suite, faults=[Bias("depth", at=60.0, value=0.5)]).sensors is suite
    with pytest.raises(ParameterError, match="sensor suite lacks"):
        LoopOptions(sensors=suite, faults=[Bias("dvl_u", at=60.0, value=0.5)])
    with pytest.raises(ParameterError, match="sensor suite lacks"):
        LoopOptions(faults=[Bias("depth", at=60.0, value=0.5)])
    for bad in ("best", 3, S.DepthSensor()):
        with pytest.raises(ParameterError, match="sensors must be"):
            LoopOptions(sensors=bad)
    with pytest.raises(ParameterError, match="seed"):
        LoopOptions(sensors="typical", seed=1.5)
    odd = S.SensorSuite(depth=S.DepthSensor(rate=7.123456789))
    with pytest.raises(ParameterError, match="sensors: .*cannot share an integer tick clock"):
        LoopOptions(sensors=odd, controller_rate=50.0)
    LoopOptions(sensors="typical", controller_rate=50.0)  # 200, 20, 50 and 50 Hz: one clock


def test_the_typical_preset_carries_the_cited_figures():
    s = S.typical_sensors()
    assert s.imu.rate == 200.0 and s.imu.gyro.sigma == 0.00123  # HoloOcean IMU example
    assert math.isclose(s.imu.roll_pitch.sigma, math.radians(0.3))  # Xsens MTi-300
    assert math.isclose(s.imu.yaw.sigma, math.radians(1.0))
    beam = 0.02626  # HoloOcean DVL example, per beam, 20 Hz; Janus at 30 deg
    assert s.dvl.rate == 20.0
    assert math.isclose(s.dvl.horizontal.sigma, beam / (math.sqrt(2) * 0.5))
    assert math.isclose(s.dvl.vertical.sigma, beam / math.sqrt(3))
    assert s.depth.noise.sigma == 0.002  # MS5837-30BA: 0.2 mbar ~ 2 mm
    assert abs(s.depth.noise.quantum - 0.0025) < 1e-4  # 0.25 mbar steps
    table = S.sensors_table()
    assert table.count("\n") == 2 + 12  # header, rule and one row per channel (1+6+3+3 -1)


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: S.DepthSensor(rate=0.0), "rate must be > 0"),
        (lambda: S.DepthSensor(rate=-5.0), "rate must be > 0"),
        (lambda: S.ImuSensor(rate=20_000.0), "rate must be <= 10000"),
        (lambda: S.DepthSensor(rate=math.nan), "rate must be finite"),
        (lambda: S.DepthSensor(rate="20"), "rate must be a real number"),
        (lambda: S.Noise(sigma=-0.1), "sigma must be >= 0"),
        (lambda: S.Noise(gm_sigma=-1.0, gm_time=1.0), "gm_sigma must be >= 0"),
        (lambda: S.Noise(gm_sigma=0.1), "gm_time"),
        (lambda: S.Noise(bits=0, span=1.0), "bits must be in"),
        (lambda: S.Noise(bits=2.5, span=1.0), "bits must be an int"),
        (lambda: S.Noise(bits=True, span=1.0), "bits must be an int"),
        (lambda: S.Noise(bits=8), "needs Noise.span"),
        (lambda: S.Noise(resolution=0.0), "resolution must be > 0"),
        (lambda: S.DepthSensor(delay=-0.05), "delay must be >= 0"),
        (lambda: S.DepthSensor(delay=10.0), "under 51 samples"),
        (lambda: S.DepthSensor(dropout=1.0), "probability"),
        (lambda: S.DepthSensor(noise=0.1), "DepthSensor.noise must be a Noise"),
        (lambda: S.SensorSuite(depth=S.ImuSensor()), "SensorSuite.depth must be a DepthSensor"),
    ],
)
def test_bad_input_names_the_field(make, match):
    with pytest.raises(ParameterError, match=match):
        make()


def test_reference_checks_its_arguments():
    with pytest.raises(ParameterError, match="shape"):
        S.reference_measurements(S.DvlSensor(), np.zeros((4, 2)))
    with pytest.raises(ParameterError, match="sensor must be a Sensor"):
        S.reference_measurements("dvl", np.zeros((4, 3)))
    with pytest.raises(ParameterError, match="seed"):
        S.sensor_parameters(S.DvlSensor(), seed=-1)


# ------------------------------------------------------------------ in the loop
import auvblocks as ab  # noqa: E402


def _at_ticks(resp, signal, rate):
    """A signal at the response's samples that fall on ticks of ``rate``, after the tick.

    At an event time the response has two samples (the left limit, then the value after
    it); the later one is what the tick produced.
    """
    t = np.asarray(resp.time)
    k = np.rint(t * rate)
    on = np.abs(t * rate - k) < 1e-9
    last = np.r_[t[1:] != t[:-1], False]  # the later of two samples at one time
    keep = on & last  # (the run's last sample is the left limit at the end: no tick)
    return k[keep].astype(int), np.asarray(resp.outputs[list(resp.output_labels).index(signal)])[
        keep
    ]


@pytest.fixture(scope="module")
def typical_run():
    sc = ab.Scenario(
        controller="proposed",
        fault="aft",
        fault_time=20.0,
        duration=40.0,
        sensors="typical",
        seed=7,
        faults=[Bias("depth", at=30.0, value=0.5), Dropout("dvl_w", windows=[(10, 12)])],
    )
    return sc, ab.simulate(sc)


def test_the_compiled_sensor_in_the_loop_equals_its_reference(typical_run):
    """z_m, w_m, theta_m of a compiled run equal the numpy model fed the run's true signals."""
    sc, r = typical_run
    for sensor, signals in ((sc.sensors.depth, ("z",)), (sc.sensors.dvl, ("u", "v", "w"))):
        truth, measured = [], []
        for s in signals:
            k, v = _at_ticks(r, s, sensor.rate)
            truth.append(v)
            measured.append(_at_ticks(r, f"{s}_m", sensor.rate)[1])
        ticks = k
        assert ticks[0] == 0 and np.all(np.diff(ticks) == 1)  # dt 0.05 s: every 20 Hz tick
        ref = S.reference_measurements(sensor, np.column_stack(truth), seed=7, faults=sc.all_faults)
        np.testing.assert_array_equal(np.column_stack(measured), ref)
    # the bias acts from 30 s, the dropout holds w_m from 10 s to 12 s
    k, zm = _at_ticks(r, "z_m", 20.0)
    z = _at_ticks(r, "z", 20.0)[1]
    assert (
        abs(np.mean((zm - z)[k >= 600]) - 0.5) < 0.002 and abs(np.mean((zm - z)[k < 600])) < 0.002
    )
    k, wm = _at_ticks(r, "w_m", 20.0)
    assert np.all(wm[(k >= 200) & (k < 240)] == wm[199])


def test_measurements_are_held_between_ticks(typical_run):
    _, r = typical_run
    t = np.asarray(r.time)
    zm = np.asarray(r.outputs[list(r.output_labels).index("z_m")])
    # the depth sensor ticks at 20 Hz = the output samples; the DVL likewise; the IMU at
    # 200 Hz changes between samples; the thruster feedback at 50 Hz: 2 or 3 ticks apart
    assert len(np.unique(zm)) > 100 and np.isfinite(zm).all()
    fine = ab.simulate(ab.Scenario(duration=2.0, dt=0.01, sensors="typical", seed=7))
    t = np.asarray(fine.time)
    F = np.asarray(fine.outputs[list(fine.output_labels).index("F_f_m")])
    later = np.r_[t[1:] != t[:-1], False]  # after each tick (not the end's left limit)
    tick = np.floor(t * 50.0 + 1e-9)[later]  # the 50 Hz tick each sample follows
    values = F[later]
    for k in np.unique(tick):
        assert len(set(values[tick == k])) == 1  # held from one tick to the next
    assert len(np.unique(tick)) == 100 and len(set(values)) > 90  # and new at each tick


def test_a_run_with_sensors_is_a_pure_function_of_its_seed_and_shares_the_noise():
    def run(controller, seed):
        return ab.simulate(
            ab.Scenario(
                controller=controller,
                fault="aft",
                fault_time=5.0,
                duration=10.0,
                seed=seed,
                sensors=S.SensorSuite(imu=S.ImuSensor(rate=100.0, gyro=S.Noise(sigma=0.002))),
            )
        )

    a, b, c = run("baseline", 3), run("baseline", 3), run("baseline", 4)
    np.testing.assert_array_equal(a.outputs, b.outputs)
    assert not np.array_equal(a.outputs, c.outputs)
    p = run("proposed", 3)
    ka, ea = _at_ticks(a, "q_m", 100.0)
    kp, ep = _at_ticks(p, "q_m", 100.0)
    ea = ea - _at_ticks(a, "q", 100.0)[1]
    ep = ep - _at_ticks(p, "q", 100.0)[1]
    n = min(len(ka), len(kp))
    assert np.array_equal(ka[:n], kp[:n]) and n > 100
    # two controllers, two trajectories, one noise: the errors agree to the sum's rounding
    np.testing.assert_allclose(ea[:n], ep[:n], rtol=0, atol=1e-15)
    z = normals(stream_key(3, "sensor", "imu", "q", "white"), ka[:n])
    np.testing.assert_allclose(ea[:n], 0.002 * z, rtol=0, atol=1e-15)


def test_no_sensors_is_the_exact_loop_bit_for_bit():
    base = ab.simulate(
        ab.Scenario(controller="proposed", fault="aft", fault_time=5.0, duration=10.0)
    )
    same = ab.simulate(
        ab.Scenario(
            controller="proposed", fault="aft", fault_time=5.0, duration=10.0, sensors=None, seed=11
        )
    )
    np.testing.assert_array_equal(base.outputs, same.outputs)
    np.testing.assert_array_equal(base.states, same.states)
    assert base.output_labels == same.output_labels
    # ideal sensors (no noise) at high rates approach the exact loop
    ideal = S.SensorSuite(
        depth=S.DepthSensor(rate=1000.0), imu=S.ImuSensor(rate=1000.0), dvl=S.DvlSensor(rate=1000.0)
    )
    near = ab.simulate(ab.Scenario(controller="baseline", duration=10.0, sensors=ideal))
    exact = ab.simulate(ab.Scenario(controller="baseline", duration=10.0))
    z = list(exact.output_labels).index("z")
    assert np.max(np.abs(near.outputs[z] - exact.outputs[z])) < 5e-3


def test_the_diagram_path_refuses_sensors():
    with pytest.raises(ParameterError, match="compiled loop only"):
        ab.closed_loop(sensors="typical")
    with pytest.raises(ParameterError, match="compiled"):
        ab.simulate(ab.Scenario(duration=1.0, sensors="typical", path="diagram"))


def test_a_sensor_fault_runs_from_the_command_line(tmp_path, capsys):
    from auvblocks.cli.command import main

    out = tmp_path / "run"
    argv = [
        "simulate",
        "--controller",
        "baseline",
        "--sensors",
        "typical",
        "--seed",
        "7",
        "--fault",
        "bias:depth:0.5@5",
        "--duration",
        "10",
        "--out",
        str(out),
    ]
    assert main(argv) == 0, capsys.readouterr().err
    assert (out / "timeseries.csv").exists()
    header = (out / "timeseries.csv").read_text().splitlines()[0]
    assert "z_m" in header and "F_f_m" in header


def test_a_delay_between_samples_shows_its_fraction_in_the_loop():
    """delay = d / rate + tau: whole samples in the model, tau after the tick in the loop."""
    s = S.DepthSensor(rate=20.0, delay=0.12, noise=S.Noise(sigma=0.01))
    assert s.delay_samples == 2 and math.isclose(s.delay_fraction, 0.02)
    assert S.DepthSensor(rate=20.0, delay=0.15).delay_fraction == 0.0  # 3 whole samples
    r = ab.simulate(ab.Scenario(duration=3.0, dt=0.025, sensors=S.SensorSuite(depth=s), seed=2))
    t = np.asarray(r.time)
    later = np.r_[t[1:] != t[:-1], False]
    zm = np.asarray(r.outputs[list(r.output_labels).index("z_m")])[later]
    z = np.asarray(r.outputs[list(r.output_labels).index("z")])[later]
    t = t[later]
    tick = np.abs(t * 20.0 - np.rint(t * 20.0)) < 1e-9
    ref = S.reference_measurements(s, z[tick][:, None], seed=2)[:, 0]
    k = np.rint(t[tick] * 20.0).astype(int)
    assert np.array_equal(k, np.arange(len(k)))
    # 5 ms after its publication (t_k + 0.025) the output is y_k; at t_k, y_(k-1)
    mid = np.abs(t * 20.0 - np.floor(t * 20.0) - 0.5) < 1e-9  # t_k + 0.025
    # (the true z of the output samples and the one the tick read differ in the last
    # bit here: the publications 20 ms after each tick are steps of their own)
    np.testing.assert_allclose(zm[mid], ref[: np.sum(mid)], rtol=0, atol=1e-14)
    np.testing.assert_allclose(zm[tick][1:], ref[:-1], rtol=0, atol=1e-14)


def test_sensors_feed_a_digital_controller():
    """A 50 Hz controller reads the sensors' held measurements at its ticks."""
    sc = ab.Scenario(
        controller="proposed",
        controller_rate=50.0,
        fault="aft",
        fault_time=2.0,
        duration=4.0,
        sensors="typical",
        seed=5,
    )
    a, b = ab.simulate(sc), ab.simulate(sc)
    np.testing.assert_array_equal(a.outputs, b.outputs)
    assert np.isfinite(a.outputs).all()
    exact = ab.simulate(dataclasses.replace(sc, sensors=None))
    z = list(a.output_labels).index("z")
    assert 0 < np.max(np.abs(a.outputs[z] - exact.outputs[z])) < 0.5  # noisy, not lost


# ------------------------------------------------------------------ measured actuator feedback
def _sig(resp, name):
    if name in resp.output_labels:
        return np.asarray(resp.outputs[list(resp.output_labels).index(name)])
    return np.asarray(resp.states[list(resp.state_labels).index(name)])


def test_the_feedback_filter_is_the_documented_second_order_filter():
    """dx = A x + B F_m with F_hat'' = w^2 (F_m - F_hat) - 2 zeta w F_hat', per channel."""
    w, zeta = 37.0, 0.6
    blk = S.feedback_filter(w, zeta)
    assert blk.input_labels == ["F_f_m", "F_a_m", "M_y_m"]
    assert blk.output_labels == [
        "F_f_hat", "F_a_hat", "M_y_hat", "F_f_dot_hat", "F_a_dot_hat", "M_y_dot_hat"
    ]  # fmt: skip
    one = ct.ss([[0.0, 1.0], [-(w**2), -2 * zeta * w]], [[0.0], [w**2]], np.eye(2), 0.0)
    rng = np.random.default_rng(4)
    for _ in range(5):
        x, u = rng.standard_normal(6), rng.standard_normal(3)
        for i in range(3):
            xi = x[[i, 3 + i]]
            np.testing.assert_allclose(
                blk.dynamics(0.0, x, u)[[i, 3 + i]], one.A @ xi + one.B[:, 0] * u[i], rtol=1e-14
            )
        np.testing.assert_array_equal(blk.output(0.0, x, u), x)  # its states, no feed-through
    # unit DC gain, and its rate is the derivative of its output (a ramp in: F_dot_hat -> 1)
    assert ct.dcgain(one)[0] == pytest.approx(1.0, rel=1e-14)
    t = np.linspace(0.0, 2.0, 401)
    y = ct.forced_response(one, t, t).outputs
    assert abs(y[1, -1] - 1.0) < 1e-10 and abs(t[-1] - y[0, -1] - 2 * zeta / w) < 1e-10


def test_measured_feedback_needs_a_thruster_sensor_and_checks_its_filter():
    ok = S.SensorSuite(thrusters=S.ThrusterFeedback())
    opts = LoopOptions(controller="proposed", actuator_feedback="measured", sensors=ok)
    assert (opts.feedback_bandwidth, opts.feedback_damping) == (20.0, math.sqrt(0.5))
    bad = [
        (dict(actuator_feedback="measured"), r"actuator_feedback='measured'.*sensors: none"),
        (
            dict(actuator_feedback="measured", sensors=S.SensorSuite(depth=S.DepthSensor(20.0))),
            r"actuator_feedback='measured'.*thrusters sensor.*\(sensors: depth\)",
        ),
        (dict(sensors=ok, actuator_feedback="measured", feedback_bandwidth=0.0), "bandwidth"),
        (dict(sensors=ok, actuator_feedback="measured", feedback_bandwidth=math.nan), "finite"),
        (dict(sensors=ok, actuator_feedback="measured", feedback_bandwidth=1e9), "bandwidth"),
        (dict(sensors=ok, actuator_feedback="measured", feedback_bandwidth="20"), "real"),
        (dict(sensors=ok, actuator_feedback="measured", feedback_damping=0.0), "damping"),
        (dict(sensors=ok, actuator_feedback="measured", feedback_damping=11.0), "damping"),
        (dict(sensors=ok, feedback_bandwidth=50.0), "feedback_bandwidth = 50.0 sets the filter"),
        (dict(actuator_feedback="model", feedback_damping=1.0), "feedback_damping = 1.0 sets"),
    ]
    for kwargs, match in bad:
        with pytest.raises(ParameterError, match=match):
            LoopOptions(**kwargs)
    with pytest.raises(ParameterError, match="feedback_bandwidth"):
        S.feedback_filter(-1.0)


def test_measured_feedback_runs_compiled_reproducibly_from_the_seed():
    """The law reads the filter's states; a run is a pure function of its seed.

    (A 1 kHz computer and feedback with 0.01 N noise: with the typical suite's 50 Hz
    feedback and 0.5 N noise the saturation-aware law fed by the filter diverges.)"""
    noise = S.Noise(sigma=0.01)
    sc = ab.Scenario(
        controller="proposed",
        controller_rate=1000.0,
        duration=3.0,
        reference=ab.smooth_reference(20.0, 8.0),
        sensors=S.SensorSuite(thrusters=S.ThrusterFeedback(1000.0, force=noise, moment=noise)),
        seed=3,
        actuator_feedback="measured",
        feedback_bandwidth=300.0,
    )
    a, b = ab.simulate(sc), ab.simulate(sc)
    np.testing.assert_array_equal(a.states, b.states)
    assert "feedback_filter_F_f_dot_hat" in a.state_labels and np.isfinite(a.states).all()
    other = ab.simulate(dataclasses.replace(sc, seed=4))
    assert not np.array_equal(a.states, other.states)
    true = ab.simulate(
        dataclasses.replace(sc, actuator_feedback="true", feedback_bandwidth=S.FEEDBACK_BANDWIDTH)
    )
    assert "feedback_filter_F_f_hat" not in true.state_labels
    n = min(len(a.t), len(true.t))
    assert not np.array_equal(_sig(a, "z")[:n], _sig(true, "z")[:n])  # the law reads F_hat
    # the baseline law reads no actuator output: "measured" is the "true" loop for it
    base = dataclasses.replace(sc, controller="baseline")
    m = ab.simulate(dataclasses.replace(base, actuator_feedback="measured"))
    truth = dataclasses.replace(base, actuator_feedback="true", feedback_bandwidth=20.0)
    np.testing.assert_array_equal(m.states, ab.simulate(truth).states)


def test_a_fast_ideal_feedback_and_a_fast_filter_approach_the_true_feedback():
    """Noise-free 10 kHz feedback, w = 3000 rad/s: the ramp within a millimetre or two of
    actuator_feedback="true" (0.7 mm measured). The distance is not monotone in w: at
    20 rad/s it is 4 mm, at 1000 rad/s 8 cm (the rate term's gain is |s|/(|s|^2 + eps)),
    so the test holds the fast end only."""
    ramp = dict(controller="proposed", duration=6.0, reference=ab.smooth_reference(20.0, 8.0))
    true = ab.simulate(ab.Scenario(**ramp))
    fast = S.SensorSuite(thrusters=S.ThrusterFeedback(rate=10000.0))
    r = ab.simulate(
        ab.Scenario(**ramp, sensors=fast, actuator_feedback="measured", feedback_bandwidth=3000.0)
    )
    assert np.array_equal(r.t, true.t)
    window = true.t < 5.0
    dist = np.abs(_sig(r, "z") - _sig(true, "z"))[window].max()
    assert dist < 2e-3
    err = np.abs(_sig(r, "feedback_filter_F_f_hat") - _sig(r, "F_f"))[window].max()
    assert err < 0.5  # N: F_hat follows F within a percent of the limit


def test_the_filter_fields_at_their_defaults_change_no_number():
    """Without actuator_feedback="measured" no filter enters the loop: today's arrays."""
    f = dict(controller="proposed", fault="aft", fault_time=2.0, duration=4.0)
    a = ab.simulate(ab.Scenario(**f))
    b = ab.simulate(
        ab.Scenario(
            **f, feedback_bandwidth=S.FEEDBACK_BANDWIDTH, feedback_damping=S.FEEDBACK_DAMPING
        )
    )
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.outputs, b.outputs)
    assert not any("feedback_filter" in s for s in a.state_labels)


def test_noise_variances_are_white_noise_plus_quantisation_per_sample_read():
    from auvblocks.sensors import DepthSensor, DvlSensor, Noise, SensorSuite

    suite = SensorSuite(
        depth=DepthSensor(rate=20.0, noise=Noise(sigma=0.01, resolution=0.02, bias=1.0)),
        dvl=DvlSensor(rate=8.0, horizontal=Noise(sigma=0.03), vertical=Noise()),
    )
    var = suite.noise_variances()
    assert set(var) == {"z", "u", "v"}  # w is exact: no entry
    assert var["z"] == pytest.approx(0.01**2 + 0.02**2 / 12.0, rel=1e-15)
    assert var["u"] == var["v"] == pytest.approx(0.03**2, rel=1e-15)
    # read by a 50 Hz estimator: each depth sample 3 times (20 ms < 50 ms <= 60 ms), each
    # DVL sample 7 times (125 ms / 20 ms = 6.25, rounded up)
    at50 = suite.noise_variances(0.02)
    assert at50["z"] == pytest.approx(3 * var["z"], rel=1e-15)
    assert at50["u"] == pytest.approx(7 * var["u"], rel=1e-15)
    # an estimator slower than the sensor reads every sample at most once
    assert suite.noise_variances(1.0) == var
    with pytest.raises(ParameterError, match="sample_time"):
        suite.noise_variances(0.0)
