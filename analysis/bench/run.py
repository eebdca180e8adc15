"""Benchmark: the block diagram, the default ``simulate`` path, and a compiled floor.

For each of the five paper scenarios, in one process, with the scenario's default
solver and tolerances, piecewise at the same event times:

(a) ``diagram``: the ten-block ``ct.interconnect`` through ``ct.input_output_response``,
    one call per segment;
(b) ``default``: ``auvblocks.sim.simulate(scenario)`` (the compiled loop);
(c) ``floor``: the library's kernels as one compiled right-hand side with the reference
    and faults inside it, driven by the same scipy solver (``floor.py``).

Wall times are medians over repeats (each includes building the system and evaluating
the outputs at every sample); evaluations count right-hand-side calls, Jacobian ones
included. Run ``python analysis/bench/run.py [--quick] [--json FILE]``; ``--quick``
uses a 6 s horizon (faults at 5.5 s, after the limit crossings at 5 s) and one
repeat, for a CI smoke run.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import sys
import time
from pathlib import Path

import control as ct
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from floor import simulate_floor  # noqa: E402

from auvblocks.sim.simulate import (  # noqa: E402
    Scenario,
    event_times,
    paper_scenarios,
    segment_grid,
    simulate,
)


def run_diagram(scenario: Scenario):
    """Piecewise ``ct.input_output_response`` on the interconnect; (t, X, nfev, wall)."""
    start = time.perf_counter()
    sys_ = scenario.system("diagram")
    count = [0]
    rhs = sys_._rhs

    def counting_rhs(t, x, u):
        count[0] += 1
        return rhs(t, x, u)

    sys_._rhs = counting_rhs  # instance attribute: input_output_response calls sys._rhs
    opts = scenario.solver
    events = event_times(scenario)
    x = np.zeros(sys_.nstates)
    ts, xs = [], []
    for a, b in zip(events[:-1], events[1:], strict=False):
        grid = segment_grid(a, b, scenario.dt)
        resp = ct.input_output_response(
            sys_,
            grid,
            0.0,
            X0=x,
            solve_ivp_method=opts.method,
            solve_ivp_kwargs=dict(rtol=opts.rtol, atol=opts.atol, max_step=opts.max_step),
        )
        ts.append(resp.time)
        xs.append(resp.states)
        x = resp.states[:, -1].copy()
    return (np.concatenate(ts), np.concatenate(xs, axis=1), count[0], time.perf_counter() - start)


def run_default(scenario: Scenario):
    start = time.perf_counter()
    resp = simulate(scenario)
    return resp.time, resp.states, resp.nfev, time.perf_counter() - start


def run_floor(scenario: Scenario):
    t, X, _, nfev, wall = simulate_floor(scenario)
    return t, X, nfev, wall


def scenarios(quick: bool) -> dict[str, Scenario]:
    out = paper_scenarios()
    if quick:
        out = {
            n: dataclasses.replace(s, duration=6.0, fault_time=5.5 if s.fault else 0.0)
            for n, s in out.items()
        }
    return out


def bench(quick: bool = False, repeats: int = 3, diagram_repeats: int = 1) -> dict:
    """Run the three paths on every scenario; return the JSON-ready result."""
    # warm-up: compile (or load from numba's cache) every kernel before timing
    warm = Scenario(controller="proposed", fault="aft", fault_time=0.5, duration=1.0)
    run_default(warm)
    run_floor(warm)
    result = {
        "quick": quick,
        "repeats": repeats,
        "diagram_repeats": diagram_repeats,
        "scenarios": {},
    }
    for name, sc in scenarios(quick).items():
        row = {"solver": dataclasses.asdict(sc.solver), "duration": sc.duration}
        ref = None
        for path, fn, n in (
            ("default", run_default, repeats),
            ("floor", run_floor, repeats),
            ("diagram", run_diagram, diagram_repeats),
        ):
            walls, evals = [], None
            for _ in range(n):
                t, X, evals, wall = fn(sc)
                walls.append(wall)
            row[f"{path}_s"] = statistics.median(walls)
            row[f"{path}_evals"] = int(evals)
            row[f"{path}_us_per_eval"] = 1e6 * row[f"{path}_s"] / max(evals, 1)
            if ref is None:
                ref = (t, X)
            else:  # same trajectory: report the largest z and theta difference to default
                same = X.shape == ref[1].shape
                row[f"{path}_max_dz_m"] = float(np.abs(X[14] - ref[1][14]).max()) if same else None
                row[f"{path}_max_dtheta_rad"] = (
                    float(np.abs(X[16] - ref[1][16]).max()) if same else None
                )
        row["default_over_floor"] = row["default_s"] / row["floor_s"]
        row["diagram_over_default"] = row["diagram_s"] / row["default_s"]
        result["scenarios"][name] = row
        print(f"  {name}: done", file=sys.stderr, flush=True)
    return result


def table(result: dict) -> str:
    """The result as a Markdown table."""
    lines = [
        "| scenario | diagram s | default s | floor s | diagram evals | default evals | "
        "floor evals | us/eval d/def/fl | diagram/default | default/floor |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, r in result["scenarios"].items():
        lines.append(
            f"| {name} | {r['diagram_s']:.2f} | {r['default_s']:.3f} | {r['floor_s']:.3f} | "
            f"{r['diagram_evals']} | {r['default_evals']} | {r['floor_evals']} | "
            f"{r['diagram_us_per_eval']:.0f}/{r['default_us_per_eval']:.1f}/"
            f"{r['floor_us_per_eval']:.1f} | {r['diagram_over_default']:.0f}x | "
            f"{r['default_over_floor']:.2f} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="6 s horizon, one repeat")
    parser.add_argument("--json", type=Path, default=None, help="write the result here")
    parser.add_argument(
        "--repeats",
        type=int,
        default=None,
        help="repeats of the default and floor paths (median reported)",
    )
    parser.add_argument("--diagram-repeats", type=int, default=None)
    args = parser.parse_args(argv)
    repeats = args.repeats or (1 if args.quick else 5)
    diagram_repeats = args.diagram_repeats or (1 if args.quick else 3)
    result = bench(args.quick, repeats, diagram_repeats)
    print(table(result))
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
