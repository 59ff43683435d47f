"""``python -m coreg.sweep SPEC.toml --out DIR [--address ADDR]``: fly a
sweep on Ray (local by default, a cluster with ``--address``), resumably:
a re-run flies only what is not in DIR yet."""

from __future__ import annotations

import argparse
import sys

from .run import run
from .spec import Spec
from .store import load
from .summary import summary


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m coreg.sweep", description=__doc__)
    ap.add_argument("spec", help="sweep spec (TOML)")
    ap.add_argument("--out", required=True, help="results directory (Parquet parts)")
    ap.add_argument("--address", help="Ray cluster to join (e.g. auto or HOST:6379)")
    ap.add_argument("--num-cpus", type=int, help="local Ray only: worker CPUs")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = ap.parse_args(argv)
    try:
        spec = Spec.load(args.spec)
    except (OSError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if args.num_cpus is not None or args.address is None:
        import ray

        ray.init(
            address=args.address,
            num_cpus=args.num_cpus,
            include_dashboard=False,
            log_to_driver=False,
        )
    try:
        counts = run(spec, args.out, address=args.address, progress=not args.no_progress)
    except KeyboardInterrupt:
        print("interrupted: finished batches are kept; re-run to resume", file=sys.stderr)
        return 130
    print(
        f"{counts['total']} flights: {counts['skipped']} already done, {counts['flown']} flown"
        f" -> {args.out}"
    )
    print(summary(load(args.out)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
