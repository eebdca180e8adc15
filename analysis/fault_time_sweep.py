"""Does the proposed controller's advantage hold for other fault times?

The paper fails the aft thruster at 50 s and the control surface at 25 s. This
study moves the onset across the 300 s run, for both faults and both
controllers, and compares the paper's metrics (Section 5.2) fault time by
fault time.

    python analysis/fault_time_sweep.py [--quick] [--out DIR] [--figure PNG]

Writes ``DIR/fault_time_sweep.{csv,parquet}`` and the figure (default
``analysis/out/``); ``--figure`` copies it elsewhere (the committed one sits
next to ``fault_time_sweep.md``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from auvblocks.campaign import grid, parse_range, save, sweep  # noqa: E402

HERE = Path(__file__).parent
OUT = HERE / "out"
PAPER_TIMES = {"aft": 50.0, "surface": 25.0}
METRICS = [
    ("pitch_post_fault_peak_deg", "post-fault peak |e_theta| (deg)"),
    ("pitch_settling_s", "pitch settling time (s)"),
    ("depth_rms_m", "depth RMS error (m)"),
]


def cases(quick: bool = False) -> list[dict]:
    """Both controllers x both faults x fault times (5 to 250 s by 5 s; 3 times when quick)."""
    times = [25.0, 50.0, 100.0] if quick else parse_range("5:250:5", "fault_time")
    return grid(fault=["aft", "surface"], fault_time=times, controller=["baseline", "proposed"])


def advantage(df) -> dict:
    """Per fault and metric: how often (over fault times) the proposed controller is better.

    Lower is better for every metric; a settling time that never happens (NaN)
    counts as infinitely long.
    """
    out = {}
    for fault, g in df[df["status"] == "ok"].groupby("fault"):
        piv = {c: g[g["controller"] == c].set_index("fault_time") for c in ("baseline", "proposed")}
        common = piv["baseline"].index.intersection(piv["proposed"].index)
        res = {"fault_times": len(common)}
        for col, _ in METRICS:
            b = piv["baseline"].loc[common, col].fillna(np.inf)
            p = piv["proposed"].loc[common, col].fillna(np.inf)
            res[col] = {
                "proposed_better": int((p < b).sum()),
                "equal": int((p == b).sum()),
                "baseline_better": int((p > b).sum()),
                "baseline_median": float(np.median(b)),
                "proposed_median": float(np.median(p)),
            }
        out[fault] = res
    return out


def figure(df, path: Path) -> None:
    """Metrics against fault time: rows aft / surface, one line per controller."""
    ok = df[df["status"] == "ok"]
    fig, axes = plt.subplots(2, len(METRICS), figsize=(11, 5.2), sharex=True, layout="constrained")
    style = {
        "baseline": dict(color="tab:blue", marker="o"),
        "proposed": dict(color="tab:orange", marker="s"),
    }
    for i, fault in enumerate(("aft", "surface")):
        for j, (col, label) in enumerate(METRICS):
            ax = axes[i, j]
            for c in ("baseline", "proposed"):
                g = ok[(ok["fault"] == fault) & (ok["controller"] == c)].sort_values("fault_time")
                ax.plot(g["fault_time"], g[col], ms=3, lw=1, label=c, **style[c])
                never = g[g[col].isna()]
                if col.endswith("settling_s") and len(never):
                    ax.plot(
                        never["fault_time"],
                        np.full(len(never), 300.0),
                        ls="none",
                        marker="x",
                        color=style[c]["color"],
                    )
            ax.axvline(PAPER_TIMES[fault], color="k", lw=0.6, ls=":")
            ax.set_title(f"{fault} fault: {label}", fontsize=9)
            ax.grid(alpha=0.3)
            if i == 1:
                ax.set_xlabel("fault time (s)")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(
        "Fault-time sweep, 300 s runs (dotted: the paper's fault time; x at 300 s: never settles)",
        fontsize=9,
    )
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv: list[str] | None = None):
    """Run the study; return the results DataFrame."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="3 fault times (CI smoke run)")
    p.add_argument("--out", type=Path, default=OUT)
    p.add_argument("--figure", type=Path, help="also write the figure here")
    p.add_argument("--no-progress", action="store_true")
    args = p.parse_args(argv)
    df = sweep(cases(args.quick), progress=not args.no_progress)
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    save(df, out, stem="fault_time_sweep")
    summary = advantage(df)
    (out / "fault_time_sweep.json").write_text(json.dumps(summary, indent=2))
    figure(df, out / "fault_time_sweep.png")
    if args.figure:
        figure(df, args.figure)
    print(
        f"{len(df)} cases, {int((df['status'] != 'ok').sum())} failed, "
        f"{df['wall_time_s'].sum():.0f} s of worker time"
    )
    for fault, res in summary.items():
        for col, _ in METRICS:
            r = res[col]
            print(
                f"{fault:8s} {col:27s} proposed better at {r['proposed_better']}/"
                f"{res['fault_times']} fault times (median {r['baseline_median']:.3g} -> "
                f"{r['proposed_median']:.3g})"
            )
    return df


if __name__ == "__main__":
    main()
