"""Campaign throughput and worker memory of ``auvblocks.campaign.sweep`` on this machine.

Runs paper-length (300 s) fault scenarios through :func:`auvblocks.campaign.sweep`
on local processes and on a ``distributed.LocalCluster``, each with one and with
two workers, and prints scenarios per minute, the 2-worker / 1-worker ratios and
the peak RSS each worker reached. Not a test: numbers depend on the machine.

    python analysis/campaign_throughput.py [--quick] [--controller baseline]
        [--cases N] [--dask-cases N] [--no-dask] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from auvblocks.campaign import monte_carlo, sweep

OUT = Path(__file__).parent / "out"


#: what is perturbed (as in monte_carlo.py); the actuator limits are not: the proposed law
#: fails when the plant's limit is well above its model's (see campaign_throughput.md)
UNCERTAIN = ("vehicle.M", "vehicle.D_lin", "vehicle.D_quad")


def _cases(controller: str, n: int) -> list[dict]:
    """``n`` distinct paper-length cases: aft/surface faults at seeded perturbations."""
    per = max(1, -(-n // 2))
    return monte_carlo(
        per,
        seed=1,
        uncertain=UNCERTAIN,
        controller=controller,
        fault=["aft", "surface"],
        fault_time=50.0,
    )[:n]


def _timed(cases, executor=None, workers=None, save_as: Path | None = None) -> dict:
    start = time.perf_counter()
    df = sweep(cases, executor, progress=False, max_workers=workers)
    wall = time.perf_counter() - start
    if save_as:
        df.to_csv(save_as)
    # peak RSS of each worker after its first, middle and last tenth of the campaign
    tenth = max(1, len(df) // 10)
    rss = {
        f"after_case_{k}": df.iloc[:k]
        .groupby("worker_pid")["worker_rss_mb"]
        .max()
        .round(1)
        .tolist()
        for k in (tenth, len(df) // 2, len(df))
    }
    cpu = float(df["cpu_time_s"].mean())
    return {
        "cases": len(df),
        "failed": int((df["status"] != "ok").sum()),
        "wall_s": wall,
        "per_minute": 60.0 * len(df) / wall,
        "mean_case_wall_s": float(df["wall_time_s"].mean()),
        "mean_case_cpu_s": cpu,
        "cpu_bound_per_minute_2_cores": 2 * 60.0 / cpu,
        "workers": int(df["worker_pid"].nunique()),
        "peak_rss_mb": rss,
    }


def _dask(cases, n_workers: int) -> dict:
    from distributed import Client, LocalCluster

    with (
        LocalCluster(
            n_workers=n_workers, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        Client(cluster) as client,
    ):
        client.run(lambda: __import__("auvblocks.campaign"))  # warm the imports
        return _timed(cases, client.get_executor())


def _commit() -> str:
    import subprocess

    try:
        return subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            cwd=Path(__file__).parent,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def main(argv: list[str] | None = None) -> dict:
    """Measure and print; return the numbers."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="a few cases only")
    p.add_argument("--controller", action="append", choices=["baseline", "proposed"])
    p.add_argument("--cases", type=int, default=200, help="cases per measurement (200)")
    p.add_argument("--dask-cases", type=int, default=200, help="cases per Dask measurement (200)")
    p.add_argument("--no-dask", action="store_true")
    p.add_argument("--json", type=Path, default=OUT / "campaign_throughput.json")
    args = p.parse_args(argv)
    n = 6 if args.quick else args.cases
    out = args.json.parent
    out.mkdir(parents=True, exist_ok=True)
    results = {"commit": _commit()}
    for controller in args.controller or ["baseline", "proposed"]:
        cases = _cases(controller, n)
        sweep(cases[:2], progress=False)  # numba caches, imports
        r = {
            "local_1proc": _timed(cases, workers=1),
            "local_2proc": _timed(cases, workers=2, save_as=out / f"throughput_{controller}.csv"),
        }
        r["local_ratio_2_over_1"] = r["local_2proc"]["per_minute"] / r["local_1proc"]["per_minute"]
        if not args.no_dask:
            few = cases[:6] if args.quick else cases[: args.dask_cases]
            r["dask_1worker"] = _dask(few, 1)
            r["dask_2worker"] = _dask(few, 2)
            r["dask_ratio_2_over_1"] = (
                r["dask_2worker"]["per_minute"] / r["dask_1worker"]["per_minute"]
            )
        results[controller] = r
        for k, v in r.items():
            print(
                controller,
                k,
                v
                if not isinstance(v, dict)
                else f"{v['cases']} cases, {v['per_minute']:.0f}/min (CPU-bound on 2 cores: "
                f"{v['cpu_bound_per_minute_2_cores']:.0f}/min), peak RSS {v['peak_rss_mb']} MB, "
                f"failed {v['failed']}",
            )
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(results, indent=2))
    return results


if __name__ == "__main__":
    main()
