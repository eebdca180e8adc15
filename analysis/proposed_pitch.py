"""Why the proposed controller's pitch metrics differ from the paper's Tables 3-4.

Runs the proposed controller after both faults and

1. plots the aft-fault response from 45 s to 110 s with the barrier's rate
   term Sigma (Eq. 30) and the actuator outputs: the "barrier leak";
2. tabulates the pitch metrics against the regularisation eps, the barrier
   sensitivity lambda, the solver tolerance, the solver, the corner-pulse width
   and the actuator reading.

Usage: ``python analysis/proposed_pitch.py [--quick] [--out DIR]``
(default DIR: analysis/out/proposed_pitch). ``--quick`` runs a reduced table.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import multiprocessing as mp
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from auvblocks import Scenario, SolverOptions, paper_gains, paper_metrics, simulate  # noqa: E402
from auvblocks.blocks.controllers import saturation_sum  # noqa: E402
from auvblocks.blocks.reference import ramp_reference  # noqa: E402
from auvblocks.model.params import paper_vehicle  # noqa: E402
from auvblocks.report.reproduce import PAPER_TABLES  # noqa: E402
from auvblocks.sim.metrics import signal  # noqa: E402
from auvblocks.sim.simulate import default_solver  # noqa: E402

FAULTS = {"aft": 50.0, "surface": 25.0}


def scenario(fault: str, **changes) -> Scenario:
    base = Scenario(
        controller="proposed", fault=fault, fault_time=FAULTS[fault], name=f"proposed_{fault}"
    )
    return dataclasses.replace(base, **changes)


def variants(quick: bool):
    """(label, Scenario changes) of the sensitivity table."""
    g = paper_gains()
    default = default_solver("proposed")
    rows = [(f"default ({default.method} rtol {default.rtol:g})", {})]
    rows += [
        (f"eps = {e:g}", {"gains": g.replace(eps=e)})
        for e in ((1e-2,) if quick else (1e-9, 1e-4, 1e-2))
    ]
    if not quick:
        rows += [(f"lambda = {lam:g}", {"gains": g.replace(lam=lam)}) for lam in (0.05, 0.2)]
    rows += [
        (f"rtol = {rt:g}", {"solver": dataclasses.replace(default, rtol=rt, atol=rt * 1e-2)})
        for rt in ((1e-6,) if quick else (1e-5, 1e-6, 1e-7))
    ]
    rows += [("saturate, then filter", {"actuator_model": "saturate_then_filter"})]
    if not quick:
        rows += [("solver RK45, rtol 1e-6", {"solver": SolverOptions("RK45", 1e-6, 1e-8)})]
        rows += [
            (f"corner pulse {w:g} s", {"reference": ramp_reference(pulse_width=w)})
            for w in (0.005, 0.05)
        ]
        rows += [("corner impulses dropped", {"reference": ramp_reference(corner="none")})]
    return rows


def _run(fault, changes, queue):
    resp = simulate(scenario(fault, **changes))
    queue.put(
        (paper_metrics(resp).as_dict(), resp.wall_time, resp.nfev, resp if fault == "aft" else None)
    )


def run_with_budget(fault: str, changes: dict, budget_s: float):
    """Simulate in a child process; None if it does not finish within ``budget_s``.

    Some variants (a steeper barrier, tighter tolerances) make the sliding phase
    after the aft fault so stiff that LSODA's step count explodes; a budget keeps
    the study bounded and the table says which runs did not finish.
    """
    ctx = mp.get_context("fork")
    queue = ctx.Queue()
    proc = ctx.Process(target=_run, args=(fault, changes, queue))
    proc.start()
    try:
        result = queue.get(timeout=budget_s)
    except Exception:  # queue.Empty: over budget
        result = None
    proc.join(timeout=1.0)
    if proc.is_alive():
        proc.terminate()
        proc.join()
    return result


def barrier_rate(resp) -> np.ndarray:
    """Sigma(t) of Eq. 30 from the sensed actuator outputs and rates [N^2/s-ish]."""
    v, g = paper_vehicle(), paper_gains()
    F = np.stack([signal(resp, n) for n in ("F_f", "F_a", "M_y")])
    Fd = np.stack([signal(resp, n) for n in ("F_f_dot", "F_a_dot", "M_y_dot")])
    return np.array(
        [saturation_sum(F[:, k], Fd[:, k], v.limits, g.k, g.lam) for k in range(F.shape[1])]
    )


def plot_leak(resp, path: Path):
    t = resp.time
    m = (t >= 45) & (t <= 110)
    fig, axes = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
    axes[0].plot(t[m], np.degrees(signal(resp, "theta")[m]), color="tab:orange")
    axes[0].axhspan(-0.5, 0.5, color="0.85")
    axes[0].set_ylabel("pitch error (deg)")
    for n, c in (("F_f", "tab:blue"), ("F_a", "tab:green")):
        axes[1].plot(t[m], signal(resp, n)[m], label=n, color=c)
    axes[1].set_ylabel("thrust (N)")
    axes[1].legend(fontsize=8)
    axes[2].plot(t[m], signal(resp, "M_y")[m], color="tab:red")
    axes[2].axhline(30, color="k", lw=0.6, ls=":")
    axes[2].set_ylabel("M_y (N m)")
    sig = barrier_rate(resp)
    axes[3].plot(t[m], sig[m], color="tab:purple")
    axes[3].set_ylabel("Sigma (Eq. 30)")
    axes[3].set_xlabel("t (s)")
    for ax in axes:
        ax.axvline(50, color="0.4", ls=":", lw=0.8)
        ax.grid(alpha=0.3)
    fig.suptitle(
        "Proposed controller, aft-thruster failure at 50 s: the barrier acts only while F_dot != 0",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_traces(traces: dict, path: Path):
    """Pitch error after the aft fault for each variant of the sensitivity table."""
    fig, ax = plt.subplots(figsize=(9, 5))
    for i, (label, (t, th)) in enumerate(traces.items()):
        m = (t >= 40) & (t <= 130)
        default = label.startswith("default")
        ax.plot(
            t[m],
            th[m],
            lw=2.2 if default else 1.0,
            label=label,
            zorder=3 if default else 2,
            color="k" if default else plt.cm.tab20(i % 20),
            ls="-" if i % 2 else "--",
        )
    ax.axhspan(-0.5, 0.5, color="0.85", zorder=0)
    ax.axvline(50, color="0.4", ls=":", lw=0.8)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("pitch error (deg)")
    ax.set_title(
        "Proposed controller, aft failure at 50 s: pitch error under each variant", fontsize=10
    )
    ax.legend(fontsize=7, ncol=2)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default="analysis/out/proposed_pitch")
    ap.add_argument(
        "--budget", type=float, default=60.0, help="wall-time budget per run [s] (default 60)"
    )
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    table, traces = {}, {}
    keys = (
        "pitch_pre_fault_peak_deg",
        "pitch_post_fault_peak_deg",
        "pitch_settling_s",
        "pitch_rms_deg",
        "depth_settling_s",
    )
    print(
        f"{'variant':<26}{'fault':>8}" + "".join(f"{k[:18]:>20}" for k in keys) + f"{'wall s':>8}"
    )
    for label, changes in variants(args.quick):
        for fault in FAULTS:
            result = run_with_budget(fault, changes, args.budget)
            if result is None:
                table.setdefault(label, {})[fault] = None
                print(
                    f"{label:<26}{fault:>8}   did not finish within {args.budget:g} s", flush=True
                )
                continue
            m, wall, nfev, resp = result
            table.setdefault(label, {})[fault] = {**m, "wall_time_s": wall, "nfev": nfev}
            cells = "".join(f"{'never' if m[k] is None else f'{m[k]:.1f}':>20}" for k in keys)
            print(f"{label:<26}{fault:>8}{cells}{wall:8.1f}", flush=True)
            if resp is not None:
                traces[label] = (resp.time, np.degrees(signal(resp, "theta")))
            if resp is not None and label.startswith("default"):
                plot_leak(resp, out / "barrier_leak_aft.png")
                th = np.abs(np.degrees(signal(resp, "theta")))
                w = (resp.time >= 50) & (resp.time <= 53)
                back = (resp.time > resp.time[w][np.argmax(th[w])]) & (th < 0.5)
                table[label]["aft_first_seconds"] = {
                    "peak_deg_50_53s": float(th[w].max()),
                    "peak_time_s": float(resp.time[w][np.argmax(th[w])]),
                    "back_in_band_s": float(resp.time[np.argmax(back)]),
                }
                print("   aft, first seconds after the fault:", table[label]["aft_first_seconds"])
    print("paper:", {k: {kk: PAPER_TABLES[f"proposed_{k}"][kk] for kk in keys} for k in FAULTS})
    (out / "sensitivity.json").write_text(json.dumps(table, indent=2))
    plot_traces(traces, out / "pitch_sensitivity_aft.png")
    return table


if __name__ == "__main__":
    main()
