"""Tolerance ladder of the compiled Radau IIA(5) (``SolverOptions(method="radau5")``), and
the paper metrics of the five scenarios under it and under the scipy LSODA settings.

For proposed_aft and proposed_surface: radau5 at rtol 1e-6, 1e-7, 1e-8 (the default and
10x, 100x tighter; atol = rtol / 100) against a radau5 rtol 1e-10 reference: every paper
metric, max |z - z_ref| [m], max |theta - theta_ref| [deg], evaluations, events and wall
time. For all five paper scenarios: ``paper_metrics`` under radau5 1e-6 and under the
previous default (scipy LSODA 1e-6 baseline / 1e-8 proposed), at the printed digits.

``python analysis/solver_ladder.py [--duration T] [--json FILE]`` prints Markdown tables.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
from pathlib import Path

import numpy as np

from auvblocks.sim.metrics import paper_metrics
from auvblocks.sim.simulate import SCIPY_FALLBACK, SolverOptions, paper_scenarios, simulate

LADDER = (1e-6, 1e-7, 1e-8)
REFERENCE = 1e-10
PITCH = ("pitch_pre_fault_peak_deg", "pitch_post_fault_peak_deg", "pitch_settling_s")
PITCH_DEG = ("pitch_pre_fault_peak_deg", "pitch_post_fault_peak_deg", "pitch_rms_deg")
DEPTH_M = ("depth_rms_m",)


def _run(scenario, method, rtol, atol=None):
    sc = dataclasses.replace(
        scenario, solver=SolverOptions(method, rtol, rtol * 1e-2 if atol is None else atol)
    )
    resp = simulate(sc)
    return resp, paper_metrics(resp).as_dict()


def ladder(name: str, duration: float | None = None) -> dict:
    """The ladder of one scenario: rows per rtol, differences to the reference."""
    sc = paper_scenarios()[name]
    if duration is not None:
        sc = dataclasses.replace(sc, duration=duration)
    ref, mref = _run(sc, "radau5", REFERENCE)
    rows = []
    for rtol in LADDER:
        resp, m = _run(sc, "radau5", rtol)
        dmetric = {k: (None if m[k] is None or mref[k] is None else abs(m[k] - mref[k])) for k in m}
        rows.append(
            dict(
                rtol=rtol,
                nfev=resp.nfev,
                wall_s=resp.wall_time,
                metrics=m,
                dmetric=dmetric,
                max_dz_m=float(np.abs(resp.states[14] - ref.states[14]).max()),
                max_dtheta_deg=float(np.degrees(np.abs(resp.states[16] - ref.states[16]).max())),
            )
        )
    return dict(reference=dict(rtol=REFERENCE, nfev=ref.nfev, metrics=mref), rows=rows)


def paper_compare() -> dict:
    """paper_metrics of the five scenarios: radau5 1e-6 and the scipy LSODA settings."""
    out = {}
    for name, sc in paper_scenarios().items():
        old = SCIPY_FALLBACK[sc.controller]
        r_old, m_old = _run(sc, old.method, old.rtol, old.atol)
        r_new, m_new = _run(sc, "radau5", 1e-6)
        out[name] = dict(
            lsoda=m_old,
            radau5=m_new,
            lsoda_nfev=r_old.nfev,
            radau5_nfev=r_new.nfev,
            lsoda_s=r_old.wall_time,
            radau5_s=r_new.wall_time,
        )
    return out


def _fmt(v, digits=4):
    return "-" if v is None else f"{v:.{digits}g}"


def ladder_table(name: str, lad: dict) -> str:
    keys = list(lad["reference"]["metrics"])
    lines = [
        f"#### {name} (reference: radau5 rtol {REFERENCE:g}, {lad['reference']['nfev']} evals)",
        "",
        "| rtol | evals | wall s | max dz m | max dtheta deg | "
        + " | ".join(f"d {k}" for k in keys)
        + " |",
        "|---" * (5 + len(keys)) + "|",
    ]
    for r in lad["rows"]:
        lines.append(
            f"| {r['rtol']:g} | {r['nfev']} | {r['wall_s']:.2f} | {r['max_dz_m']:.1e} | "
            f"{r['max_dtheta_deg']:.1e} | "
            + " | ".join(_fmt(r["dmetric"][k], 2) for k in keys)
            + " |"
        )
    return "\n".join(lines)


def paper_table(cmp: dict) -> str:
    keys = list(next(iter(cmp.values()))["lsoda"])
    lines = [
        "| scenario | run | " + " | ".join(keys) + " | evals | wall s |",
        "|---" * (4 + len(keys)) + "|",
    ]
    for name, c in cmp.items():
        for run in ("lsoda", "radau5"):
            vals = " | ".join(_fmt(c[run][k], 4) for k in keys)
            lines.append(f"| {name} | {run} | {vals} | {c[f'{run}_nfev']} | {c[f'{run}_s']:.2f} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=None)
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--no-paper", action="store_true")
    args = parser.parse_args(argv)
    result = {"load": os.getloadavg()}
    for name in ("proposed_aft", "proposed_surface"):
        lad = ladder(name, args.duration)
        result[name] = lad
        print(ladder_table(name, lad), "\n", flush=True)
    if not args.no_paper:
        result["paper"] = paper_compare()
        print(paper_table(result["paper"]))
    result["load_after"] = os.getloadavg()
    print("load", result["load"], "->", result["load_after"])
    if args.json is not None:
        args.json.write_text(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
