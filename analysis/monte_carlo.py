"""Monte Carlo over +-20 % plant uncertainty: settling time and peak pitch error.

Each sample multiplies the plant's mass matrix M and its linear and quadratic damping
D_lin, D_quad of Table 2 by its own factor drawn uniformly from [0.8, 1.2] (seeded),
and runs both controllers on both paper fault cases (aft thruster at 50 s, control
surface at 25 s) on that same vehicle: a paired comparison. The model-based
controllers keep the nominal Table 2 model (campaign cases perturb the plant only),
so this is a study of plant/model mismatch; ``--matched`` gives the controllers the
perturbed vehicle too.

    python analysis/monte_carlo.py [--quick] [-n N] [--seed S] [--matched] [--workers W]
        [--out DIR] [--figure PNG]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from auvblocks.campaign import monte_carlo, save, sweep  # noqa: E402

HERE = Path(__file__).parent
OUT = HERE / "out"
UNCERTAIN = ("vehicle.M", "vehicle.D_lin", "vehicle.D_quad")
FAULTS = {"aft": 50.0, "surface": 25.0}
METRICS = [
    ("depth_settling_s", "depth settling time (s)"),
    ("pitch_settling_s", "pitch settling time (s)"),
    ("pitch_post_fault_peak_deg", "post-fault peak |e_theta| (deg)"),
    ("pitch_pre_fault_peak_deg", "pre-fault peak |e_theta| (deg)"),
]


def cases(n: int, seed: int, matched: bool = False) -> list[dict]:
    """n samples x {baseline, proposed} x {aft at 50 s, surface at 25 s}."""
    out = []
    for fault, t in FAULTS.items():
        out += monte_carlo(
            n,
            seed,
            spread=0.2,
            uncertain=UNCERTAIN,
            controller=["baseline", "proposed"],
            fault=fault,
            fault_time=t,
            **({"model_vehicle": "same"} if matched else {}),
        )
    return out


def summarise(df) -> dict:
    """Quantiles of every metric per fault and controller, and paired win counts."""
    ok = df[df["status"] == "ok"]
    res = {}
    for fault, g in ok.groupby("fault"):
        r = {}
        for col, _ in METRICS:
            q = {}
            for c in ("baseline", "proposed"):
                v = g.loc[g["controller"] == c, col]
                q[c] = {
                    "n": int(v.size),
                    "never": int(v.isna().sum()),
                    **{
                        f"q{int(100 * p)}": (
                            float(np.nanquantile(v, p)) if v.notna().any() else None
                        )
                        for p in (0.05, 0.5, 0.95)
                    },
                }
            b = g[g["controller"] == "baseline"].set_index("sample")[col].fillna(np.inf)
            p = g[g["controller"] == "proposed"].set_index("sample")[col].fillna(np.inf)
            common = b.index.intersection(p.index)
            q["proposed_better"] = int((p[common] < b[common]).sum())
            q["pairs"] = int(common.size)
            r[col] = q
        res[fault] = r
    return res


def figure(df, path: Path) -> None:
    """Histograms per fault (rows) and metric (columns), both controllers overlaid."""
    ok = df[df["status"] == "ok"]
    fig, axes = plt.subplots(2, len(METRICS), figsize=(13, 5.2), layout="constrained")
    colors = {"baseline": "tab:blue", "proposed": "tab:orange"}
    for i, fault in enumerate(FAULTS):
        for j, (col, label) in enumerate(METRICS):
            ax = axes[i, j]
            g = ok[ok["fault"] == fault]
            finite = g[col].dropna()
            bins = (
                np.linspace(finite.min(), finite.max(), 25)
                if finite.size and finite.max() > finite.min()
                else 10
            )
            for c in ("baseline", "proposed"):
                v = g.loc[g["controller"] == c, col]
                never = int(v.isna().sum())
                lab = c + (f" ({never} never)" if never else "")
                if v.notna().any():
                    ax.hist(v.dropna(), bins=bins, alpha=0.55, color=colors[c], label=lab)
                else:
                    ax.plot([], [], color=colors[c], label=lab)
            ax.set_title(f"{fault} at {FAULTS[fault]:g} s: {label}", fontsize=8)
            ax.legend(fontsize=7)
            ax.grid(alpha=0.3)
    n = int(ok["sample"].nunique()) if len(ok) else 0
    fig.suptitle(
        f"Monte Carlo, {n} plants with M, D_lin, D_quad each scaled by U(0.8, 1.2)", fontsize=9
    )
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv: list[str] | None = None):
    """Run the study; return the results DataFrame."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="2 samples (CI smoke run)")
    p.add_argument("-n", type=int, default=200, help="samples (200)")
    p.add_argument("--seed", type=int, default=2023)
    p.add_argument("--out", type=Path, default=OUT)
    p.add_argument("--figure", type=Path, help="also write the figure here")
    p.add_argument("--matched", action="store_true", help="controllers model the drawn vehicle")
    p.add_argument("--workers", type=int, default=None, help="local processes (default: cores)")
    p.add_argument("--no-progress", action="store_true")
    args = p.parse_args(argv)
    df = sweep(
        cases(2 if args.quick else args.n, args.seed, args.matched),
        progress=not args.no_progress,
        max_workers=args.workers,
    )
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    save(df, out, stem="monte_carlo")
    summary = summarise(df)
    (out / "monte_carlo.json").write_text(json.dumps(summary, indent=2))
    figure(df, out / "monte_carlo.png")
    if args.figure:
        figure(df, args.figure)
    print(
        f"{len(df)} cases, {int((df['status'] != 'ok').sum())} failed, "
        f"{df['wall_time_s'].sum():.0f} s of worker time"
    )
    for fault, r in summary.items():
        for col, _ in METRICS:
            q = r[col]
            fmt = ", ".join(
                f"{c} median {q[c]['q50']} [{q[c]['q5']}, {q[c]['q95']}] never {q[c]['never']}"
                for c in ("baseline", "proposed")
            )
            print(
                f"{fault:8s} {col:27s} {fmt}; proposed better in {q['proposed_better']}/"
                f"{q['pairs']}"
            )
    return df


if __name__ == "__main__":
    main()
