"""Fault detection and isolation from measurements at sea: the study of issue 18 (item 4).

Every run is the paper's dive (its reference and initial state, the proposed controller
unless said otherwise) with the controller at 50 Hz, the cited sensor suite
(``sensors="typical"``), in a long-crested JONSWAP sea of the given sea state (head seas)
and a first-order Gauss-Markov current (sigma 0.05 m/s in speed, 0.1 rad in direction,
correlation time 100 s) whose mean speed is fixed or drawn per seed from U(0, 0.5) m/s,
its direction from U(0, 2 pi). A fault starts at 30 s, when the vehicle dives at about
16 m with both thrusters pushing; a faulty run lasts 40 s (10 s after the onset), a
fault-free one 300 s (120 s in the sea-state sweep). Seed ``i``
(``auvblocks.campaign.run_seed``) is the same sea, current path and sensor noise for
every fault and controller of a cell, so the comparisons are paired.

The detection settings. The model-based detector (``ModelBasedDetector``: an EKF of the
heave/pitch loop with the actuators' effectiveness as states, R from the sensor suite,
a one-sided CUSUM on each normalised effectiveness residual, the physical gate
``min_change``, 0.5 s of confirmation) is judged at its defaults (h = 10, gate 0.2,
velocity process noise 1e-6, armed at once) and at the settings of four axes, one changed
at a time: the CUSUM threshold h (THRESHOLDS), the gate (GATES), the observer's velocity
process noise (VELOCITY_NOISES: how much of the unmodelled wave force it lets the
velocities absorb instead of the effectiveness) and the arm time (ARM_TIMES: the start-up
transient of the dive is where the default's false alarms fall); and "tuned", the gate
0.3 and the arm time 10 s together. In the goal and seas parts the loop runs a detector
that never declares (its CUSUM threshold is the largest allowed), and every setting is
replayed offline on the run's record (:func:`auvblocks.faults.detect_offline`, bit for
bit the loop's detector up to its first declaration): the first declaration is all the
detection metrics read -- before the onset it is a false alarm (latched, so the fault
is then not detected), after it the detection, correct when it names the faulty
actuator.

Three parts:

``goal``
    Sea state 2, a 0.2 m/s mean current, every fault: total and 25/50/75 % losses of
    each actuator, the surface stuck, an aft bias of 10 N, an intermittent aft loss;
    and fault-free runs. Against the goal: a 50 % loss detected in <= 2 s at the 95th
    percentile, isolated in >= 95 % of runs, <= 1 false alarm per 10 simulated hours.
``seas``
    Sea states 0-3, the mean current drawn from U(0, 0.5) m/s, 50 % losses of each
    actuator and fault-free runs.
``controllers``
    The paper's two faults (aft thruster lost at 50 s, control surface lost at 25 s,
    300 s runs) with both controllers and, in the loop, the ideal detector of the paper
    (delay 0) or a model-based one (default, and "tuned"), at sea state
    2 with a 0.2 m/s current: how much of the proposed controller's advantage remains
    with a real detector.

Runs are journalled (``DIR/fdi_<part>.jsonl``); a second call with the same ``--out``
runs only what is missing.

    python analysis/fdi.py [--quick] [--parts goal,seas,controllers] [-n N]
        [--seas-seeds K] [--paper-seeds M] [--workers W] [--out DIR]

Writes ``DIR/fdi_<part>.csv`` (one row per run), ``DIR/fdi.json`` (every summary),
``DIR/fdi.png`` (ROC curves) and ``DIR/fdi_tables.md`` (the tables of the write-up).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

HERE = Path(__file__).parent
OUT = HERE / "out" / "fdi"
SEED = 2023
ONSET = 30.0
FAULTY_DURATION = 40.0
FREE_DURATION = 300.0
SEAS_FREE_DURATION = 120.0  # the fault-free runs of the sea-state sweep
WINDOW = 2.0  # the goal's detection delay [s], and the ROC's window after the onset
ACTUATORS = ("front", "aft", "surface")
#: the detector settings replayed: the CUSUM threshold h (the default 10), the physical
#: gate min_change (0.2), the observer's velocity process noise (1e-6) and the arm time
#: (0 s), one at a time; and "tuned", the gate and the arm time changed together
THRESHOLDS = (1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1000.0)
GATES = (0.05, 0.1, 0.15, 0.2, 0.3, 0.4)
VELOCITY_NOISES = (1e-6, 1e-5, 1e-4, 1e-3)
ARM_TIMES = (0.0, 5.0, 10.0, 20.0)
DEFAULT = (10.0, 0.2, 1e-6, 0.0)
#: label -> (h, gate, velocity noise, arm time); "default" is the detector's defaults
CONFIGS = {"default": DEFAULT}
CONFIGS.update({f"h{h:g}": (h, 0.2, 1e-6, 0.0) for h in THRESHOLDS if h != 10.0})
CONFIGS.update({f"g{g:g}": (10.0, g, 1e-6, 0.0) for g in GATES if g != 0.2})
CONFIGS.update({f"v{v:g}": (10.0, 0.2, v, 0.0) for v in VELOCITY_NOISES if v != 1e-6})
CONFIGS.update({f"a{a:g}": (10.0, 0.2, 1e-6, a) for a in ARM_TIMES if a != 0.0})
CONFIGS["tuned"] = (10.0, 0.3, 1e-6, 10.0)
AXES = {
    "h": [f"h{h:g}" if h != 10.0 else "default" for h in THRESHOLDS],
    "gate": [f"g{g:g}" if g != 0.2 else "default" for g in GATES],
    "velocity_noise": [f"v{v:g}" if v != 1e-6 else "default" for v in VELOCITY_NOISES],
}
AXIS_VALUES = {"h": THRESHOLDS, "gate": GATES, "velocity_noise": VELOCITY_NOISES}
#: the faults whose ROCs are drawn
ROC_FAULTS = ("front_50", "aft_50", "surface_50")
#: the detector in the loop of the goal and seas parts: it never declares (its CUSUM
#: threshold is the largest allowed), so the replays see the loop no declaration changed
SILENT_H = 1e6
GOAL = {"delay_p95_s": 2.0, "isolation": 0.95, "false_alarms_per_10h": 1.0}


def faults() -> dict[str, tuple[str | None, int | None]]:
    """Label -> (fault spec at ONSET, index of the faulty actuator); None: fault-free."""
    out: dict[str, tuple[str | None, int | None]] = {"none": (None, None)}
    for i, act in enumerate(ACTUATORS):
        for loss in (25, 50, 75, 100):
            out[f"{act}_{loss}"] = (f"loss:{act}:{1 - loss / 100:g}@{ONSET:g}", i)
    out["surface_stuck"] = (f"stuck:surface@{ONSET:g}", 2)
    out["aft_bias"] = (f"bias:aft:10@{ONSET:g}", 1)
    windows = ",".join(f"{ONSET + 3 * k:g}-{ONSET + 3 * k + 1.5:g}" for k in range(4))
    out["aft_intermittent"] = (f"intermittent:aft@{windows}", 1)
    return out


FAULTS = faults()


def run_seed(i: int) -> int:
    from auvblocks.campaign import run_seed as rs

    return rs(SEED, i)


def mean_current(i: int, fixed: float | None) -> tuple[float, float]:
    """Seed i's mean current speed [m/s] (fixed, or U(0, 0.5)) and direction U(0, 2 pi)."""
    from auvblocks.model.random import stream_key, uniforms

    speed, direction = uniforms(stream_key(SEED, "fdi_study", "current"), [2 * i, 2 * i + 1])
    return (0.5 * float(speed) if fixed is None else fixed), 2 * math.pi * float(direction)


def _key(case: dict) -> tuple:
    """What identifies a run of the study."""
    return tuple(
        case.get(k)
        for k in ("part", "sample", "fault", "sea_state", "current", "controller", "detector")
    )


def detector(label: str):
    """The model-based detector of a CONFIGS label (R from the typical sensors)."""
    import auvblocks as ab
    from auvblocks.faults import ModelBasedDetector
    from auvblocks.model.decisions import Cusum
    from auvblocks.model.observer import EffectivenessObserver

    h, gate, vn, arm = CONFIGS[label]
    det = ModelBasedDetector(
        observer=EffectivenessObserver(velocity_noise=vn),
        decision=Cusum(0.5, h, two_sided=False),
        min_change=gate,
        arm_time=arm,
    )
    return det.for_sensors(ab.typical_sensors())


def run(case: dict) -> dict:
    """One run: the paper's metrics, and the detection of every replayed setting.

    ``case["detector"]``: ``"silent"`` (goal and seas: the loop's detector never
    declares; every CONFIGS setting is replayed offline, exact up to its first
    declaration, which is all the detection metrics read), ``"ideal"`` (the paper's
    oracle, no delay) or a CONFIGS label (that detector in the loop, reconfiguring).
    """
    import auvblocks as ab
    from auvblocks.faults import Detector, ModelBasedDetector, detect_offline
    from auvblocks.model.decisions import Cusum
    from auvblocks.sea import Current, Waves, sea_state
    from auvblocks.sim.metrics import paper_metrics

    start = time.perf_counter()
    spec, actuator = FAULTS[case["fault"]] if case["fault"] in FAULTS else (None, None)
    kw: dict = {}
    if case.get("paper_fault"):
        kw = {"fault": case["paper_fault"], "fault_time": case["paper_time"]}
        actuator = {"aft": 1, "surface": 2}[case["paper_fault"]]
    elif spec is not None:
        kw = {"faults": spec}
    label = case["detector"]
    if label == "silent":
        det = ModelBasedDetector(decision=Cusum(0.5, SILENT_H, two_sided=False))
    elif label == "ideal":
        det = Detector(delay=0.0)
    else:
        det = detector(label)
    speed, direction = mean_current(case["sample"], case["current"])
    hs, tp = sea_state(case["sea_state"])
    waves = None if hs == 0.0 else Waves(Hs=hs, Tp=tp, heading=math.pi)
    current = Current(
        speed=speed,
        direction=direction,
        speed_sigma=0.05,
        direction_sigma=0.1,
        time_constant=100.0,
    )
    sc = ab.Scenario(
        controller=case["controller"],
        detector=det,
        controller_rate=50.0,
        sensors="typical",
        seed=run_seed(case["sample"]),
        current=current,
        waves=waves,
        duration=case["duration"],
        dt=0.02,
        **kw,
    )
    row = dict(case, current_speed=speed, current_direction=direction, Hs=hs, Tp=tp)
    try:
        r = ab.simulate(sc)
    except ab.SimulationError as exc:
        row.update(status="error", error=str(exc), wall_s=time.perf_counter() - start)
        return row
    d = r.detection
    onset = d.fault_time
    row.update(status="ok", error="", onset=onset, true_actuator=actuator)
    m = paper_metrics(r)
    for name in ("depth_rms_m", "pitch_rms_deg", "pitch_post_fault_peak_deg"):
        row[name] = getattr(m, name, None)
    if label == "silent":
        row["silent_declared"] = d.detection_time is not None or d.false_alarms > 0
        for c in CONFIGS:
            rec = detect_offline(detector(c), r)
            declared = (rec.k_hat < 1.0).any(axis=1)
            if declared.any():
                i = int(np.argmax(declared))
                row[f"t_{c}"] = float(rec.time[i])
                row[f"iso_{c}"] = int(np.argmin(rec.k_hat[i]))
            else:
                row[f"t_{c}"], row[f"iso_{c}"] = None, None
    else:  # the loop's own detection
        early = d.false_alarms > 0
        row["t_loop"] = d.false_alarm_time if early else d.detection_time
        row["iso_loop"] = None if early else d.isolated_actuator
    row["wall_s"] = time.perf_counter() - start
    return row


#: the in-loop detectors of the controllers part (the ideal one and two real ones)
LOOP_DETECTORS = ("ideal", "default", "tuned")


def cases(part: str, n: int, quick: bool) -> list[dict]:
    """The runs of one part (see the module docstring)."""
    out = []

    def add(fault, state, current, controller="proposed", detector="silent", **extra):
        free = extra.pop("free_duration", FREE_DURATION)
        duration = extra.pop("duration", free if fault == "none" else FAULTY_DURATION)
        if quick and "paper_fault" not in extra:
            duration = min(duration, 40.0)
        for i in range(n):
            out.append(
                dict(
                    part=part,
                    sample=i,
                    fault=fault,
                    sea_state=state,
                    current=current,
                    controller=controller,
                    detector=detector,
                    duration=duration,
                    **extra,
                )
            )

    if part == "goal":
        labels = ("none", "aft_50") if quick else tuple(FAULTS)
        for f in labels:
            add(f, 2, 0.2)
    elif part == "seas":
        for state in (0, 2) if quick else (0, 1, 2, 3):
            for f in ("none", *ROC_FAULTS):
                add(f, state, None, free_duration=SEAS_FREE_DURATION)
    elif part == "controllers":
        paper = {"aft": 50.0, "surface": 25.0}
        for fault, at in paper.items():
            for controller in ("baseline", "proposed"):
                for det in LOOP_DETECTORS:
                    add(
                        f"paper_{fault}",
                        2,
                        0.2,
                        controller,
                        det,
                        paper_fault=fault,
                        paper_time=at,
                        duration=60.0 if quick else 300.0,
                    )
    else:
        raise SystemExit(f"unknown part {part!r}: goal, seas, controllers")
    return out


def _q(v, q):
    v = np.asarray([x for x in v if x is not None and np.isfinite(x)], dtype=float)
    return float(np.quantile(v, q)) if v.size else None


def _col(g: pd.DataFrame, name: str) -> np.ndarray:
    return pd.to_numeric(g[name], errors="coerce").to_numpy(float)


def detection(g: pd.DataFrame, config: str) -> dict:
    """Detection metrics of one cell's runs for one setting (``"loop"``: the loop's own).

    A run's first declaration (time, actuator) is what counts: before the onset (or in
    a fault-free run) it is a false alarm, and being latched it leaves the fault itself
    undetected; at or after the onset it is the detection, correct when it names the
    faulty actuator. A missed run counts as an infinite delay in the percentiles.
    """
    ok = g[g["status"] == "ok"]
    t = _col(ok, f"t_{config}")
    onset = _col(ok, "onset")
    dur = _col(ok, "duration")
    free = np.isnan(onset)
    declared = ~np.isnan(t)
    false = declared & (free | (t < np.where(free, np.inf, onset)))
    # monitored fault-free time: up to the first false alarm, the end, or the onset
    end = np.where(free, dur, onset)
    monitored = np.where(false, t, end)
    out = {
        "runs": int(len(g)),
        "errors": int((g["status"] != "ok").sum()),
        "false_alarm_runs": int(false.sum()),
        "monitored_h": float(monitored.sum() / 3600.0),
    }
    out["false_alarms_per_10h"] = (
        10.0 * out["false_alarm_runs"] / out["monitored_h"] if out["monitored_h"] else None
    )
    f = ~free
    if f.any():
        tf, of = t[f], onset[f]
        det = ~np.isnan(tf) & (tf >= of)
        delay = np.where(det, tf - of, np.inf)
        iso = _col(ok, f"iso_{config}")[f]
        true = _col(ok, "true_actuator")[f]
        correct = det & (iso == true)
        out.update(
            faulty_runs=int(f.sum()),
            declared_before_onset=int((~np.isnan(tf) & (tf < of)).sum()),
            detected=int(det.sum()),
            within_2s=int((delay <= WINDOW).sum()),
            delay_median_s=float(np.quantile(delay, 0.5, method="inverted_cdf")),
            delay_p95_s=float(np.quantile(delay, 0.95, method="inverted_cdf")),
            isolation_rate=float(correct.mean()),
            confusion={
                str(int(k)): int(v)
                for k, v in zip(*np.unique(iso[det], return_counts=True), strict=True)
            },
        )
    return out


def goals(free: dict, faulty: dict) -> dict:
    """The issue's three goals for one fault and setting: met or not, with the figures."""
    p95, iso = faulty.get("delay_p95_s"), faulty.get("isolation_rate")
    fa = free.get("false_alarms_per_10h")
    return {
        "delay_p95_s": p95,
        "isolation_rate": iso,
        "false_alarms_per_10h": fa,
        "delay_met": p95 is not None and p95 <= GOAL["delay_p95_s"],
        "isolation_met": iso is not None and iso >= GOAL["isolation"],
        "false_alarms_met": fa is not None and fa <= GOAL["false_alarms_per_10h"],
    }


def roc(free: pd.DataFrame, faulty: pd.DataFrame, axis: str) -> dict:
    """ROC over one setting's axis: per value, the share of fault-free runs with a false
    alarm and the share of faulty runs detected (correctly or not) within 2 s; the AUC
    of the points closed by (0, 0) and (1, 1)."""
    from auvblocks.sim.fdi_metrics import auc

    fa, det = [], []
    for c in AXES[axis]:
        a, b = detection(free, c), detection(faulty, c)
        fa.append(a["false_alarm_runs"] / max(a["runs"] - a["errors"], 1))
        det.append(b.get("within_2s", 0) / max(b.get("faulty_runs", 0), 1))
    fa, det = np.array(fa), np.array(det)
    o = np.argsort(fa, kind="stable")
    return {
        "axis": axis,
        "values": list(AXIS_VALUES[axis]),
        "false_alarm": fa.tolist(),
        "detection": det.tolist(),
        "auc": auc(np.r_[0.0, fa[o], 1.0], np.r_[0.0, det[o], 1.0]),
    }


def summarise(dfs: dict[str, pd.DataFrame]) -> dict:
    res: dict = {}
    for part in ("goal", "seas"):
        if part not in dfs:
            continue
        df = dfs[part]
        silent = df.get("silent_declared")
        res[f"{part}_silent_declared"] = (
            int(silent.fillna(False).astype(bool).sum()) if (silent is not None) else 0
        )
        for state, g in df.groupby("sea_state"):
            key = "goal" if part == "goal" else f"seas|{state}"
            free = g[g["fault"] == "none"]
            cell: dict = {"settings": {}, "roc": {}, "goals": {}}
            for c in CONFIGS:
                per = {f: detection(x, c) for f, x in g.groupby("fault")}
                # false alarms over all of the cell's fault-free time (runs and pre-onset)
                per["all_fault_free_time"] = detection(g, c)
                cell["settings"][c] = per
                # the false-alarm rate from the fault-free runs alone: with common random
                # numbers a faulty run is the fault-free run of its seed until the onset
                cell["goals"][c] = {
                    f: goals(per.get("none", {}), per[f]) for f in ROC_FAULTS if f in per
                }
            for f in ROC_FAULTS:
                x = g[g["fault"] == f]
                if len(x) and len(free):
                    for ax in AXES:
                        cell["roc"][f"{f}|{ax}"] = roc(free, x, ax)
            res[key] = cell
    if "controllers" in dfs:
        c = dfs["controllers"]
        res["controllers"] = {}
        for (fault, ctrl, det), g in c.groupby(["fault", "controller", "detector"]):
            ok = g[g["status"] == "ok"]
            r = {"runs": int(len(g)), "errors": int((g["status"] != "ok").sum())}
            for m in ("depth_rms_m", "pitch_rms_deg", "pitch_post_fault_peak_deg"):
                r[m] = {"median": _q(_col(ok, m), 0.5), "p95": _q(_col(ok, m), 0.95)}
            if det != "ideal":
                t = _col(ok, "t_loop") - _col(ok, "onset")
                r["delay"] = {"median": _q(t, 0.5), "p95": _q(t, 0.95)}
                r["isolation_rate"] = float(
                    (_col(ok, "iso_loop") == _col(ok, "true_actuator")).mean()
                )
            res["controllers"].setdefault(fault, {}).setdefault(ctrl, {})[det] = r
        res["controllers_paired"] = {}
        for fault, g in c[c["status"] == "ok"].groupby("fault"):
            p = {}
            for det in LOOP_DETECTORS:
                x = g[g["detector"] == det].pivot(
                    index="sample", columns="controller", values="pitch_rms_deg"
                )
                x = x.apply(pd.to_numeric, errors="coerce").dropna()
                if not len(x):
                    continue
                p[det] = {
                    "pairs": int(len(x)),
                    "proposed_lower": int((x["proposed"] < x["baseline"]).sum()),
                    "median_advantage_deg": float(np.median(x["baseline"] - x["proposed"])),
                }
            res["controllers_paired"][fault] = p
    return res


def _f(v, fmt=".3g"):
    if isinstance(v, float) and math.isinf(v):
        return "∞"  # a percentile past the missed runs
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, fmt)


def _pct(v):
    return "-" if v is None else f"{100 * v:.1f} %"


def tables(res: dict) -> str:
    lines = []
    if "goal" in res:
        for setting in ("default", "a20", "tuned"):
            d = res["goal"]["settings"][setting]
            h, gate, vn, arm = CONFIGS[setting]
            lines += [
                f"**{setting}** (h {h:g}, gate {gate:g}, velocity noise {vn:g}, armed at "
                f"{arm:g} s), sea state 2, 0.2 m/s:",
                "",
                "| fault | runs | diverged | declared before onset | detected | within 2 s |"
                " delay median / p95 (s) | correctly isolated |",
                "|---|---|---|---|---|---|---|---|",
            ]
            for f in FAULTS:
                if f == "none" or f not in d:
                    continue
                r = d[f]
                lines.append(
                    f"| {f} | {r['runs']} | {r['errors']} | {r['declared_before_onset']} | "
                    f"{r['detected']} | {r['within_2s']} | {_f(r['delay_median_s'])} / "
                    f"{_f(r['delay_p95_s'])} | {_pct(r['isolation_rate'])} |"
                )
            lines.append("")
        d = res["goal"]["settings"]["default"]
        n = d.get("none", {})
        lines += [
            "",
            f"Default detector: {n.get('runs')} fault-free runs of {FREE_DURATION:g} s, "
            f"{n.get('false_alarm_runs')} with a false alarm in {n.get('monitored_h', 0):.2f} "
            f"h monitored = {_f(n.get('false_alarms_per_10h'))} per 10 h. (With common random "
            f"numbers a faulty run is its seed's fault-free run until the onset, so the runs "
            f"declared before the onset are the same seeds in every fault.)",
            "",
        ]
    for key in [k for k in res if k == "goal" or k.startswith("seas|")]:
        cell = res[key]
        title = (
            "sea state 2, 0.2 m/s"
            if key == "goal"
            else (f"sea state {key.split('|')[1]}, U(0, 0.5) m/s")
        )
        lines += [
            f"**Goals, {title}** (p95 delay <= 2 s, isolation >= 95 %, <= 1 false alarm per"
            " 10 h; a missed run counts as an infinite delay: ∞ is more than 5 % missed)",
            "",
            "| setting (h, gate, velocity noise, arm time) | false alarms per 10 h |"
            " front 50 %: p95 / isolated | aft 50 %: p95 / isolated |"
            " surface 50 %: p95 / isolated | all three goals |",
            "|---|---|---|---|---|---|",
        ]
        for c, gs in cell["goals"].items():
            if not gs:
                continue
            h, gate, vn, arm = CONFIGS[c]
            fa = next(iter(gs.values()))["false_alarms_per_10h"]
            parts = []
            met = True
            for f in ROC_FAULTS:
                x = gs.get(f)
                if x is None:
                    parts.append("-")
                    continue
                parts.append(f"{_f(x['delay_p95_s'])} s / {_pct(x['isolation_rate'])}")
                met &= x["delay_met"] and x["isolation_met"] and x["false_alarms_met"]
            lines.append(
                f"| {c} ({h:g}, {gate:g}, {vn:g}, {arm:g} s) | {_f(fa)} | "
                + " | ".join(parts)
                + f" | {'met' if met else 'not met'} |"
            )
        lines.append("")
        lines += ["| 50 % loss | AUC over h | over the gate | over the velocity noise |"]
        lines.append("|---|---|---|---|")
        for f in ROC_FAULTS:
            aucs = [cell["roc"].get(f"{f}|{ax}", {}).get("auc") for ax in AXES]
            lines.append(f"| {f} | " + " | ".join(_f(a, ".3f") for a in aucs) + " |")
        lines.append("")
    if "controllers" in res:
        lines += [
            "| fault | controller | detector | pitch RMS median / p95 (deg) |"
            " post-fault peak median / p95 (deg) | delay median (s) | isolated |",
            "|---|---|---|---|---|---|---|",
        ]
        for fault, cs in res["controllers"].items():
            for ctrl, ds in cs.items():
                for det, r in ds.items():
                    dl = r.get("delay", {})
                    lines.append(
                        f"| {fault} | {ctrl} | {det} | {_f(r['pitch_rms_deg']['median'])} / "
                        f"{_f(r['pitch_rms_deg']['p95'])} | "
                        f"{_f(r['pitch_post_fault_peak_deg']['median'])} / "
                        f"{_f(r['pitch_post_fault_peak_deg']['p95'])} | "
                        f"{_f(dl.get('median'))} | {_pct(r.get('isolation_rate'))} |"
                    )
        lines += ["", "| fault | detector | pairs | proposed lower | median advantage (deg) |"]
        lines.append("|---|---|---|---|---|")
        for fault, p in res["controllers_paired"].items():
            for det, r in p.items():
                lines.append(
                    f"| {fault} | {det} | {r['pairs']} | {r['proposed_lower']} | "
                    f"{_f(r['median_advantage_deg'])} |"
                )
    return "\n".join(lines) + "\n"


def figure(res: dict, path: Path) -> None:
    cells = [k for k in res if k == "goal" or k.startswith("seas|")]
    if not cells:
        return
    fig, axes = plt.subplots(
        1, len(AXES), figsize=(3.8 * len(AXES), 3.4), squeeze=False, sharey=True
    )
    rocs = res.get("goal", res[cells[0]])["roc"]
    for ax, axis in zip(axes[0], AXES, strict=True):
        for f in ROC_FAULTS:
            r = rocs.get(f"{f}|{axis}")
            if not r:
                continue
            o = np.argsort(r["false_alarm"], kind="stable")
            ax.plot(
                np.asarray(r["false_alarm"])[o],
                np.asarray(r["detection"])[o],
                "-o",
                ms=3,
                label=f"{f} (AUC {r['auc']:.3f})",
            )
        ax.plot([0, 1], [0, 1], ":", color="0.6")
        ax.set_xlabel("fault-free runs with a false alarm")
        ax.set_title(f"over the {axis.replace('_', ' ')}", fontsize=9)
        ax.legend(fontsize=7)
    axes[0][0].set_ylabel("faults detected within 2 s")
    fig.suptitle("ROC, " + ("sea state 2, 0.2 m/s" if "goal" in res else cells[0]), fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="CI smoke run: 2 seeds, short runs")
    p.add_argument("--parts", default="goal,seas,controllers")
    p.add_argument("-n", type=int, default=500, help="seeds per cell of the goal part (500)")
    p.add_argument("--seas-seeds", type=int, default=None, help="seeds per seas cell (-n)")
    p.add_argument("--paper-seeds", type=int, default=100, help="seeds per controllers cell")
    p.add_argument("--workers", type=int, default=None, help="processes (default: cores)")
    p.add_argument("--out", type=Path, default=OUT)
    p.add_argument(
        "--summarise-only",
        action="store_true",
        help="run nothing: summarise the parts' tables already in --out",
    )
    args = p.parse_args(argv)
    if args.summarise_only:
        args.parts = ""
    n = 2 if args.quick else args.n
    m = 2 if args.quick else args.paper_seeds
    args.out.mkdir(parents=True, exist_ok=True)
    dfs, cost = {}, {}
    workers = args.workers or os.cpu_count() or 1
    with ProcessPoolExecutor(max_workers=workers) as pool:
        for part in [x for x in args.parts.split(",") if x]:
            k = {"controllers": m, "seas": n if args.seas_seeds is None else args.seas_seeds}
            todo = cases(part, 2 if args.quick else k.get(part, n), args.quick)
            journal = args.out / f"fdi_{part}.jsonl"
            done = {}
            if journal.exists() and not args.quick:  # resume: the runs already journalled
                for line in journal.read_text().splitlines():
                    try:
                        row = json.loads(line)
                    except json.JSONDecodeError:
                        continue  # a torn last line
                    done[_key(row)] = row
            else:
                journal.write_text("")
            start = time.perf_counter()
            rest = [c for c in todo if _key(c) not in done]
            with journal.open("a") as fh:
                futures = [pool.submit(run, c) for c in rest]
                for fut in as_completed(futures):
                    row = fut.result()
                    done[_key(row)] = row
                    fh.write(json.dumps(row) + "\n")
                    fh.flush()
            wall = time.perf_counter() - start
            df = pd.DataFrame([done[_key(c)] for c in todo])
            df.to_csv(args.out / f"fdi_{part}.csv", index=False)
            dfs[part] = df
            cost[part] = {
                "runs": len(todo),
                "run_now": len(rest),
                "wall_s": wall,
                "mean_run_s": float(df["wall_s"].mean()),
                "errors": int((df["status"] != "ok").sum()),
            }
            print(f"{part}: {len(todo)} runs ({len(rest)} now) in {wall:.0f} s", flush=True)
    # the parts not run now, from their tables of an earlier call
    for part in ("goal", "seas", "controllers"):
        f = args.out / f"fdi_{part}.csv"
        if part not in dfs and f.exists() and not args.quick:
            dfs[part] = pd.read_csv(f)
    res = summarise(dfs)
    old = args.out / "fdi.json"
    if old.exists() and not args.quick:  # the cost of the parts run by earlier calls
        cost = {**json.loads(old.read_text()).get("cost", {}), **cost}
    res["cost"] = cost
    res["run_settings"] = {
        "seeds": n,
        "seas_seeds": args.seas_seeds,
        "paper_seeds": m,
        "workers": workers,
        "quick": args.quick,
    }
    (args.out / "fdi.json").write_text(json.dumps(res, indent=2))
    figure(res, args.out / "fdi.png")
    (args.out / "fdi_tables.md").write_text(tables(res))
    print(tables(res))
    return res


if __name__ == "__main__":
    main()
