"""Fault detection and isolation from measurements at sea: the study of issue 18 (item 4).

Every run is the paper's dive (its reference and initial state, the proposed controller
unless said otherwise) with the controller and the model-based detector at 50 Hz on the
same computer (``controller_rate=50``, ``ModelBasedDetector()`` at its defaults: CUSUM
drift 0.5, threshold 10, gate 0.2, 0.5 s confirmation; the observer's R from the
sensors), the cited sensor suite (``sensors="typical"``), in a long-crested JONSWAP sea
of the given sea state (head seas) and a first-order Gauss-Markov current (sigma 0.05
m/s in speed, 0.1 rad in direction, correlation time 100 s) whose mean speed is fixed or
drawn per seed from U(0, 0.5) m/s, its direction from U(0, 2 pi). A fault starts at
30 s, when the vehicle is diving at about 16 m with both thrusters pushing; a faulty run
lasts 40 s (10 s after the onset), a fault-free one 300 s (120 s in the sea-state sweep).
Seed ``i`` (``auvblocks.campaign.run_seed``) is the
same sea, current path and sensor noise for every fault and controller of a cell, so
the comparisons are paired.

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
    300 s runs) with both controllers, the ideal detector of the paper (delay 0) and
    the model-based one, at sea state 2 with a 0.2 m/s current: how much of the
    proposed controller's advantage remains with a real detector.

For the ROCs over the CUSUM threshold h (THRESHOLDS, at the gate 0.2) and over the physical
gate min_change (GATES, at h = 10), the records of the fault-free runs
and of the 50 % losses are replayed through the same detector offline at each value
(:func:`auvblocks.faults.detect_offline`), gate and confirmation included: a point is the
share of fault-free runs with a declaration and the share of faulty runs declared within
2 s of the onset. How often the replay at the loop's own setting agrees with the loop's
outcome is reported beside it. Runs are journalled (``DIR/fdi_<part>.jsonl``); a second
call with the same ``--out`` runs only what is missing.

    python analysis/fdi.py [--quick] [--parts goal,seas,controllers] [-n N]
        [--paper-seeds M] [--workers W] [--out DIR]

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
#: the CUSUM thresholds of the ROC (the detector's default is 10)
THRESHOLDS = (1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1000.0)
#: the physical gates min_change of the second ROC (at the default h = 10)
GATES = (0.05, 0.1, 0.15, 0.2, 0.3, 0.4)
#: the replays: label -> (CUSUM threshold, gate); h = 10 at gate 0.2 is the loop's own
REPLAYS = {f"h{h:g}": (h, 0.2) for h in THRESHOLDS}
REPLAYS.update({f"g{g:g}": (10.0, g) for g in GATES if g != 0.2})
AXES = {
    "h": [f"h{h:g}" for h in THRESHOLDS],
    "gate": [f"g{g:g}" if g != 0.2 else "h10" for g in GATES],
}
AXIS_VALUES = {"h": THRESHOLDS, "gate": GATES}
#: the faults whose ROC is drawn (their runs, and the fault-free ones, are replayed)
ROC_FAULTS = ("front_50", "aft_50", "surface_50")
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


def run(case: dict) -> dict:
    """One run: the in-loop detection metrics, the offline scores, the paper's metrics."""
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
    elif spec is not None:
        kw = {"faults": spec}
    model_based = case["detector"] == "model-based"
    det = ModelBasedDetector() if model_based else Detector(delay=0.0)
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
    row.update(
        status="ok",
        error="",
        onset=onset,
        detection_time=d.detection_time,
        delay=d.reconfiguration_window_s,
        isolated=d.isolated_actuator,
        true_actuator=actuator,
        false_alarms=d.false_alarms,
        monitored_s=float(case["duration"] if onset is None else onset),
    )
    m = paper_metrics(r)
    for name in ("depth_rms_m", "pitch_rms_deg", "pitch_post_fault_peak_deg"):
        row[name] = getattr(m, name, None)
    if model_based and case.get("replay", True):
        # the same detector replayed offline at each CUSUM threshold of the ROC: did it
        # declare a fault before the onset (a false alarm), within 2 s after it?
        for j, (h, gate) in REPLAYS.items():
            det = ModelBasedDetector(
                decision=Cusum(0.5, float(h), two_sided=False), min_change=gate
            )
            rec = detect_offline(det.for_sensors(ab.typical_sensors()), r)
            declared = (rec.k_hat < 1.0).any(axis=1)
            before = declared if onset is None else declared & (rec.time < onset)
            row[f"fa_{j}"] = bool(before.any())
            if onset is not None:
                w = (rec.time >= onset) & (rec.time <= onset + WINDOW)
                row[f"det_{j}"] = bool((declared & w).any() and not before.any())
    row["wall_s"] = time.perf_counter() - start
    return row


def cases(part: str, n: int, quick: bool) -> list[dict]:
    """The runs of one part (see the module docstring)."""
    out = []

    def add(fault, state, current, controller="proposed", detector="model-based", **extra):
        free = extra.pop("free_duration", FREE_DURATION)
        duration = extra.pop("duration", free if fault == "none" else FAULTY_DURATION)
        extra.setdefault("replay", fault == "none" or fault in ROC_FAULTS)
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
            for f in ("none", "front_50", "aft_50", "surface_50"):
                add(f, state, None, free_duration=SEAS_FREE_DURATION)
    elif part == "controllers":
        paper = {"aft": 50.0, "surface": 25.0}
        for fault, at in paper.items():
            for controller in ("baseline", "proposed"):
                for detector in ("ideal", "model-based"):
                    add(
                        f"paper_{fault}",
                        2,
                        0.2,
                        controller,
                        detector,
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


def cell_summary(g: pd.DataFrame) -> dict:
    """Detection metrics of one (sea, fault) cell of model-based runs."""
    ok = g[g["status"] == "ok"]
    faulty = ok[ok["onset"].notna()]
    out = {"runs": int(len(g)), "errors": int((g["status"] != "ok").sum())}
    alarms = int(ok["false_alarms"].sum())
    hours = float(ok["monitored_s"].sum()) / 3600.0
    out.update(false_alarms=alarms, monitored_h=hours)
    if len(faulty):
        # a run whose detector declared (wrongly) before the onset has its declaration
        # latched: the fault itself is never detected, whatever the response's delay says
        early = faulty["false_alarms"] > 0
        detected = faulty["delay"].notna() & ~early
        delays = faulty.loc[detected, "delay"].to_numpy(float)
        # a run not detected counts as an infinite delay in the percentiles
        all_delays = np.where(detected, faulty["delay"].fillna(np.inf), np.inf)
        isolated = (faulty["isolated"] == faulty["true_actuator"]) & detected
        out.update(
            declared_before_onset=int(early.sum()),
            detected=int(detected.sum()),
            missed=int((~detected).sum()),
            detected_within_2s=int((all_delays <= WINDOW).sum()),
            delay_median_s=float(np.quantile(all_delays, 0.5, method="inverted_cdf")),
            delay_p95_s=float(np.quantile(all_delays, 0.95, method="inverted_cdf")),
            delay_median_detected_s=float(np.median(delays)) if delays.size else None,
            isolated=int(isolated.sum()),
            isolation_rate=float(isolated.mean()),
            confusion={
                str(k): int(v)
                for k, v in faulty.loc[detected, "isolated"].value_counts().sort_index().items()
            },
        )
    return out


def roc(free: pd.DataFrame, faulty: pd.DataFrame, axis: str = "h") -> dict:
    """ROC over the CUSUM threshold (``axis="h"``) or the gate (``"gate"``), from the
    offline replays, and its AUC.

    A point per value: the fraction of fault-free runs with a declaration, the fraction
    of faulty runs declared within 2 s of the onset; closed by (0, 0) and (1, 1) for the
    AUC.
    """
    from auvblocks.sim.fdi_metrics import auc

    f0 = free[free["status"] == "ok"]
    f1 = faulty[faulty["status"] == "ok"]
    labels = AXES[axis]
    if not len(f0) or not len(f1) or f"det_{labels[0]}" not in f1:
        return {}
    fa = np.array([f0[f"fa_{j}"].astype(bool).mean() for j in labels])
    det = np.array([f1[f"det_{j}"].astype(bool).mean() for j in labels])
    order = np.argsort(fa, kind="stable")
    x, y = np.r_[0.0, fa[order], 1.0], np.r_[0.0, det[order], 1.0]
    j0 = labels.index("h10")
    # how often the replay at the loop's own setting agrees with the loop's outcome
    agree0 = (f0["fa_h10"].astype(bool) == (f0["false_alarms"] > 0)).mean()
    in_loop = f1["delay"].notna() & (f1["delay"] <= WINDOW) & (f1["false_alarms"] == 0)
    agree1 = (f1["det_h10"].astype(bool) == in_loop).mean()
    return {
        "axis": axis,
        "values": list(AXIS_VALUES[axis]),
        "false_alarm": fa.tolist(),
        "detection": det.tolist(),
        "auc": auc(x, y),
        "runs": [int(len(f0)), int(len(f1))],
        "at_default": {"false_alarm": float(fa[j0]), "detection": float(det[j0])},
        "replay_agrees_with_loop": {"fault_free": float(agree0), "faulty": float(agree1)},
    }


def summarise(dfs: dict[str, pd.DataFrame]) -> dict:
    res: dict = {}
    if "goal" in dfs:
        g = dfs["goal"]
        free = g[g["fault"] == "none"]
        res["goal"] = {f: cell_summary(x) for f, x in g.groupby("fault")}
        # the false-alarm rate over every run's fault-free time
        ok = g[g["status"] == "ok"]
        hours = float(ok["monitored_s"].sum()) / 3600.0
        res["goal_false_alarms"] = {
            "false_alarms": int(ok["false_alarms"].sum()),
            "monitored_h": hours,
            "per_10h": 10.0 * float(ok["false_alarms"].sum()) / hours if hours else None,
        }
        res["goal_roc"] = {
            f"{f}|{ax}": roc(free, g[g["fault"] == f], ax) for f in ROC_FAULTS for ax in AXES
        }
    if "seas" in dfs:
        s = dfs["seas"]
        res["seas"] = {}
        for state, g in s.groupby("sea_state"):
            free = g[g["fault"] == "none"]
            ok = g[g["status"] == "ok"]
            hours = float(ok["monitored_s"].sum()) / 3600.0
            res["seas"][str(state)] = {
                "cells": {f: cell_summary(x) for f, x in g.groupby("fault")},
                "false_alarms": int(ok["false_alarms"].sum()),
                "monitored_h": hours,
                "roc": {
                    f"{f}|{ax}": roc(free, g[g["fault"] == f], ax)
                    for f in ROC_FAULTS
                    for ax in AXES
                },
            }
    if "controllers" in dfs:
        c = dfs["controllers"]
        res["controllers"] = {}
        for (fault, ctrl, det), g in c.groupby(["fault", "controller", "detector"]):
            ok = g[g["status"] == "ok"]
            r = {"runs": int(len(g)), "errors": int((g["status"] != "ok").sum())}
            for m in ("depth_rms_m", "pitch_rms_deg", "pitch_post_fault_peak_deg", "delay"):
                r[m] = {"median": _q(ok[m], 0.5), "p95": _q(ok[m], 0.95)}
            res["controllers"].setdefault(fault, {}).setdefault(ctrl, {})[det] = r
        # paired: with which detector is the proposed controller's pitch RMS lower
        res["controllers_paired"] = {}
        for fault, g in c[c["status"] == "ok"].groupby("fault"):
            p = {}
            for det in ("ideal", "model-based"):
                x = g[g["detector"] == det].pivot(
                    index="sample", columns="controller", values="pitch_rms_deg"
                )
                x = x.dropna()
                p[det] = {
                    "pairs": int(len(x)),
                    "proposed_lower": int((x["proposed"] < x["baseline"]).sum()),
                    "median_advantage_deg": float(np.median(x["baseline"] - x["proposed"]))
                    if len(x)
                    else None,
                }
            res["controllers_paired"][fault] = p
    return res


def _f(v, fmt=".3g"):
    return "-" if v is None or (isinstance(v, float) and not np.isfinite(v)) else format(v, fmt)


def tables(res: dict) -> str:
    lines = []
    if "goal" in res:
        lines += [
            "| fault | runs | detected | within 2 s | delay median / p95 (s) | isolated |"
            " false alarms (before onset) |",
            "|---|---|---|---|---|---|---|",
        ]
        for f, r in res["goal"].items():
            if f == "none":
                continue
            lines.append(
                f"| {f} | {r['runs']} | {r.get('detected', '-')} | "
                f"{r.get('detected_within_2s', '-')} | {_f(r.get('delay_median_s'))} / "
                f"{_f(r.get('delay_p95_s'))} | {100 * r.get('isolation_rate', 0):.1f} % | "
                f"{r['false_alarms']} in {r['monitored_h']:.2f} h |"
            )
        fa = res["goal_false_alarms"]
        n = res["goal"].get("none", {})
        lines += [
            "",
            f"Fault-free runs: {n.get('runs')} x {FREE_DURATION:g} s, {n.get('false_alarms')} "
            f"false alarms in {n.get('monitored_h', 0):.1f} h. All the cell's fault-free time "
            f"(fault-free runs and the {ONSET:g} s before each onset): "
            f"{fa['false_alarms']} in {fa['monitored_h']:.1f} h = "
            f"{_f(fa['per_10h'])} per 10 h.",
            "",
            "| 50 % loss | ROC over | AUC | points (value: fault-free alarmed / detected in 2 s)"
            " | replay = loop at h = 10, gate 0.2 (fault-free / faulty) |",
            "|---|---|---|---|---|",
        ]
        for key, r in res["goal_roc"].items():
            if r:
                f, ax = key.split("|")
                pts = ", ".join(
                    f"{v:g}: {100 * a:.1f} / {100 * d:.1f} %"
                    for v, a, d in zip(r["values"], r["false_alarm"], r["detection"], strict=True)
                )
                lines.append(
                    f"| {f} | {'CUSUM h' if ax == 'h' else 'gate'} | {r['auc']:.4f} | {pts} | "
                    f"{100 * r['replay_agrees_with_loop']['fault_free']:.1f} % / "
                    f"{100 * r['replay_agrees_with_loop']['faulty']:.1f} % |"
                )
        lines.append("")
    if "seas" in res:
        lines += [
            "| sea state | fault | runs | within 2 s | delay p95 (s) | isolated | AUC (h / gate) |"
            " false alarms |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for state, s in res["seas"].items():
            for f, r in s["cells"].items():
                if f == "none":
                    continue
                ah = s["roc"].get(f"{f}|h", {}).get("auc")
                ag = s["roc"].get(f"{f}|gate", {}).get("auc")
                lines.append(
                    f"| {state} | {f} | {r['runs']} | {r.get('detected_within_2s', '-')} | "
                    f"{_f(r.get('delay_p95_s'))} | {100 * r.get('isolation_rate', 0):.1f} % | "
                    f"{_f(ah, '.3f')} / {_f(ag, '.3f')} | "
                    f"{s['false_alarms']} in {s['monitored_h']:.1f} h |"
                )
        lines.append("")
    if "controllers" in res:
        lines += [
            "| fault | controller | detector | pitch RMS median / p95 (deg) |"
            " post-fault peak median / p95 (deg) | delay median (s) |",
            "|---|---|---|---|---|---|",
        ]
        for fault, cs in res["controllers"].items():
            for ctrl, ds in cs.items():
                for det, r in ds.items():
                    lines.append(
                        f"| {fault} | {ctrl} | {det} | {_f(r['pitch_rms_deg']['median'])} / "
                        f"{_f(r['pitch_rms_deg']['p95'])} | "
                        f"{_f(r['pitch_post_fault_peak_deg']['median'])} / "
                        f"{_f(r['pitch_post_fault_peak_deg']['p95'])} | "
                        f"{_f(r['delay']['median'])} |"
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
    panels = []
    if res.get("goal_roc"):
        panels.append(("sea state 2, 0.2 m/s", res["goal_roc"]))
    for state, s in res.get("seas", {}).items():
        panels.append((f"sea state {state}, U(0, 0.5) m/s", s["roc"]))
    if not panels:
        return
    fig, axes = plt.subplots(1, len(panels), figsize=(3.6 * len(panels), 3.4), squeeze=False)
    for ax, (title, rocs) in zip(axes[0], panels, strict=True):
        for key, r in rocs.items():
            if r:
                f, axis = key.split("|")
                o = np.argsort(r["false_alarm"], kind="stable")
                ax.plot(
                    np.asarray(r["false_alarm"])[o],
                    np.asarray(r["detection"])[o],
                    "-o" if axis == "h" else "--s",
                    ms=3,
                    label=f"{f}, {'h' if axis == 'h' else 'gate'} (AUC {r['auc']:.3f})",
                )
        ax.plot([0, 1], [0, 1], ":", color="0.6")
        ax.set_xscale("symlog", linthresh=1e-2)
        ax.set_xlabel("fault-free runs alarmed")
        ax.set_ylabel("faults detected within 2 s")
        ax.set_title(title, fontsize=9)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="CI smoke run: 2 seeds, short runs")
    p.add_argument("--parts", default="goal,seas,controllers")
    p.add_argument("-n", type=int, default=500, help="seeds per cell of goal and seas (500)")
    p.add_argument("--paper-seeds", type=int, default=100, help="seeds per controllers cell")
    p.add_argument("--workers", type=int, default=None, help="processes (default: cores)")
    p.add_argument("--out", type=Path, default=OUT)
    args = p.parse_args(argv)
    n = 2 if args.quick else args.n
    m = 2 if args.quick else args.paper_seeds
    args.out.mkdir(parents=True, exist_ok=True)
    dfs, cost = {}, {}
    workers = args.workers or os.cpu_count() or 1
    with ProcessPoolExecutor(max_workers=workers) as pool:
        for part in args.parts.split(","):
            todo = cases(part, m if part == "controllers" else n, args.quick)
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
    res["cost"] = cost
    res["settings"] = {"seeds": n, "paper_seeds": m, "workers": workers, "quick": args.quick}
    (args.out / "fdi.json").write_text(json.dumps(res, indent=2))
    figure(res, args.out / "fdi.png")
    (args.out / "fdi_tables.md").write_text(tables(res))
    print(tables(res))
    return res


if __name__ == "__main__":
    main()
