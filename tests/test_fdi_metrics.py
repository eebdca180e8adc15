"""Detection metrics (auvblocks.sim.fdi_metrics) on synthetic cases with known answers."""

import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auvblocks.exceptions import ParameterError
from auvblocks.model.random import normals, stream_key
from auvblocks.sim import fdi_metrics as fm


def test_run_outcome_definitions():
    o = fm.RunOutcome(100.0, alarms=(12.0, 55.0, 70.0), fault="aft", onset=50.0, isolated="aft")
    assert o.false_alarms == 1
    assert o.delay() == pytest.approx(5.0)
    assert o.delay(horizon=2.0) is None
    assert o.fault_free_time == 50.0
    free = fm.RunOutcome(3600.0, alarms=(10.0, 20.0))
    assert free.false_alarms == 2 and free.delay() is None and free.fault_free_time == 3600.0


def test_campaign_metrics_known_answers():
    delays = np.arange(1, 21) * 0.1  # 0.1 .. 2.0 s
    outs = [
        fm.RunOutcome(60.0, alarms=(30.0 + d,), fault="aft", onset=30.0, isolated="aft")
        for d in delays
    ]
    outs += [fm.RunOutcome(60.0, fault="front", onset=30.0)]  # missed
    outs += [fm.RunOutcome(60.0, alarms=(31.0,), fault="front", onset=30.0, isolated="aft")]
    outs += [fm.RunOutcome(1800.0, alarms=(100.0,)) for _ in range(4)]  # 2 h, 4 alarms
    m = fm.campaign_metrics(outs)
    all_delays = np.concatenate((delays, [1.0]))
    assert m.runs == 26 and m.faulty_runs == 22 and m.detected == 21 and m.missed == 1
    assert m.delay_median == pytest.approx(np.median(all_delays))
    assert m.delay_p95 == pytest.approx(np.percentile(all_delays, 95))
    assert m.fault_free_hours == pytest.approx(2.0 + 22 * 30.0 / 3600.0)
    assert m.false_alarms == 4
    assert m.false_alarms_per_hour == pytest.approx(4 / m.fault_free_hours)
    assert m.confusion == {("aft", "aft"): 20, ("front", "none"): 1, ("front", "aft"): 1}
    assert m.isolation_rate == pytest.approx(20 / 22)
    assert m.missed_rate == pytest.approx(1 / 22)
    rows, cols, counts = m.confusion_matrix()
    assert rows == ("aft", "front") and cols == ("aft", "none")
    np.testing.assert_array_equal(counts, [[20, 0], [1, 1]])
    assert math.isnan(fm.campaign_metrics([fm.RunOutcome(1.0)]).delay_median)


def test_roc_and_auc():
    # separable: AUC 1; identical: about 0.5; shifted normals: Phi(d / sqrt 2)
    h, fpr, tpr = fm.roc_curve([0.0, 1.0, 2.0], [3.0, 4.0])
    assert fm.auc(fpr, tpr) == pytest.approx(1.0)
    assert fpr[0] == 0 and tpr[0] == 0 and fpr[-1] == 1 and tpr[-1] == 1
    assert np.all(np.diff(h) < 0)
    a = normals(stream_key(1, "test", "roc0"), np.arange(4000))
    b = normals(stream_key(1, "test", "roc1"), np.arange(4000))
    _, fpr, tpr = fm.roc_curve(a, b)
    assert fm.auc(fpr, tpr) == pytest.approx(0.5, abs=0.02)
    _, fpr, tpr = fm.roc_curve(a, b + 1.0)
    assert fm.auc(fpr, tpr) == pytest.approx(0.5 * math.erfc(-1.0 / 2.0), abs=0.015)
    # given thresholds: the rates at each
    h, fpr, tpr = fm.roc_curve([0.0, 1.0, 2.0, 3.0], [2.5, 3.5], thresholds=[1.5, 3.0])
    np.testing.assert_array_equal(h, [3.0, 1.5])
    np.testing.assert_allclose(fpr, [0.0, 0.5])
    np.testing.assert_allclose(tpr, [0.5, 1.0])


def test_bad_input_refused():
    with pytest.raises(ParameterError, match="duration"):
        fm.RunOutcome(0.0)
    with pytest.raises(ParameterError, match="both fault and onset"):
        fm.RunOutcome(10.0, fault="aft")
    with pytest.raises(ParameterError, match="onset"):
        fm.RunOutcome(10.0, fault="aft", onset=20.0)
    with pytest.raises(ParameterError, match="non-empty"):
        fm.campaign_metrics([])
    with pytest.raises(ParameterError, match="fault_free"):
        fm.roc_curve([], [1.0])
    with pytest.raises(ParameterError, match="DetectionRecord"):
        fm.run_outcome(object())


# ------------------------------------------------------------- campaign tables

pd = pytest.importorskip("pandas")

NAN = math.nan
AFT, FRONT = 1.0, 0.0  # isolated_actuator: the index into (front, aft, surface)


def _row(fault="none", onset=0.0, duration=60.0, delay=NAN, isolated=NAN, alarms=0, **extra):
    """A campaign row as sweep() writes it (detection columns; fault_time 0 when fault-free)."""
    return {
        "fault": fault,
        "fault_time": onset if fault != "none" else 0.0,
        "duration": duration,
        "status": "ok",
        "detection_time": onset + delay,
        "reconfiguration_window_s": delay,
        "isolated_actuator": isolated,
        "false_alarms": float(alarms),
        **extra,
    }


def _known_campaign(**extra):
    """The runs of test_campaign_metrics_known_answers, as rows and as RunOutcomes."""
    delays = np.arange(1, 21) * 0.1
    rows = [_row("aft", 30.0, delay=d, isolated=AFT, **extra) for d in delays]
    rows += [_row("front", 30.0, **extra)]  # missed
    rows += [_row("front", 30.0, delay=1.0, isolated=AFT, **extra)]  # detected, wrong actuator
    rows += [_row(duration=1800.0, alarms=1, **extra) for _ in range(4)]
    outs = [
        fm.RunOutcome(60.0, alarms=(30.0 + d,), fault="aft", onset=30.0, isolated="aft")
        for d in delays
    ]
    outs += [fm.RunOutcome(60.0, fault="front", onset=30.0)]
    outs += [fm.RunOutcome(60.0, alarms=(31.0,), fault="front", onset=30.0, isolated="aft")]
    outs += [fm.RunOutcome(1800.0, alarms=(100.0,)) for _ in range(4)]
    return rows, outs


def test_campaign_detection_agrees_with_campaign_metrics_and_counts_missed_runs():
    rows, outs = _known_campaign(**{"detector.kind": "model-based"})
    ideal = [_row("aft", 40.0, delay=0.0, isolated=AFT, **{"detector.kind": "ideal"})] * 3
    failed = {**_row("aft", 30.0, **{"detector.kind": "ideal"}), "status": "error"}
    df = pd.DataFrame([*rows, *ideal, failed, {**failed, "status": "timeout"}])
    d = fm.campaign_detection(df, by="detector.kind")
    assert d.by == ("detector.kind",) and d.window is None
    assert d.table["detector.kind"].tolist() == ["model-based", "ideal"]
    mb, ide = d.table.iloc[0], d.table.iloc[1]
    m = fm.campaign_metrics(outs)
    assert (mb["runs"], mb["failed"], mb["faulty_runs"], mb["fault_free_runs"]) == (26, 0, 22, 4)
    assert (mb["detected"], mb["missed"]) == (m.detected, m.missed) == (21, 1)
    assert mb["missed_rate"] == pytest.approx(m.missed_rate)
    assert mb["detected_delay_median_s"] == pytest.approx(m.delay_median)
    assert mb["detected_delay_p95_s"] == pytest.approx(m.delay_p95)
    # the missed run as a delay longer than any: of 22 runs, 95 % is 20.9 runs, so the
    # 21st smallest delay (the largest detected, 2.0 s); 50 % is the 11th (1.0 s)
    assert mb["delay_p95_s"] == 2.0
    assert mb["delay_median_s"] == 1.0
    assert mb["declared_before_onset"] == 0
    assert mb["false_alarms"] == m.false_alarms == 4 and mb["false_alarm_runs"] == 4
    assert mb["monitored_h"] == pytest.approx(m.fault_free_hours)
    assert mb["false_alarms_per_hour"] == pytest.approx(m.false_alarms_per_hour)
    assert mb["correctly_isolated"] == 20
    assert mb["isolation_rate"] == pytest.approx(m.isolation_rate)
    matrix = d.confusion_matrix("model-based")
    assert list(matrix.index) == ["aft", "front"] and list(matrix.columns) == ["aft", "none"]
    np.testing.assert_array_equal(matrix.to_numpy(), [[20, 0], [1, 1]])
    assert m.confusion == {
        (t, i): n for t, row in matrix.iterrows() for i, n in row.items() if n
    }  # fmt: skip
    # the ideal group: the failed rows count as failed only
    assert (ide["runs"], ide["failed"], ide["detected"], ide["missed"]) == (3, 2, 3, 0)
    assert ide["delay_p95_s"] == 0.0 and ide["false_alarms_per_hour"] == 0.0
    assert ide["monitored_h"] == pytest.approx(3 * 40.0 / 3600.0)
    # one group: everything pooled
    pooled = fm.campaign_detection(df).table
    assert len(pooled) == 1 and pooled["runs"].iloc[0] == 29 and pooled["failed"].iloc[0] == 2


def test_campaign_detection_missed_share_makes_the_p95_infinite():
    # 19 detected + 1 missed: 95 % of the runs were detected within 0.5 s
    rows = [_row("aft", 10.0, delay=0.5, isolated=AFT) for _ in range(19)] + [_row("aft", 10.0)]
    assert fm.campaign_detection(pd.DataFrame(rows)).table["delay_p95_s"].iloc[0] == 0.5
    # 18 detected + 2 missed: not 95 % within any delay
    rows[0] = _row("aft", 10.0)
    t = fm.campaign_detection(pd.DataFrame(rows)).table.iloc[0]
    assert t["delay_p95_s"] == math.inf and t["detected_delay_p95_s"] == 0.5
    assert t["delay_median_s"] == 0.5 and t["fault_free_runs"] == 0
    assert t["monitored_h"] == pytest.approx(200.0 / 3600.0)  # 20 runs x 10 s before the onset
    assert t["false_alarms_per_hour"] == 0.0
    # with no faulty run: NaN delays and rates, not zeros
    free = fm.campaign_detection(pd.DataFrame([_row(), _row(alarms=2)])).table.iloc[0]
    assert math.isnan(free["delay_p95_s"]) and math.isnan(free["missed_rate"])
    assert math.isnan(free["isolation_rate"])
    assert free["false_alarms_per_hour"] == pytest.approx(2 / (120.0 / 3600.0))


def test_a_declaration_before_the_onset_is_no_detection():
    """The model-based detector latches a declaration: a false alarm before the onset that
    is still declared there makes the response report a detection at the onset."""
    rows = [
        _row("aft", 10.0, delay=0.0, isolated=2.0, alarms=1),  # declared surface at 4 s
        _row("aft", 10.0, delay=0.6, isolated=AFT),
        _row(alarms=1),
        _row(),
    ]
    df = pd.DataFrame(rows).assign(**{"detector.cusum_threshold": 4})
    d = fm.campaign_detection(df)
    t = d.table.iloc[0]
    assert (t["detected"], t["missed"], t["declared_before_onset"]) == (1, 1, 1)
    assert (t["correctly_isolated"], t["false_alarms"], t["false_alarm_runs"]) == (1, 2, 2)
    np.testing.assert_array_equal(d.confusion_matrix().to_numpy(), [[1, 1]])  # aft, none
    other = df.assign(**{"detector.cusum_threshold": 8, "false_alarms": 0.0})
    pts = fm.campaign_roc(pd.concat([df, other])).points
    assert pts["detection_rate"].tolist() == [1.0, 0.5] and pts["false_alarm_rate"].tolist() == [
        0.0, 0.5
    ]  # fmt: skip


def test_campaign_detection_window_counts_late_detections_as_missed():
    rows = [_row("aft", 10.0, delay=1.0, isolated=AFT), _row("aft", 10.0, delay=3.0, isolated=AFT)]
    d = fm.campaign_detection(pd.DataFrame(rows), window=2.0)
    t = d.table.iloc[0]
    assert (t["detected"], t["missed"], t["correctly_isolated"]) == (1, 1, 1)
    # half the runs within 1 s (the median), not 95 % within any delay
    assert t["delay_median_s"] == 1.0 and t["delay_p95_s"] == math.inf
    np.testing.assert_array_equal(d.confusion_matrix().to_numpy(), [[1, 1]])  # aft: aft, none
    assert fm.campaign_detection(pd.DataFrame(rows)).table["detected"].iloc[0] == 2


def test_campaign_detection_reads_fault_specs_and_the_first_onset():
    rows = [
        {**_row(delay=0.4, isolated=2.0), "fault": NAN, "fault_time": NAN,
         "faults": "stuck:surface@50;loss:aft:0.5@40"},  # first: aft at 40, isolated surface
        {**_row(delay=0.2, isolated=2.0), "fault": NAN, "fault_time": NAN,
         "faults": "drift:surface:0.1@20"},
        {**_row(delay=0.2, isolated=AFT), "fault": NAN, "fault_time": NAN,
         "faults": "loss:aft@15;stuck:surface@15"},  # two targets at the first onset
        {**_row(), "fault": NAN, "fault_time": NAN, "faults": "dropout:depth@10-20"},
        {**_row(duration=100.0, alarms=1), "fault": NAN, "fault_time": NAN, "faults": NAN},
    ]  # fmt: skip
    d = fm.campaign_detection(pd.DataFrame(rows))
    t = d.table.iloc[0]
    assert (t["faulty_runs"], t["fault_free_runs"], t["correctly_isolated"]) == (4, 1, 1)
    assert t["monitored_h"] == pytest.approx((40.0 + 20.0 + 15.0 + 10.0 + 100.0) / 3600.0)
    pairs = {(r.true, r.isolated): r.runs for r in d.confusion.itertuples()}
    assert pairs == {("aft", "surface"): 1, ("surface", "surface"): 1,
                     ("aft+surface", "aft"): 1, ("depth", "none"): 1}  # fmt: skip
    # without a duration column: the Scenario's default horizon (300 s)
    free = pd.DataFrame([_row()]).drop(columns="duration")
    assert fm.campaign_detection(free).table["monitored_h"].iloc[0] == pytest.approx(300 / 3600)


def test_campaign_detection_as_dict_is_json():
    import json

    rows, _ = _known_campaign(**{"detector.cusum_threshold": 8})
    doc = json.loads(json.dumps(fm.campaign_detection(pd.DataFrame(rows), by=[
        "detector.cusum_threshold"]).as_dict()))  # fmt: skip
    (g,) = doc["groups"]
    assert doc["by"] == ["detector.cusum_threshold"] and g["group"] == {
        "detector.cusum_threshold": 8
    }
    assert isinstance(g["runs"], int) and g["missed"] == 1
    assert g["confusion"] == {
        "true": ["aft", "front"], "isolated": ["aft", "none"], "counts": [[20, 0], [1, 1]]
    }  # fmt: skip


def _roc_frame():
    """Per threshold h: 4 fault-free runs (alarmed when h <= a run's level) and 4 faulty
    runs (delay grows with h); one group per controller; ideal rows without h."""
    rows = []
    for controller, shift in (("baseline", 0.0), ("proposed", 1.0)):
        for h in (1, 2, 4, 8):
            for level in (1, 2, 3, 5):  # a false alarm while h <= level
                rows.append(_row(alarms=int(h <= level), controller=controller,
                                 **{"detector.cusum_threshold": h}))  # fmt: skip
            for k in range(4):
                delay = 0.25 * h * (k + 1) - shift  # detected within 2 s: fewer as h grows
                rows.append(_row("aft", 20.0, delay=max(delay, 0.0), isolated=AFT,
                                 controller=controller,
                                 **{"detector.cusum_threshold": h}))  # fmt: skip
    rows.append(_row("aft", 20.0, delay=0.0, isolated=AFT, controller="baseline"))  # ideal
    return pd.DataFrame(rows)


def test_campaign_roc_known_answers():
    df = _roc_frame()
    roc = fm.campaign_roc(df, by="controller")
    pts = roc.points[roc.points["controller"] == "baseline"]
    np.testing.assert_array_equal(pts["threshold"], [8.0, 4.0, 2.0, 1.0])
    # fault-free levels 1, 2, 3, 5: h=8 none, h=4 one (5), h=2 three, h=1 all
    np.testing.assert_allclose(pts["false_alarm_rate"], [0.0, 0.25, 0.75, 1.0])
    # baseline delays 0.25 h (k + 1) <= 2 s: h=8 one (2.0), h=4 two, h=2 and h=1 all four
    np.testing.assert_allclose(pts["detection_rate"], [0.25, 0.5, 1.0, 1.0])
    assert (pts["fault_free_runs"] == 4).all() and (pts["faulty_runs"] == 4).all()
    # closed by (0, 0) and (1, 1); trapezoids by hand: 0.25 * 0.375 + 0.5 * 0.75 + 0.25
    areas = dict(zip(roc.areas["controller"], roc.areas["auc"], strict=True))
    assert areas["baseline"] == pytest.approx(0.71875)
    prop = roc.points[roc.points["controller"] == "proposed"]
    # proposed: 1 s earlier: h=8 one (1.0), h=4 three (0, 1, 2), h=2 and h=1 all
    np.testing.assert_allclose(prop["detection_rate"], [0.25, 0.75, 1.0, 1.0])
    assert areas["proposed"] == pytest.approx(0.25 * 0.5 + 0.5 * 0.875 + 0.25)
    assert roc.areas["thresholds"].tolist() == [4, 4]
    with pytest.raises(ParameterError, match="2 curves"):
        _ = roc.auc
    one = fm.campaign_roc(df[df["controller"] == "baseline"])
    assert one.auc == pytest.approx(0.71875) and one.window == 2.0
    # a longer window detects more at each threshold
    late = fm.campaign_roc(df[df["controller"] == "baseline"], window=10.0)
    assert late.points["detection_rate"].tolist() == [1.0, 1.0, 1.0, 1.0]
    doc = one.as_dict()
    assert doc["curves"][0]["points"][1] == {
        "threshold": 4.0, "fault_free_runs": 4, "false_alarm_runs": 1, "false_alarm_rate": 0.25,
        "faulty_runs": 4, "detected_runs": 2, "detection_rate": 0.5,
    }  # fmt: skip


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda df: df.drop(columns="detector.cusum_threshold"), "no column 'detector.cus"),
        (lambda df: df[df["detector.cusum_threshold"] != 1], None),  # three values: fine
        (lambda df: df[df["detector.cusum_threshold"].isin([2, np.nan])], "single value 2"),
        (
            lambda df: df[(df["fault"] == "aft") | (df["detector.cusum_threshold"] != 4)],
            "cusum_threshold=4 has no fault-free runs",
        ),  # fmt: skip
        (lambda df: df[df["fault"] == "none"], "has no faulty runs"),
        (lambda df: df.assign(**{"detector.cusum_threshold": "high"}), "must hold numbers"),
        (lambda df: df.assign(status="error"), "no run with status 'ok'"),
    ],
)
def test_campaign_roc_refuses_what_gives_no_curve(change, match):
    df = change(_roc_frame()[lambda d: d["controller"] == "baseline"])
    if match is None:
        assert len(fm.campaign_roc(df).points) == 3
        return
    with pytest.raises(ParameterError, match=match):
        fm.campaign_roc(df)


def test_campaign_functions_refuse_bad_input_before_work():
    df = pd.DataFrame([_row("aft", 10.0, delay=1.0, isolated=AFT), _row()])
    with pytest.raises(ParameterError, match="must be a campaign's results DataFrame"):
        fm.campaign_detection([{"status": "ok"}])
    with pytest.raises(ParameterError, match="lacks the column.*false_alarms"):
        fm.campaign_detection(df.drop(columns="false_alarms"))
    with pytest.raises(ParameterError, match="fault or faults"):
        fm.campaign_detection(df.drop(columns="fault"))
    with pytest.raises(ParameterError, match="by names column.*detector.kind"):
        fm.campaign_detection(df, by="detector.kind")
    with pytest.raises(ParameterError, match="window must be > 0"):
        fm.campaign_detection(df, window=0.0)
    with pytest.raises(ParameterError, match="fault must be none or one of"):
        fm.campaign_detection(df.assign(fault="rudder"))
    with pytest.raises(ParameterError, match="row 0: fault spec 'oops@3'"):
        fm.campaign_detection(df.assign(fault="none", faults="oops@3"))
    with pytest.raises(ParameterError, match="no valid false_alarms"):
        fm.campaign_detection(df.assign(false_alarms=NAN))
    with pytest.raises(ParameterError, match="by must not hold the threshold"):
        fm.campaign_roc(_roc_frame(), by="detector.cusum_threshold")
    d = fm.campaign_detection(_roc_frame(), by="controller")
    with pytest.raises(ParameterError, match="2 groups"):
        d.confusion_matrix()
    with pytest.raises(ParameterError, match="no group controller='x'"):
        d.confusion_matrix("x")


@settings(max_examples=300, deadline=None)
@given(
    st.lists(st.floats(0.0, 100.0), max_size=30),
    st.integers(0, 10),
    st.integers(0, 100) | st.floats(0.0, 100.0),
)
def test_censored_percentile_is_the_smallest_delay_covering_q_percent(delays, missed, q):
    """Counted, not indexed: at least q % of all runs have a delay <= the result, and no
    smaller delay of the sample covers q %; a missed run has a delay longer than any."""
    r = fm.censored_percentile(delays, missed, q)
    n = len(delays) + missed
    if n == 0:
        assert math.isnan(r)
        return
    sample = [*delays, *[math.inf] * missed]
    covers = lambda v: Fraction(sum(x <= v for x in sample) * 100) >= Fraction(q) * n  # noqa: E731
    assert r in sample and covers(r)
    assert not any(covers(v) for v in sample if v < r)


def test_censored_percentile_known_answers_and_refusals():
    assert fm.censored_percentile(np.arange(1, 21) * 1.0, 0, 95) == 19.0  # the 19th of 20
    assert fm.censored_percentile(np.arange(19) * 1.0, 1, 95) == 18.0  # 19 of 20 detected
    assert fm.censored_percentile(np.arange(18) * 1.0, 2, 95) == math.inf
    assert fm.censored_percentile([1.0, 2.0], 2, 50) == 2.0
    assert fm.censored_percentile([1.0, 2.0], 3, 50) == math.inf
    assert fm.censored_percentile([], 3, 0) == math.inf
    # exactly 28 % of 25 is 7 runs: the 7th value (numpy's float position reads the 8th)
    assert fm.censored_percentile(np.arange(25) * 1.0, 0, 28) == 6.0
    for bad, match in (
        (([-1.0], 0, 50), "delays"),
        (([1.0], -1, 50), "missed"),
        (([1.0], True, 50), "missed"),
        (([1.0], 0, 101), "q must be <= 100"),
    ):
        with pytest.raises(ParameterError, match=match):
            fm.censored_percentile(*bad)
