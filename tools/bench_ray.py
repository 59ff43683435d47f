"""Flights per second of a local Ray sweep with 2 workers against the same
flights flown by the Rust experiment runner in one process (its thread
pool, one native call), in one run; prints both and the overhead ratio.

    python tools/bench_ray.py [--flights 200] [--batch 50] [--duration 10]

The Ray figure includes everything a sweep does after start-up (batching,
shipping params and missions, writing the Parquet parts); ``ray.init`` is
timed apart. Target: overhead at most 1.3x for batches of 50 or more.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import ray

import coreg
from coreg import _native
from coreg.sweep import Spec, run


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--flights", type=int, default=200)
    ap.add_argument("--batch", type=int, default=50)
    ap.add_argument("--duration", type=float, default=10.0, help="flight length, s")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    seeds = list(range(args.flights // 4))
    spec = Spec.from_dict(
        {
            "sweep": {"batch": args.batch},
            "fixed": {"duration": args.duration, "turbulence": "light"},
            "grid": {"mission": ["square", "circle"], "controller": ["dlqr"],
                     "rate": [100, 500], "seed": seeds},
        }
    )
    n = len(spec.jobs)
    params = coreg.Params.load()
    names = sorted({j.mission for j in spec.jobs})
    missions = [coreg.Mission.load(m) for m in names]
    jobs = [(names.index(j.mission), j.options_json()) for j in spec.jobs]

    def rust_runner() -> float:
        t0 = time.perf_counter()
        rust = _native.fly_batch(params, missions, jobs, threads=True)
        assert all('"error"' not in r[:10] for r in rust)
        return time.perf_counter() - t0

    # Timed before and after the Ray run, the better of the two: on a
    # shared machine the load changes under the benchmark.
    t_rust = rust_runner()

    t0 = time.perf_counter()
    ray.init(num_cpus=args.workers, include_dashboard=False, log_to_driver=False)
    t_init = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as out:
        # Warm the workers (process start, import) outside the timing, as a
        # long sweep amortises them.
        warm = Spec.from_dict({"grid": {"mission": ["hover"], "duration": [0.1 * (i + 1) for i in range(args.workers)]},
                               "sweep": {"batch": 1}})
        run(warm, os.path.join(out, "warm"), progress=False)
        t0 = time.perf_counter()
        counts = run(spec, os.path.join(out, "sweep"), progress=False)
        t_ray = time.perf_counter() - t0
    ray.shutdown()
    t_rust = min(t_rust, rust_runner())
    assert counts["flown"] == n
    print(f"{n} flights of {args.duration:g} s, batches of {args.batch}, {args.workers} Ray workers"
          f" (cpus here: {os.cpu_count()})")
    print(f"  Rust runner, one process: {t_rust:7.2f} s  {n / t_rust:8.1f} flights/s")
    print(f"  Ray sweep (to Parquet):   {t_ray:7.2f} s  {n / t_ray:8.1f} flights/s"
          f"   (ray.init {t_init:.1f} s, not counted)")
    print(f"  overhead: {t_ray / t_rust:.2f}x (target <= 1.3x)")


if __name__ == "__main__":
    main()
