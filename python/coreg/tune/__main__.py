"""``python -m coreg.tune``: the gain search of ``coreg tune`` on Ray Tune
(see :mod:`coreg.tune`); prints what ``coreg tune`` prints."""

from __future__ import annotations

import argparse
import json
import os
import sys
from typing import Optional

import coreg.tune
from coreg import CoregError, Params
from coreg.tune import search


def _params_lines(r: dict, argv: list[str]) -> str:
    p, a, c = (f"{r[k]:.4f}" for k in ("k_cp_position", "k_cp_attitude", "k_c"))
    return (
        f"# params [cyber] from: python -m coreg.tune {' '.join(argv)}\n"
        f"k_cp = [{p}, {p}, {p}, {a}, {a}, {a}, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\nk_c = {c}"
    )


def main(argv: Optional[list[str]] = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    ap = argparse.ArgumentParser(prog="python -m coreg.tune", description=coreg.tune.__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rate-ref", type=float, default=30.0, help="rate reference, Hz")
    ap.add_argument("--cr-weight", type=float, default=1.0, help="weight of the CR term")
    ap.add_argument("--samples", type=int, default=64, help="points to score (trials)")
    ap.add_argument("--saturation", default="rotor", help="rotor, px4, channel or none")
    ap.add_argument("--gain-source", default="schedule", help="schedule, fprb or dare")
    ap.add_argument("--params", help="parameter file (default: the bundled Hummingbird set)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the random search")
    ap.add_argument("--out", default=os.path.join("out", "tune"), help="Ray Tune storage directory")
    ap.add_argument("--address", help="Ray cluster to join (e.g. auto or HOST:6379)")
    ap.add_argument("--num-cpus", type=int, help="local Ray only: worker CPUs")
    args = ap.parse_args(argv)
    try:
        params = Params.load(args.params)
        if args.address is not None or args.num_cpus is not None:
            import ray

            ray.init(address=args.address, num_cpus=args.num_cpus,
                     include_dashboard=False, log_to_driver=False)
        r = search(args.rate_ref, args.cr_weight, args.samples, params=params,
                   saturation=args.saturation, gain_source=args.gain_source,
                   seed=args.seed, storage_path=args.out)
    except CoregError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted: finished trials are kept; re-run with the same --out to resume",
              file=sys.stderr)
        return 130
    shown = {k: v for k, v in r.items() if k not in ("trials",)}
    print(json.dumps(shown, indent=2, allow_nan=True))
    print()
    print(_params_lines(r, argv))
    return 0


if __name__ == "__main__":
    sys.exit(main())
