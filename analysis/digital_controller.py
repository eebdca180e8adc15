"""The digital controller study (issue 16, item 7): does the law survive sampling and noise?

Both controllers, the two paper faults (aft thruster lost at 50 s, control surface lost at
25 s) and a partial loss (aft thruster at half effectiveness from 50 s), with the controller
continuous and at 100, 50, 20 and 10 Hz; without sensor noise (one deterministic run per
case) and with the cited sensor suite (``sensors="typical"``, a Monte Carlo over seeds:
median and 95th percentile of the paper's metrics, the same seeds for both controllers,
so they see the same noise); the law's actuator outputs F and F_dot true (the exact
signals) or estimated (``actuator_feedback="model"``, and ``"measured"`` with sensors).

The linear prediction comes from the sampled-loop analysis of ``auvblocks.linear``
(``loop_transfers(..., controller_rate=)``): the margins of the hover loops in each fault
state at each rate, and the lowest rate at which each fault state's sampled loop is still
stable (bisection on the rate). The simulations are set against it: the lowest rate at which
each controller still keeps the paper's behaviour (criterion in ``KEEPS``).

    python analysis/digital_controller.py [--quick] [-n SEEDS] [--workers W] [--out DIR]
        [--linear-only] [--write-md PATH]

Every run is journalled in ``DIR/runs.jsonl`` as it ends; a second call with the same
``--out`` runs only the cases the journal lacks.

``--linear-only`` runs the linear part alone (it needs nothing beyond auvblocks.linear);
the simulations need the digital controller (``Scenario.controller_rate``,
``actuator_feedback``) and the sensors (``Scenario.sensors``, ``seed``): without them the
script says which fields are missing and stops. ``--write-md`` writes the study's Markdown
from what this run computed, and nothing else.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

HERE = Path(__file__).parent
OUT = HERE / "out" / "digital_controller"
#: controller rates [Hz]; None is the continuous controller
RATES = (None, 100.0, 50.0, 20.0, 10.0)
CONTROLLERS = ("baseline", "proposed")
#: case name -> (Scenario keyword arguments, linear fault state or None, label)
FAULTS = {
    "aft": ({"fault": "aft", "fault_time": 50.0}, 1, "aft thruster lost at 50 s"),
    "surface": ({"fault": "surface", "fault_time": 25.0}, 2, "control surface lost at 25 s"),
    "aft_half": ({"faults": "loss:aft:0.5@50"}, None, "aft thruster at 50 % from 50 s"),
}
#: the paper's metrics (Tables 3-4) reported per case
METRICS = (
    ("depth_settling_s", "depth settling (s)"),
    ("pitch_settling_s", "pitch settling (s)"),
    ("pitch_pre_fault_peak_deg", "pre-fault peak |e_theta| (deg)"),
    ("pitch_post_fault_peak_deg", "post-fault peak |e_theta| (deg)"),
    ("depth_rms_m", "depth RMS (m)"),
    ("pitch_rms_deg", "pitch RMS (deg)"),
)
#: a digital run keeps the paper's behaviour when it finishes, settles in depth and pitch,
#: and each of these metrics (median over seeds with noise) stays within the relative
#: (or absolute, whichever is larger) distance of the continuous run of the same case
KEEPS = {
    "depth_settling_s": (0.10, 2.0),
    "pitch_settling_s": (0.10, 2.0),
    "pitch_post_fault_peak_deg": (0.10, 0.2),
}
#: the Scenario fields the simulations need: the digital controller's, and the sensors'
#: for the runs with noise
NEEDED = ("controller_rate", "actuator_feedback")
NEEDED_NOISE = ("sensors", "seed")
#: the hover loops of the linear prediction (the paper's runs are at hover)
LINEAR_LOOPS = ("u_f", "u_a", "u_y", "tauc_Z", "tauc_M")


# ------------------------------------------------------------------------- linear


def _windows(grid, flags) -> list[list[float]]:
    """[first, last] grid rates of each run of unstable rates."""
    out, start = [], None
    for r, ok in zip(grid, flags, strict=True):
        if not ok and start is None:
            start = float(r)
        if not ok:
            last = float(r)
        if ok and start is not None:
            out.append([start, last])
            start = None
    if start is not None:
        out.append([start, last])
    return out


def linear_prediction(rates=RATES, faults=(0, 1, 2), lowest: float = 0.2, scan: int = 60) -> dict:
    """Sampled-loop margins of the hover loops per fault state and rate, and the rate
    above which each fault state's sampled loop is stable at every rate (a log scan of
    ``scan`` rates from ``lowest`` Hz, refined by bisection to 1 %)."""
    from auvblocks import linear as lin
    from auvblocks.linear import margins as lm

    out: dict = {"rates": list(rates), "faults": {}}
    for f in faults:
        d = lin.analysis_diagram(kind="hover", depth=50.0, fault_state=f)
        op = lin.operating_point(d, "hover", 50.0)
        loops = [lp for lp in LINEAR_LOOPS if lp in lin.available_loops(f)]
        rows = {}
        for r in rates:
            ls = lin.loop_transfers(d, op, loops, controller_rate=r)
            rows["continuous" if r is None else f"{r:g}"] = {
                lp: dataclasses.asdict(lin.loop_margins(L)) for lp, L in ls.items()
            }

        def stable(rate: float, d=d, op=op, lp=loops[0]) -> bool:
            # closing any one loop closes the whole loop: its poles are the loop's
            L = lin.loop_transfers(d, op, [lp], controller_rate=rate)[lp]
            return bool(np.all(np.abs(lm._closed_loop_poles(L)) < 1.0))

        # stability need not be monotonic in the rate (a slow enough loop around a
        # statically stable plant is stable again): scan a log grid, then refine the
        # fastest rate at which the loop is unstable
        grid = np.geomspace(lowest, max(r for r in rates if r is not None), scan)
        flags = [stable(float(r)) for r in grid]
        assert flags[-1], f"fault {f}: the sampled loop is unstable at {grid[-1]:g} Hz"
        unstable = [k for k, ok in enumerate(flags) if not ok]
        windows = _windows(grid, flags)
        if not unstable:
            critical = None  # stable at every rate of the grid
        else:
            lo, hi = float(grid[unstable[-1]]), float(grid[unstable[-1] + 1])
            while hi / lo > 1.01:
                mid = math.sqrt(lo * hi)
                lo, hi = (lo, mid) if stable(mid) else (mid, hi)
            critical = hi
        out["faults"][str(f)] = {
            "margins": rows,
            "lowest_stable_rate_hz": critical,
            "unstable_windows_hz": windows,
            "scanned_hz": [float(grid[0]), float(grid[-1]), scan],
        }
    return out


def weakest(margins: dict, key: str) -> tuple[str, float] | None:
    """(loop, value) of the smallest margin ``key`` over the loops of one rate."""
    vals = [(lp, m[key]) for lp, m in margins.items() if m[key] is not None]
    if not vals:
        return None
    return min(vals, key=lambda x: abs(x[1]) if key == "phase_margin_deg" else x[1])


# ------------------------------------------------------------------------- simulations


def missing_fields(names=NEEDED) -> list[str]:
    """The fields of ``names`` that this auvblocks' Scenario does not have."""
    from auvblocks import Scenario

    have = {f.name for f in dataclasses.fields(Scenario)}
    return [n for n in names if n not in have]


def measured_feedback_available() -> bool:
    """Whether the loop with the typical sensors takes actuator_feedback="measured"."""
    from auvblocks import Scenario
    from auvblocks.exceptions import ParameterError

    try:
        Scenario(controller_rate=50.0, actuator_feedback="measured", sensors="typical")
    except ParameterError:
        return False
    return True


#: the rate at which the on-board actuator model ("model") is also run with noise (at
#: the others only with exact sensors): its noisy runs cost the most, and with exact
#: sensors it already shows what the estimate does to the law
MODEL_NOISE_RATE = 50.0


def feedbacks(
    controller: str, noise: bool, measured: bool, rate: float | None = MODEL_NOISE_RATE
) -> tuple[str, ...]:
    """The actuator readings run: the baseline law reads none (one loop for all three)."""
    if controller == "baseline":
        return ("true",)
    model = ("model",) if not noise or rate == MODEL_NOISE_RATE else ()
    return ("true", *model) + (("measured",) if noise and measured else ())


def cases(
    seeds: int,
    rates=RATES,
    faults=tuple(FAULTS),
    duration: float | None = None,
    noise: bool = True,
    measured: bool = False,
):
    """Every run: faults x controllers x rates x (exact sensors | noise x seeds) x reading."""
    out = []
    for fault in faults:
        for c in CONTROLLERS:
            for r in rates:
                for noisy in (False, True) if noise else (False,):
                    for fb in feedbacks(c, noisy, measured, r):
                        for s in range(seeds) if noisy else (0,):
                            out.append(
                                {
                                    "case": fault,
                                    "controller": c,
                                    "controller_rate": r,
                                    "noise": noisy,
                                    "actuator_feedback": fb,
                                    "seed": s,
                                    "duration": duration,
                                }
                            )
    return out


def _scenario(case: dict):
    from auvblocks import Scenario
    from auvblocks.faults import parse_fault

    kw = dict(FAULTS[case["case"]][0])
    if "faults" in kw:
        kw["faults"] = (parse_fault(kw["faults"]),)
    if case["duration"] is not None:
        kw["duration"] = case["duration"]
    if case["noise"]:
        kw.update(sensors="typical", seed=case["seed"])
    return Scenario(
        controller=case["controller"],
        controller_rate=case["controller_rate"],
        actuator_feedback=case["actuator_feedback"],
        **kw,
    )


def _case_key(case: dict) -> tuple:
    """What identifies a run of the study (its case fields)."""
    return tuple(
        case.get(k)
        for k in ("case", "controller", "controller_rate", "noise", "actuator_feedback", "seed")
    )


def run_case(case: dict) -> dict:
    """One run: the case and its paper metrics (status "ok"), or the error that stopped it."""
    from auvblocks import paper_metrics, simulate

    start = time.perf_counter()
    try:
        resp = simulate(_scenario(case))
        row = {**case, "status": "ok", **paper_metrics(resp).as_dict()}
    except Exception as exc:  # a run that fails is a result of the study, kept with its reason
        row = {**case, "status": f"{type(exc).__name__}: {' '.join(str(exc).split())[:300]}"}
    row["wall_time_s"] = time.perf_counter() - start
    return row


def summarise(rows: list[dict]) -> dict:
    """Median and 95th percentile of each metric per case, controller, rate, noise, feedback."""
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        key = (r["case"], r["controller"], r["controller_rate"], r["noise"], r["actuator_feedback"])
        groups.setdefault(key, []).append(r)
    out = {}
    for (case, c, rate, noise, fb), rs in groups.items():
        ok = [r for r in rs if r["status"] == "ok"]
        entry = {"runs": len(rs), "failed": len(rs) - len(ok)}
        for col, _ in METRICS:
            v = np.array([np.nan if r.get(col) is None else r[col] for r in ok], float)
            never = int(np.isnan(v).sum())
            fin = v[~np.isnan(v)]
            entry[col] = {
                "never": never,
                "median": float(np.median(fin)) if fin.size else None,
                "p95": float(np.quantile(fin, 0.95)) if fin.size else None,
            }
        out["|".join(map(str, (case, c, rate, noise, fb)))] = entry
    return out


def keeps_behaviour(entry: dict, reference: dict) -> bool:
    """Whether a digital case (summary entry) keeps the continuous run's behaviour."""
    if entry["failed"]:
        return False
    for k in ("depth_settling_s", "pitch_settling_s"):  # settles where the continuous run does
        if entry[k]["never"] > reference[k]["never"]:
            return False
    for col, (rel, ab) in KEEPS.items():
        a, b = entry[col]["median"], reference[col]["median"]
        if a is None or b is None:
            if (a is None) != (b is None):
                return False
            continue
        if abs(a - b) > max(rel * abs(b), ab):
            return False
    return True


def lowest_kept_rates(summary: dict) -> dict:
    """case|controller|noise|feedback -> the lowest rate at which the behaviour is kept
    (every faster rate keeping it too), None if even the fastest loses it."""
    out = {}
    digital = sorted((r for r in RATES if r is not None), reverse=True)
    for key, ref in summary.items():
        case, c, rate, noise, fb = key.split("|")
        if rate != "None":
            continue
        kept = None
        for r in digital:
            e = summary.get("|".join((case, c, str(r), noise, fb)))
            if e is None or not keeps_behaviour(e, ref):
                break
            kept = r
        out["|".join((case, c, noise, fb))] = kept
    return out


# ------------------------------------------------------------------------- outputs


def linear_figure(pred: dict, path: Path) -> None:
    """Weakest phase, delay and gain margins of the hover loops against the rate."""
    keys = (
        ("phase_margin_deg", "phase margin (deg)"),
        ("delay_margin_s", "delay margin (s)"),
        ("upper_gain_margin_db", "gain margin (dB)"),
        ("disk_margin", "disk margin"),
    )
    fig, axes = plt.subplots(1, len(keys), figsize=(13, 3.4), layout="constrained")
    for f, data in pred["faults"].items():
        cont = data["margins"]["continuous"]
        rates = [r for r in pred["rates"] if r is not None]
        for ax, (key, label) in zip(axes, keys, strict=True):
            ys = [weakest(data["margins"][f"{r:g}"], key) for r in rates]
            base = weakest(cont, key)
            ax.semilogx(rates, [y[1] if y else np.nan for y in ys], "o-", label=f"fault {f}")
            if base:
                ax.axhline(base[1], lw=0.7, ls=":", color=ax.lines[-1].get_color())
            ax.set_xlabel("controller rate (Hz)")
            if key == "delay_margin_s":
                ax.set_yscale("log")
            ax.set_title(f"weakest {label}", fontsize=9)
            ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle("Sampled hover loops (zero-order hold, no delay); dotted: continuous", fontsize=9)
    fig.savefig(path, dpi=90)
    plt.close(fig)


def sim_figure(summary: dict, path: Path) -> None:
    """Median post-fault pitch peak against the rate, per case; dotted: the continuous run."""
    rates = [r for r in RATES if r is not None]
    colors = {"baseline": "tab:blue", "proposed": "tab:red"}
    series = (
        (False, "true", "-"),
        (False, "model", "-."),
        (True, "true", "--"),
        (True, "model", ":"),
        (True, "measured", (0, (1, 3))),
    )
    fig, axes = plt.subplots(1, len(FAULTS), figsize=(13, 3.8), layout="constrained")
    for ax, case in zip(axes, FAULTS, strict=True):
        for c in CONTROLLERS:
            for noise, fb, style in series:
                got = [summary.get(f"{case}|{c}|{r}|{noise}|{fb}") for r in rates]
                if not any(got):
                    continue
                med = [
                    np.nan
                    if e is None or e["pitch_post_fault_peak_deg"]["median"] is None
                    else e["pitch_post_fault_peak_deg"]["median"]
                    for e in got
                ]
                label = f"{c}, {'noise' if noise else 'exact'}" + (
                    f", F {fb}" if c != "baseline" else ""
                )
                ax.semilogx(rates, med, ls=style, marker="o", color=colors[c], label=label)
            ref = summary.get(f"{case}|{c}|None|False|true")
            if ref and ref["pitch_post_fault_peak_deg"]["median"] is not None:
                ax.axhline(
                    ref["pitch_post_fault_peak_deg"]["median"], color=colors[c], lw=0.8, ls=":"
                )
        ax.set_title(FAULTS[case][2], fontsize=9)
        ax.set_xlabel("controller rate (Hz)")
        ax.set_ylabel("post-fault peak |e_theta| (deg), median")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle("Post-fault pitch peak; dotted lines: the continuous controller", fontsize=9)
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _fmt(v, unit="") -> str:
    return "—" if v is None else f"{v:.3g}{unit}"


def observations(summary: dict) -> list[str]:
    """Computed changes from the continuous run, exact sensors, true F (one line each)."""
    out = ["Change from the continuous run (exact sensors, F true), at 100 Hz and at 10 Hz:", ""]
    for case in FAULTS:
        for c in CONTROLLERS:
            ref = summary.get(f"{case}|{c}|None|False|true")
            if ref is None:
                continue
            parts = []
            for col, label in (
                ("pitch_pre_fault_peak_deg", "pre-fault peak"),
                ("pitch_post_fault_peak_deg", "post-fault peak"),
                ("pitch_settling_s", "pitch settling"),
            ):
                b = ref[col]["median"]
                vals = []
                for r in (100.0, 10.0):
                    e = summary.get(f"{case}|{c}|{r}|False|true")
                    a = None if e is None else e[col]["median"]
                    vals.append("—" if a is None or not b else f"{100 * (a - b) / b:+.0f} %")
                parts.append(f"{label} {vals[0]} / {vals[1]}")
            out.append(f"- {FAULTS[case][2]}, {c}: " + "; ".join(parts))
    return out + [""]


def comparison(pred: dict, summary: dict) -> list[str]:
    """The linear prediction against the simulations (exact sensors, true F), per fault."""
    out = ["### Linear prediction against the simulations", ""]
    out += [
        "Exact sensors, the law reading the true F and F_dot. Linear: the weakest phase "
        "margin and delay margin of the sampled hover loops in the fault state after the "
        "fault (the same for both controllers: at an equilibrium the saturation-aware term "
        "vanishes). Simulated: post-fault peak |e_theta| (deg) and pitch settling (s).",
        "",
    ]
    head = ["case", "rate", "linear PM", "linear DM"]
    head += [f"{c}: peak / settling" for c in CONTROLLERS]
    out += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for case, (_, state, label) in FAULTS.items():
        data = pred["faults"].get(str(state)) if state is not None else None
        for r in pred["rates"]:
            rk = "continuous" if r is None else f"{r:g}"
            pm = weakest(data["margins"][rk], "phase_margin_deg") if data else None
            dm = weakest(data["margins"][rk], "delay_margin_s") if data else None
            cells = [label, "continuous" if r is None else f"{r:g} Hz"]
            cells += [
                "—" if pm is None else f"{pm[1]:.3g}°",
                "—" if dm is None else f"{dm[1]:.3g} s",
            ]
            seen = False
            for c in CONTROLLERS:
                e = summary.get(f"{case}|{c}|{r}|False|true")
                if e is None:
                    cells.append("—")
                    continue
                seen = True
                peak = e["pitch_post_fault_peak_deg"]["median"]
                st = e["pitch_settling_s"]["median"]
                cells.append(f"{_fmt(peak)} / {_fmt(st)}" + (" (failed)" if e["failed"] else ""))
            if seen:
                out.append("| " + " | ".join(cells) + " |")
    out += [
        "",
        "The linear loop has no fault state for the partial loss (its detector declares "
        "k = 0.5, a point analysis_diagram does not build): '—'.",
        "",
    ]
    return out


def markdown(pred: dict, summary: dict | None, kept: dict | None, meta: dict) -> str:
    """The study's write-up from what this run computed (sections not run are said so)."""
    lines = ["# The digital controller: sampling, noise and estimated actuator outputs", ""]
    lines += [f"Generated by `analysis/digital_controller.py` ({meta['command']}).", ""]
    lines += ["## Linear prediction (sampled hover loops)", ""]
    lines += [
        "Margins of the hover loops of `auvblocks.linear.loop_transfers(..., "
        "controller_rate=)` (discretised loop, zero-order hold, no computation delay), the "
        "weakest loop of each fault state; the lowest stable rate is where a closed-loop "
        "pole of the sampled loop leaves the unit circle (bisection to 1 %).",
        "",
    ]
    head = ["fault state", "margin"] + [
        "continuous" if r is None else f"{r:g} Hz" for r in pred["rates"]
    ]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for f, data in pred["faults"].items():
        for key, label, unit in (
            ("upper_gain_margin_db", "GM", " dB"),
            ("phase_margin_deg", "PM", "°"),
            ("delay_margin_s", "DM", " s"),
            ("disk_margin", "disk", ""),
        ):
            cells = []
            for r in pred["rates"]:
                w = weakest(data["margins"]["continuous" if r is None else f"{r:g}"], key)
                cells.append("—" if w is None else f"{_fmt(w[1], unit)} ({w[0]})")
            lines.append(f"| {f} | {label} | " + " | ".join(cells) + " |")
    lines += [""]
    for f, data in pred["faults"].items():
        r = data["lowest_stable_rate_hz"]
        lo, hi, n = data["scanned_hz"]
        text = (
            f"stable at every one of {n} rates from {lo:g} to {hi:g} Hz"
            if r is None
            else f"stable at every rate above {r:.3g} Hz"
        )
        win = "; ".join(f"{a:.3g}-{b:.3g} Hz" for a, b in data["unstable_windows_hz"])
        lines.append(f"- fault state {f}: {text}" + (f" (unstable at {win})" if win else ""))
    lines += ["", "![linear](digital_controller_linear.png)", ""]
    lines += ["## Simulations", ""]
    if summary is None:
        lines += [
            "Not run: " + meta.get("not_run", "the simulations were not part of this run") + ".",
            "",
        ]
        return "\n".join(lines)
    noise = (
        f"; with sensor noise the median [95th percentile] over {meta['seeds']} seeds"
        if meta["seeds"]
        else ""
    )
    lines += [
        f"{meta['runs']} runs of {meta['duration']:g} s ({meta['failed']} failed, "
        f"{meta['wall_s']:.0f} s of worker time): the paper's metrics{noise}. The baseline "
        "law reads no actuator output, so it is run with F, F_dot 'true' only. The "
        "on-board actuator model (F 'model') runs at every rate with exact sensors and, "
        f"with noise, at {MODEL_NOISE_RATE:g} Hz only (its noisy runs cost the most).",
        "",
    ]
    if meta.get("noise_not_run"):
        lines += [f"Runs with sensor noise: not run ({meta['noise_not_run']}).", ""]
    if meta.get("measured_not_run"):
        lines += [f"actuator_feedback='measured': not run ({meta['measured_not_run']}).", ""]
    lines += comparison(pred, summary)
    for case in FAULTS:
        if not any(k.startswith(case + "|") for k in summary):
            continue
        lines += [f"### {FAULTS[case][2]}", ""]
        head = ["controller", "sensors", "F, F_dot", "rate"] + [lab for _, lab in METRICS]
        lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for key, e in summary.items():
            k_case, c, rate, noise, fb = key.split("|")
            if k_case != case:
                continue
            cells = []
            for col, _ in METRICS:
                m = e[col]
                cell = _fmt(m["median"]) + (f" [{_fmt(m['p95'])}]" if noise == "True" else "")
                if m["never"]:
                    cell += f" ({m['never']} never)"
                cells.append(cell)
            rate_s = "continuous" if rate == "None" else f"{float(rate):g} Hz"
            fail = f" ({e['failed']} failed)" if e["failed"] else ""
            lines.append(
                f"| {c} | {'typical' if noise == 'True' else 'exact'} | {fb} | {rate_s}{fail} | "
                + " | ".join(cells)
                + " |"
            )
        lines += [""]
    lines += ["## Where each controller loses the paper's behaviour", ""]
    crit = ", ".join(f"{k} within {int(100 * a)} % or {b:g}" for k, (a, b) in KEEPS.items())
    lines += [f"Criterion: the run finishes and settles, and {crit} of the continuous run.", ""]
    for key, r in (kept or {}).items():
        case, c, noise, fb = key.split("|")
        who = f"{FAULTS[case][2]}, {c}, {'typical' if noise == 'True' else 'exact'} sensors"
        who += f", F {fb}" if c != "baseline" else ""
        lines.append(
            f"- {who}: " + ("lost at 100 Hz already" if r is None else f"kept down to {r:g} Hz")
        )
    lines += [""] + observations(summary)
    lines += ["", "![simulations](digital_controller_sims.png)", ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="CI smoke run: 2 seeds, 2 rates, 1 case")
    p.add_argument("-n", type=int, default=100, help="seeds with sensor noise (100)")
    p.add_argument("--workers", type=int, default=None, help="processes (default: cores)")
    p.add_argument("--out", type=Path, default=OUT)
    p.add_argument("--linear-only", action="store_true", help="the linear prediction alone")
    p.add_argument("--write-md", type=Path, help="write the study's Markdown here")
    args = p.parse_args(argv)
    if args.n < 100 and not args.quick:
        p.error("-n must be >= 100 seeds for the study (use --quick for a smoke run)")
    args.out.mkdir(parents=True, exist_ok=True)
    flags = (["--quick"] if args.quick else []) + (["--linear-only"] if args.linear_only else [])
    flags += [] if args.quick or args.n == 100 else ["-n", str(args.n)]
    meta: dict = {"command": " ".join(["python analysis/digital_controller.py", *flags])}

    rates = (None, 20.0) if args.quick else RATES
    pred = linear_prediction(
        rates, faults=(0, 1) if args.quick else (0, 1, 2), scan=8 if args.quick else 60
    )
    (args.out / "linear.json").write_text(json.dumps(pred, indent=1))
    linear_figure(pred, args.out / "digital_controller_linear.png")
    for f, data in pred["faults"].items():
        print(
            f"fault state {f}: stable above {data['lowest_stable_rate_hz']} Hz; unstable "
            f"windows {data['unstable_windows_hz']}"
        )

    summary = kept = None
    if args.linear_only:
        meta["not_run"] = "this run was --linear-only"
    elif missing := missing_fields():
        meta["not_run"] = f"this auvblocks' Scenario has no {', '.join(missing)}"
        print(f"simulations not run: Scenario has no {', '.join(missing)}")
    else:
        seeds = 2 if args.quick else args.n
        noise_missing = missing_fields(NEEDED_NOISE)
        measured = not noise_missing and measured_feedback_available()
        todo = cases(
            seeds,
            rates=rates,
            faults=("aft",) if args.quick else tuple(FAULTS),
            duration=80.0 if args.quick else None,
            noise=not noise_missing,
            measured=measured,
        )
        workers = args.workers or os.cpu_count() or 1
        # every run is journalled as it ends; a second call with the same --out runs only
        # the cases the journal lacks (a torn last line is ignored)
        journal = args.out / "runs.jsonl"
        done: dict = {}
        if journal.exists() and not args.quick:
            for line in journal.read_text().splitlines():
                try:
                    row = json.loads(line)
                except json.JSONDecodeError:
                    continue
                done[_case_key(row)] = row
        else:
            journal.write_text("")
        rest = [c for c in todo if _case_key(c) not in done]
        with ProcessPoolExecutor(max_workers=workers) as pool, journal.open("a") as fh:
            for row in pool.map(run_case, rest, chunksize=4):
                done[_case_key(row)] = row
                fh.write(json.dumps(row) + "\n")
                fh.flush()
        rows = [done[_case_key(c)] for c in todo]
        (args.out / "runs.json").write_text(json.dumps(rows, indent=1))
        summary = summarise(rows)
        kept = lowest_kept_rates(summary)
        (args.out / "summary.json").write_text(
            json.dumps({"summary": summary, "lowest_kept_rate_hz": kept}, indent=1)
        )
        sim_figure(summary, args.out / "digital_controller_sims.png")
        meta.update(
            runs=len(rows),
            failed=sum(r["status"] != "ok" for r in rows),
            seeds=seeds if not noise_missing else 0,
            noise_not_run=(
                f"this auvblocks' Scenario has no {', '.join(noise_missing)}"
                if noise_missing
                else None
            ),
            measured_not_run=None
            if measured or noise_missing
            else "the loop refuses actuator_feedback='measured' with the typical sensors",
            wall_s=sum(r["wall_time_s"] for r in rows),
            duration=_scenario(todo[0]).duration,
        )
        print(f"{len(rows)} runs, {meta['failed']} failed, {meta['wall_s']:.0f} s of worker time")
    md = markdown(pred, summary, kept, meta)
    (args.out / "digital_controller.md").write_text(md)
    if args.write_md:  # the write-up and the figures it links, side by side
        args.write_md.write_text(md)
        for png in args.out.glob("digital_controller_*.png"):
            (args.write_md.parent / png.name).write_bytes(png.read_bytes())
    return {"linear": pred, "summary": summary, "kept": kept}


if __name__ == "__main__":
    main()
