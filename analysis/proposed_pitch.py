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
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from auvblocks import Scenario, SolverOptions, paper_gains, paper_metrics, simulate  # noqa: E402
from auvblocks.controllers import saturation_sum  # noqa: E402
from auvblocks.metrics import signal  # noqa: E402
from auvblocks.params import paper_vehicle  # noqa: E402
from auvblocks.reference import ramp_reference  # noqa: E402
from auvblocks.reproduce import PAPER_TABLES  # noqa: E402

FAULTS = {"aft": 50.0, "surface": 25.0}


def scenario(fault: str, **changes) -> Scenario:
    base = Scenario(controller="proposed", fault=fault, fault_time=FAULTS[fault],
                    name=f"proposed_{fault}")
    return dataclasses.replace(base, **changes)


def variants(quick: bool):
    """(label, Scenario changes) of the sensitivity table."""
    g = paper_gains()
    default = SolverOptions()
    rows = [("default", {})]
    rows += [(f"eps = {e:g}", {"gains": g.replace(eps=e)}) for e in (1e-9, 1e-4, 1e-2)]
    rows += [(f"lambda = {lam:g}", {"gains": g.replace(lam=lam)}) for lam in (0.05, 0.2)]
    rows += [(f"rtol = {rt:g}", {"solver": dataclasses.replace(default, rtol=rt, atol=rt * 1e-2)})
             for rt in ((1e-8,) if quick else (1e-5, 1e-7, 1e-8))]
    rows += [("saturate, then filter", {"actuator_model": "saturate_then_filter"})]
    if not quick:
        rows += [("solver RK45", {"solver": dataclasses.replace(default, method="RK45")})]
        rows += [(f"corner pulse {w:g} s", {"reference": ramp_reference(pulse_width=w)})
                 for w in (0.005, 0.05)]
        rows += [("corner impulses dropped", {"reference": ramp_reference(corner="none")})]
    return rows


def barrier_rate(resp) -> np.ndarray:
    """Sigma(t) of Eq. 30 from the sensed actuator outputs and rates [N^2/s-ish]."""
    v, g = paper_vehicle(), paper_gains()
    F = np.stack([signal(resp, n) for n in ("F_f", "F_a", "M_y")])
    Fd = np.stack([signal(resp, n) for n in ("F_f_dot", "F_a_dot", "M_y_dot")])
    return np.array([saturation_sum(F[:, k], Fd[:, k], v.limits, g.k, g.lam)
                     for k in range(F.shape[1])])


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
    fig.suptitle("Proposed controller, aft-thruster failure at 50 s: the barrier acts only "
                 "while F_dot != 0", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default="analysis/out/proposed_pitch")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    table = {}
    keys = ("pitch_pre_fault_peak_deg", "pitch_post_fault_peak_deg", "pitch_settling_s",
            "pitch_rms_deg", "depth_settling_s")
    print(f"{'variant':<26}{'fault':>8}" + "".join(f"{k[:18]:>20}" for k in keys) + f"{'wall s':>8}")
    for label, changes in variants(args.quick):
        for fault in FAULTS:
            resp = simulate(scenario(fault, **changes))
            m = paper_metrics(resp).as_dict()
            table.setdefault(label, {})[fault] = {**m, "wall_time_s": resp.wall_time,
                                                  "nfev": resp.nfev}
            cells = "".join(f"{'never' if m[k] is None else f'{m[k]:.1f}':>20}" for k in keys)
            print(f"{label:<26}{fault:>8}{cells}{resp.wall_time:8.1f}", flush=True)
            if label == "default" and fault == "aft":
                plot_leak(resp, out / "barrier_leak_aft.png")
                i = np.argmax((resp.time > 50.5) & (np.abs(np.degrees(signal(resp, "theta")))
                                                    < 0.5))
                first_back = float(resp.time[i])
                th = np.abs(np.degrees(signal(resp, "theta")))
                w = (resp.time >= 50) & (resp.time <= 53)
                table["default"]["aft_first_seconds"] = {
                    "peak_deg_50_53s": float(th[w].max()),
                    "peak_time_s": float(resp.time[w][np.argmax(th[w])]),
                    "back_in_band_s": first_back}
    print("paper:", {k: {kk: PAPER_TABLES[f"proposed_{k}"][kk] for kk in keys} for k in FAULTS})
    (out / "sensitivity.json").write_text(json.dumps(table, indent=2))
    return table


if __name__ == "__main__":
    main()
