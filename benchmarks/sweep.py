"""Benchmark of ``cosim sweep``: samples per second on 1..K Dask workers, scaling efficiency.

    .venv/bin/python benchmarks/sweep.py [--samples N] [--workers 1 2] [--stop-time T]

For each worker count it starts a LocalCluster (processes, 1 thread each), runs a
warm-up sweep (worker imports, FMU loading), then times the same N samples of the
``paper_sweep`` scenario (seed fixed: identical work for every worker count)
end to end: drawing, dispatch, simulation, one Parquet part per sample, merge and
statistics (no plots). Efficiency at K workers is ``rate_K / (K rate_1)``;
utilisation is the simulation wall time summed over samples / (K x elapsed).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cosim.sweep import load_sweep, make_client, run_sweep  # noqa: E402


def measure(workers: int, samples: int, stop: float | None, seed: int = 1) -> dict:
    """Time one sweep of ``samples`` on a fresh LocalCluster of ``workers``."""
    sc, spec = load_sweep("paper_sweep")
    client = make_client(workers)
    try:
        run_sweep(sc, 2 * workers, seed + 1, spec=spec, stop=stop, client=client,
                  progress=False)  # warm-up: imports and first FMU loads on every worker
        with tempfile.TemporaryDirectory() as out:
            t0 = time.perf_counter()
            r = run_sweep(sc, samples, seed, spec=spec, stop=stop, client=client,
                          progress=False, out=Path(out) / "sweep", plots=False)
            elapsed = time.perf_counter() - t0
    finally:
        cluster = client.cluster
        client.close()
        cluster.close()
    ok = int((r.table["status"] == "ok").sum())
    return {"workers": workers, "samples": samples, "ok": ok, "elapsed_s": elapsed,
            "rate": samples / elapsed,
            "utilisation": float(r.table["wall_s"].sum()) / (workers * elapsed)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=48)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--stop-time", type=float, default=None,
                    help="experiment stop [s] (default: the scenario's 10 s)")
    args = ap.parse_args(argv)
    print(f"paper_sweep, {args.samples} samples, stop "
          f"{args.stop_time or 'from the scenario'}, {os.cpu_count()} CPUs")
    rows = [measure(k, args.samples, args.stop_time) for k in args.workers]
    base = rows[0]["rate"] / rows[0]["workers"]
    print(f"{'workers':>7} {'elapsed [s]':>11} {'samples/s':>10} {'speed-up':>9} "
          f"{'efficiency':>10} {'utilisation':>11}")
    for r in rows:
        speedup = r["rate"] / rows[0]["rate"]
        eff = r["rate"] / (r["workers"] * base)
        print(f"{r['workers']:>7} {r['elapsed_s']:>11.2f} {r['rate']:>10.2f} "
              f"{speedup:>8.2f}x {eff:>10.1%} {r['utilisation']:>11.1%}")
        if r["ok"] != r["samples"]:
            print(f"  ({r['samples'] - r['ok']} samples failed)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
