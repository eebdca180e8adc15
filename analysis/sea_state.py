"""Both controllers at sea: sea states 0-4, 10 m and 50 m, a Gauss-Markov current, faults.

The study of issue 17 (item 7). Every case holds a constant depth (``hold:10`` or
``hold:50``, starting there) at hover in the paper's model (Table 2 vehicle and gains,
C = 0, g = 0) for 300 s, in a long-crested JONSWAP sea of sea state 0 to 4
(:func:`auvblocks.sea.sea_state`: Hs, Tp of the North Atlantic table; head seas, the
waves travelling towards psi = pi) and a first-order Gauss-Markov current whose mean
speed is drawn per sample from U(0, 0.5) m/s and its direction from U(0, 2 pi)
(speed sigma 0.05 m/s, direction sigma 0.1 rad, correlation time 100 s). The faults:
none, the paper's two (aft thruster lost at 50 s, control surface lost at 25 s) and a
partial loss (aft thruster at half effectiveness from 50 s). Sample ``i`` is one sea: its
run seed (:func:`auvblocks.campaign.run_seed`) and its current are the same for both
controllers, every fault and both depths (common random numbers: paired comparisons).

    python analysis/sea_state.py [--quick] [-n N] [--seed S] [--states 0,1,2,3,4]
        [--depths 10,50] [--workers W] [--out DIR] [--cost-only K]

``--cost-only K`` runs K samples of the smallest complete block (every fault, both
controllers, the calmest and the roughest sea state, one depth), prints the measured
cost per run and the projected cost of the full study, and stops. Writes
``DIR/sea_state.{csv,parquet}``, ``DIR/sea_state.json`` (median and 95th percentile of
each metric per fault, controller, sea state and depth; paired win counts; the cost)
``DIR/sea_state.png`` and ``DIR/sea_state_table.md`` (the table of the write-up).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from auvblocks.campaign import monte_carlo, save, sweep  # noqa: E402
from auvblocks.model.random import stream_key, uniforms  # noqa: E402
from auvblocks.sea import sea_state  # noqa: E402

HERE = Path(__file__).parent
OUT = HERE / "out" / "sea_state"

#: fault label -> case parameters (the paper's two faults, a partial loss, none)
FAULTS = {
    "none": {"fault": "none"},
    "aft": {"fault": "aft", "fault_time": 50.0},
    "surface": {"fault": "surface", "fault_time": 25.0},
    "aft_half": {"faults": "loss:aft:0.5@50"},
}
CONTROLLERS = ("baseline", "proposed")
#: the current: mean speed U(0, MAX_CURRENT) per sample, and its Gauss-Markov spread
MAX_CURRENT = 0.5
CURRENT = {"current.speed_sigma": 0.05, "current.direction_sigma": 0.1}
CURRENT["current.time_constant"] = 100.0
HEAD_SEAS = math.pi  # the waves travel towards psi = pi: the vehicle (psi = 0) heads into them
METRICS = [
    ("depth_rms_m", "depth error RMS (m)"),
    ("pitch_rms_deg", "pitch error RMS (deg)"),
    ("pitch_post_fault_peak_deg", "post-fault peak pitch error (deg)"),
]


def sample_current(seed: int, sample: int) -> dict:
    """The current of one sample: mean speed U(0, 0.5) m/s, direction U(0, 2 pi) rad."""
    key = stream_key(seed, "sea_state_study", "current")
    speed, direction = uniforms(key, [2 * sample, 2 * sample + 1])
    return {
        "current.speed": float(MAX_CURRENT * speed),
        "current.direction": float(2 * math.pi * direction),
        **CURRENT,
    }


def cases(
    n: int,
    seed: int,
    states=(0, 1, 2, 3, 4),
    depths=(10.0, 50.0),
    faults=tuple(FAULTS),
    duration: float = 300.0,
) -> list[dict]:
    """n samples x faults x controllers x sea states x depths (one sea per sample)."""
    out = []
    for fault in faults:
        for depth in depths:
            block = monte_carlo(
                n,
                seed,
                uncertain=(),
                seeds=True,
                params={
                    "controller": list(CONTROLLERS),
                    "sea.state": list(states),
                    "waves.heading": HEAD_SEAS,
                    "reference": f"hold:{depth:g}",
                    "x0.z": depth,
                    "duration": duration,
                    **FAULTS[fault],
                },
            )
            for case in block:
                case.update(sample_current(seed, case["sample"]))
            out += block
    return out


def _label(case: dict) -> str:
    """The FAULTS key of a results row (a row without a column holds NaN there)."""
    if isinstance(case.get("faults"), str) and case["faults"]:
        return "aft_half"
    fault = case.get("fault")
    return fault if isinstance(fault, str) else "none"


def summarise(df) -> dict:
    """Median and p95 of each metric per (fault, depth, sea state, controller), paired wins."""
    ok = df[df["status"] == "ok"].copy()
    ok["fault_label"] = [_label(r) for r in ok.to_dict("records")]
    res: dict = {}
    for (fault, depth, state), g in ok.groupby(["fault_label", "x0.z", "sea.state"]):
        r = {}
        for col, _ in METRICS:
            q = {}
            for c in CONTROLLERS:
                v = g.loc[g["controller"] == c, col].dropna()
                q[c] = {
                    "n": int(v.size),
                    "median": float(np.median(v)) if v.size else None,
                    "p95": float(np.quantile(v, 0.95)) if v.size else None,
                }
            b = g[g["controller"] == "baseline"].set_index("sample")[col]
            p = g[g["controller"] == "proposed"].set_index("sample")[col]
            common = b.dropna().index.intersection(p.dropna().index)
            q["proposed_better"] = int((p[common] < b[common]).sum())
            q["pairs"] = int(common.size)
            r[col] = q
        res.setdefault(fault, {}).setdefault(f"{depth:g} m", {})[f"SS{int(state)}"] = r
    failed = df[df["status"] != "ok"]
    res["failed"] = {
        "count": int(len(failed)),
        "by_controller": {str(k): int(v) for k, v in failed["controller"].value_counts().items()},
    }
    return res


def masking(df, metric: str = "pitch_rms_deg") -> dict:
    """Per fault, depth, sea state and controller: the share of seas in which the faulty
    run's ``metric`` exceeds the 95th percentile of the fault-free runs in the same sea
    state and depth. About 0.05 means the fault hides inside what the sea does anyway (a
    threshold at the sea's p95 would flag it no more often than a healthy vehicle); 1 means
    every faulty run stands out."""
    ok = df[df["status"] == "ok"].copy()
    ok["fault_label"] = [_label(r) for r in ok.to_dict("records")]
    out: dict = {}
    for (depth, state, c), g in ok.groupby(["x0.z", "sea.state", "controller"]):
        ref = g.loc[g["fault_label"] == "none", metric].dropna()
        if not ref.size:
            continue
        p95 = float(np.quantile(ref, 0.95))
        for fault in ("aft", "surface", "aft_half"):
            v = g.loc[g["fault_label"] == fault, metric].dropna()
            if v.size:
                cell = out.setdefault(fault, {}).setdefault(f"{depth:g} m", {})
                cell.setdefault(f"SS{int(state)}", {})[c] = float((v > p95).mean())
    return out


def figure(summary: dict, path: Path) -> None:
    """Median (line) and p95 (dashed) of the pitch and depth RMS against the sea state."""
    faults = [f for f in FAULTS if f in summary]
    depths = sorted({d for f in faults for d in summary[f]}, key=lambda s: float(s.split()[0]))
    fig, axes = plt.subplots(
        len(depths) * 2, len(faults), figsize=(3.2 * len(faults), 2.4 * 2 * len(depths)),
        layout="constrained", squeeze=False,
    )  # fmt: skip
    colors = {"baseline": "tab:blue", "proposed": "tab:orange"}
    for j, fault in enumerate(faults):
        for i, depth in enumerate(depths):
            states = summary[fault].get(depth, {})
            xs = sorted(states, key=lambda s: int(s[2:]))
            for k, (col, label) in enumerate(METRICS[:2]):
                ax = axes[2 * i + k, j]
                for c in CONTROLLERS:
                    med = [states[s][col][c]["median"] for s in xs]
                    p95 = [states[s][col][c]["p95"] for s in xs]
                    x = [int(s[2:]) for s in xs]
                    ax.plot(x, med, "o-", color=colors[c], label=f"{c} median")
                    ax.plot(x, p95, "--", color=colors[c], label=f"{c} p95")
                ax.set_title(f"{fault}, {depth}: {label}", fontsize=8)
                ax.set_xlabel("sea state", fontsize=7)
                ax.grid(alpha=0.3)
                ax.tick_params(labelsize=7)
    axes[0, 0].legend(fontsize=6)
    fig.savefig(path, dpi=90)
    plt.close(fig)


def table(summary: dict) -> str:
    """Markdown: median (p95) of each metric, baseline | proposed, and the paired wins."""
    lines = [
        "| fault | depth | sea state | metric | baseline median (p95) | proposed median (p95) "
        "| proposed lower |",
        "|---|---|---|---|---|---|---|",
    ]
    for fault in FAULTS:
        for depth, sts in summary.get(fault, {}).items():
            for state in sorted(sts, key=lambda s: int(s[2:])):
                for col, label in METRICS:
                    q = sts[state][col]
                    if q["baseline"]["median"] is None and q["proposed"]["median"] is None:
                        continue
                    cells = [
                        "-"
                        if q[c]["median"] is None
                        else f"{q[c]['median']:.3g} ({q[c]['p95']:.3g})"
                        for c in CONTROLLERS
                    ]
                    lines.append(
                        f"| {fault} | {depth} | {state[2:]} | {label} | {cells[0]} | {cells[1]} "
                        f"| {q['proposed_better']} / {q['pairs']} |"
                    )
    return "\n".join(lines) + "\n"


def masking_table(summary: dict) -> str:
    """Markdown: the share of faulty runs above the fault-free p95 (pitch RMS | depth RMS)."""
    lines = [
        "| fault | depth | " + " | ".join(f"SS{s} b / p" for s in range(5)) + " |",
        "|---|---|" + "---|" * 5,
    ]
    pitch, depth_ = summary["masking_pitch_rms"], summary["masking_depth_rms"]
    for fault in ("aft", "surface", "aft_half"):
        for depth in pitch.get(fault, {}):
            cells = []
            for s in range(5):
                p = pitch[fault][depth].get(f"SS{s}")
                d = depth_[fault][depth].get(f"SS{s}")
                cells.append(
                    "-" if p is None else " / ".join(f"{p[c]:.2f}, {d[c]:.2f}" for c in CONTROLLERS)
                )
            lines.append(f"| {fault} | {depth} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def cost(k: int, seed: int, states, depth: float, workers: int | None, full: int) -> dict:
    """Measured cost per run on a small complete block, and the projection to ``full`` runs."""
    block = cases(k, seed, states=(min(states), max(states)), depths=(depth,))
    start = time.perf_counter()
    df = sweep(block, progress=False, max_workers=workers)
    wall = time.perf_counter() - start
    per_run = {c: float(df.loc[df["controller"] == c, "wall_time_s"].mean()) for c in CONTROLLERS}
    per_state = {
        f"SS{int(s)}": float(df.loc[df["sea.state"] == s, "wall_time_s"].mean())
        for s in sorted(df["sea.state"].unique())
    }
    # each sea state of the study costs what the measured calm (Hs = 0) or rough one did
    calm, rough = per_state[f"SS{min(states)}"], per_state[f"SS{max(states)}"]
    heights = {s: sea_state(s)[0] for s in states}
    mean = float(np.mean([calm if heights[s] == 0 else rough for s in states]))
    cores = workers or os.cpu_count() or 1
    return {
        "runs": int(len(df)),
        "failed": int((df["status"] != "ok").sum()),
        "wall_s": wall,
        "mean_run_s": float(df["wall_time_s"].mean()),
        "projected_mean_run_s": mean,
        "per_controller_s": per_run,
        "per_sea_state_s": per_state,
        "full_study_runs": full,
        "projected_cpu_h": full * mean / 3600,
        "projected_wall_h_on": {str(cores): full * mean / 3600 / cores},
    }


def main(argv: list[str] | None = None):
    """Run the study (or only measure its cost); return the summary dict."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="CI smoke run: 2 samples, 60 s")
    p.add_argument("-n", type=int, default=200, help="samples (seas) per combination (200)")
    p.add_argument("--seed", type=int, default=2023)
    p.add_argument("--states", default="0,1,2,3,4", help="sea states (0,1,2,3,4)")
    p.add_argument("--depths", default="10,50", help="depths [m] (10,50)")
    p.add_argument("--duration", type=float, default=300.0, help="horizon [s] (300)")
    p.add_argument("--out", type=Path, default=OUT)
    p.add_argument("--figure", type=Path, help="also write the figure here")
    p.add_argument("--workers", type=int, default=None, help="local processes (default: cores)")
    p.add_argument("--cost-only", type=int, metavar="K", help="measure K samples' cost, stop")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument(
        "--campaign",
        type=Path,
        help="campaign folder: each run is journalled there as it ends, and a second call "
        "with the same folder resumes it (auvblocks.campaign.sweep's out= and resume=)",
    )
    args = p.parse_args(argv)
    states = [int(s) for s in args.states.split(",")]
    depths = [float(d) for d in args.depths.split(",")]
    n, duration = args.n, args.duration
    if args.quick:
        n, states, depths, duration = 2, [0, 3], [10.0], 60.0
    full = n * len(FAULTS) * len(CONTROLLERS) * len(states) * len(depths)
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    if args.cost_only:
        c = cost(args.cost_only, args.seed, states, depths[0], args.workers, full)
        (out / "sea_state_cost.json").write_text(json.dumps(c, indent=2))
        print(json.dumps(c, indent=2))
        return c
    start = time.perf_counter()
    df = sweep(
        cases(n, args.seed, states=states, depths=depths, duration=duration),
        progress=not args.no_progress,
        max_workers=args.workers,
        out=args.campaign,
        resume=args.campaign is not None and (args.campaign / "campaign.json").exists(),
    )
    wall = time.perf_counter() - start
    save(df, out, stem="sea_state")
    summary = summarise(df)
    summary["masking_pitch_rms"] = masking(df)
    summary["masking_depth_rms"] = masking(df, "depth_rms_m")
    summary["cost"] = {
        "runs": int(len(df)),
        "wall_s": wall,
        "mean_run_s": float(df["wall_time_s"].mean()),
        "samples": n,
        "duration_s": duration,
    }
    (out / "sea_state.json").write_text(json.dumps(summary, indent=2))
    figure(summary, out / "sea_state.png")
    (out / "sea_state_table.md").write_text(table(summary) + "\n" + masking_table(summary))
    if args.figure:
        figure(summary, args.figure)
    print(
        f"{len(df)} runs, {summary['failed']['count']} failed, {wall:.0f} s wall, "
        f"{summary['cost']['mean_run_s']:.3f} s per run"
    )
    for fault in FAULTS:
        for depth, sts in summary.get(fault, {}).items():
            for state, r in sts.items():
                cells = []
                for col, _ in METRICS:
                    q = r[col]
                    cells.append(
                        f"{col} "
                        + " / ".join(
                            f"{q[c]['median']:.3g} ({q[c]['p95']:.3g})"
                            if q[c]["median"] is not None
                            else "-"
                            for c in CONTROLLERS
                        )
                    )
                print(f"{fault:8s} {depth:>5s} {state}: " + "; ".join(cells))
    return summary


if __name__ == "__main__":
    main()
