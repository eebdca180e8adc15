"""Faults in level flight: does the describing function's limit cycle appear?

The margin report (``auvblocks margins --speed 2 --describing-function``) finds the
front-thruster loop conditionally stable at 2 m/s after the aft and the surface
failures, with a harmonic-balance intersection of the command saturation at
about 0.024 rad/s. This study simulates those cases nonlinearly on the full loop
(paper manoeuvre: dive to 50 m in 5 s, fault at 50 s, the fault-tolerant
allocation as in the margin report) for both controllers, and measures the
oscillation left in the last part of the run: the amplitude of the front
thruster's command u_f and of the depth error, and the period of the depth error
(from its zero crossings). Figures go to ``analysis/flight_faults.png``.

Run ``python analysis/flight_faults.py`` (``--quick`` for a short smoke run).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

import auvblocks as ab

HERE = Path(__file__).resolve().parent


def oscillation(t, e, t0):
    """(half peak-to-peak, mean period from zero crossings of e - mean) of e after t0."""
    keep = t >= t0
    t, e = t[keep], e[keep]
    amp = 0.5 * float(e.max() - e.min())
    d = e - e.mean()
    cross = t[1:][np.diff(np.sign(d)) != 0]
    period = float(2 * np.mean(np.diff(cross))) if cross.size > 2 else None
    return amp, period


def run(duration: float, speed: float = 2.0):
    rows, responses = [], {}
    for controller in ("baseline", "proposed"):
        for fault in ("aft", "surface"):
            sc = ab.Scenario(
                controller=controller,
                fault=fault,
                fault_time=50.0,
                duration=duration,
                speed=speed,
                allocation="fault_tolerant",
                dt=0.5,
                name=f"{controller}_{fault}_{speed:g}ms",
            )
            resp = ab.simulate(sc)
            y = dict(zip(resp.output_labels, resp.outputs, strict=True))
            t = resp.time
            t0 = max(50.0, duration - 600.0)
            amp_u, _ = oscillation(t, y["u_f"], t0)
            amp_z, per_z = oscillation(t, y["z"] - y["z_d"], t0)
            rows.append(
                dict(
                    controller=controller,
                    fault=fault,
                    window_s=[t0, duration],
                    u_f_half_p2p_N=amp_u,
                    depth_error_half_p2p_m=amp_z,
                    depth_error_period_s=per_z,
                    max_abs_u_f_N=float(np.abs(y["u_f"][t > 50.0]).max()),
                    surge_speed_range=[float(y["u"][t > 60].min()), float(y["u"][t > 60].max())],
                    nfev=resp.nfev,
                    wall_s=resp.wall_time,
                )
            )
            responses[sc.name] = resp
    return rows, responses


def figure(responses, path):
    fig = Figure(figsize=(10, 6), layout="constrained")
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    for name, resp in responses.items():
        y = dict(zip(resp.output_labels, resp.outputs, strict=True))
        ax1.plot(resp.time, y["z"] - y["z_d"], label=name)
        late = resp.time > 10.0  # the corner pulses of the dive saturate u_f far off scale
        ax2.plot(resp.time[late], y["u_f"][late], label=name)
    ax1.set_ylabel("z − z_d [m]")
    ax2.set_ylabel("u_f [N] (t > 10 s)")
    ax2.set_xlabel("t [s]")
    ax1.axvline(50.0, color="k", lw=0.8, ls=":", label="fault onset")
    ax1.legend(fontsize=7)
    fig.suptitle("Level flight at 2 m/s, fault at 50 s (fault-tolerant allocation)")
    fig.savefig(path, dpi=110)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a 120 s smoke run")
    parser.add_argument("--out", default=str(HERE / "out"))
    args = parser.parse_args(argv)
    duration = 120.0 if args.quick else 1500.0
    rows, responses = run(duration)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "flight_faults.json").write_text(json.dumps(rows, indent=1))
    figure(responses, out / "flight_faults.png" if args.quick else HERE / "flight_faults.png")
    for r in rows:
        print(json.dumps(r))


if __name__ == "__main__":
    main()
