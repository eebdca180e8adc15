"""Solver study: accuracy and cost of scipy's integrators on the five paper scenarios.

For each scenario of ``auvblocks.paper_scenarios()`` (compiled path, piecewise at the
events) and each method in {RK45, Radau, BDF, LSODA} at rtol in {1e-4, 1e-6, 1e-8}
(atol = rtol / 100), against a tight-tolerance reference of the same scenario:

- accuracy: max |z - z_ref| [m], max |theta - theta_ref| [deg] over the output grid,
  and the change of each paper metric;
- cost: right-hand-side evaluations (Jacobian ones included) and wall time.

The reference is LSODA at rtol 1e-10 where that finishes; for the proposed controller
no method finishes below rtol ~1e-8 (see ``solver_study.md``), and the reference is the
tightest run that does, which the table names. A run longer than ``--timeout`` seconds
is abandoned and reported as such.

``python analysis/solver_study.py [--quick]`` writes ``analysis/out/solver_study.json``
and ``.md``; ``--quick`` runs two scenarios over 30 s at one tolerance.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import signal
import sys
import time
from pathlib import Path

import numpy as np

from auvblocks.sim.metrics import paper_metrics
from auvblocks.sim.simulate import Scenario, SolverOptions, paper_scenarios, simulate

OUT = Path(__file__).resolve().parent / "out"
METHODS = ("RK45", "Radau", "BDF", "LSODA")
RTOLS = (1e-4, 1e-6, 1e-8)
#: candidate references, tightest first; the first that finishes is used
REFERENCES = (("LSODA", 1e-10), ("Radau", 1e-10), ("LSODA", 1e-9), ("LSODA", 1e-8))


class _TimeoutError(Exception):
    pass


def _alarm(signum, frame):
    raise _TimeoutError


def run(scenario: Scenario, method: str, rtol: float, timeout: float):
    """simulate() with a wall-clock cap; returns (response or None, status, wall)."""
    sc = dataclasses.replace(scenario, solver=SolverOptions(method, rtol, rtol * 1e-2))
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, timeout)
    start = time.perf_counter()
    try:
        resp = simulate(sc)
        status = "ok"
    except _TimeoutError:
        resp, status = None, f"timeout > {timeout:.0f} s"
    except Exception as exc:  # a failed integration is a result of the study
        resp, status = None, "failed: " + str(exc).split(": ", 2)[-1][:80]
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    return resp, status, time.perf_counter() - start


def _metrics(resp) -> dict:
    return dataclasses.asdict(paper_metrics(resp))


def _compare(resp, ref) -> dict:
    if resp.time.shape != ref.time.shape:
        return {"max_dz_m": None, "max_dtheta_deg": None}
    z, zr = resp.outputs[2], ref.outputs[2]
    th, thr = resp.outputs[4], ref.outputs[4]
    return {
        "max_dz_m": float(np.abs(z - zr).max()),
        "max_dtheta_deg": float(np.degrees(np.abs(th - thr)).max()),
    }


def study(quick: bool = False, timeout: float = 90.0) -> dict:
    scenarios = paper_scenarios()
    methods, rtols = METHODS, RTOLS
    if quick:
        scenarios = {
            n: dataclasses.replace(scenarios[n], duration=30.0, fault_time=20.0)
            for n in ("baseline_aft", "proposed_aft")
        }
        methods, rtols = ("BDF", "LSODA"), (1e-6,)
    simulate(Scenario(controller="proposed", fault="aft", fault_time=0.5, duration=1.0))  # jit
    out = {"quick": quick, "timeout_s": timeout, "scenarios": {}}
    for name, sc in scenarios.items():
        ref, ref_label = None, None
        for method, rtol in REFERENCES:
            resp, status, wall = run(sc, method, rtol, timeout)
            print(
                f"{name} reference {method} {rtol:g}: {status} ({wall:.1f} s)",
                file=sys.stderr,
                flush=True,
            )
            if resp is not None:
                ref, ref_label = (
                    resp,
                    {
                        "method": method,
                        "rtol": rtol,
                        "nfev": resp.nfev,
                        "wall_s": wall,
                        "metrics": _metrics(resp),
                    },
                )
                break
        rows = []
        for method in methods:
            for rtol in rtols:
                resp, status, wall = run(sc, method, rtol, timeout)
                row = {"method": method, "rtol": rtol, "status": status, "wall_s": wall}
                if resp is not None:
                    row.update(nfev=resp.nfev, metrics=_metrics(resp))
                    if ref is not None:
                        row.update(_compare(resp, ref))
                rows.append(row)
                print(
                    f"{name} {method} {rtol:g}: {status} ({wall:.1f} s)",
                    file=sys.stderr,
                    flush=True,
                )
        out["scenarios"][name] = {"reference": ref_label, "runs": rows}
    return out


def _fmt(v, spec):
    return "-" if v is None else format(v, spec)


def markdown(result: dict) -> str:
    """One table per scenario: accuracy against the reference, metrics and cost."""
    keys = (
        "depth_settling_s",
        "depth_rms_m",
        "pitch_pre_fault_peak_deg",
        "pitch_post_fault_peak_deg",
        "pitch_settling_s",
        "pitch_rms_deg",
    )
    lines = []
    for name, res in result["scenarios"].items():
        ref = res["reference"]
        lines.append(f"### {name}\n")
        if ref is None:
            lines.append("No reference run finished.\n")
        else:
            m = ref["metrics"]
            lines.append(
                f"Reference: {ref['method']} rtol {ref['rtol']:g} ({ref['nfev']} evals, "
                f"{ref['wall_s']:.1f} s); metrics "
                + ", ".join(f"{k} {_fmt(m[k], '.2f')}" for k in keys)
                + "\n"
            )
        lines.append(
            "| method | rtol | status | evals | wall s | max dz m | max dtheta deg | "
            "depth settl. s | depth RMS m | pitch pre/post peak deg | "
            "pitch settl. s | pitch RMS deg |"
        )
        lines.append("|---|---|---|---|---|---|---|---|---|---|---|---|")
        for r in res["runs"]:
            m = r.get("metrics") or {}
            lines.append(
                f"| {r['method']} | {r['rtol']:g} | {r['status']} | {r.get('nfev', '-')} | "
                f"{r['wall_s']:.2f} | {_fmt(r.get('max_dz_m'), '.2e')} | "
                f"{_fmt(r.get('max_dtheta_deg'), '.2e')} | "
                f"{_fmt(m.get('depth_settling_s'), '.1f')} | {_fmt(m.get('depth_rms_m'), '.2f')} | "
                f"{_fmt(m.get('pitch_pre_fault_peak_deg'), '.2f')}/"
                f"{_fmt(m.get('pitch_post_fault_peak_deg'), '.2f')} | "
                f"{_fmt(m.get('pitch_settling_s'), '.1f')} | "
                f"{_fmt(m.get('pitch_rms_deg'), '.2f')} |"
            )
        lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--quick",
        action="store_true",
        help="two scenarios, 30 s horizon, BDF and LSODA at rtol 1e-6",
    )
    parser.add_argument(
        "--timeout",
        type=float,
        default=None,
        help="abandon a run after this many seconds [s] (default 90, quick 10)",
    )
    args = parser.parse_args(argv)
    timeout = args.timeout or (10.0 if args.quick else 90.0)
    result = study(args.quick, timeout)
    OUT.mkdir(parents=True, exist_ok=True)
    stem = "solver_study_quick" if args.quick else "solver_study"
    (OUT / f"{stem}.json").write_text(json.dumps(result, indent=2))
    text = markdown(result)
    (OUT / f"{stem}.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
