"""Evaluate simple sampling-rate policies in ``coreg/RateControl-v0`` against
the thesis's co-regulation law on the same mission, and print the episode
return, the tracking error and the computation of each.

    python python/examples/rate_policy.py [MISSION] [--seed N]

Policies (``mode="rate"``: the action is the next sampling rate):
  * fixed-100Hz: always 100 Hz;
  * error-proportional: the rate grows with the position error,
    ``rate_min + gain * |e_p|``, clipped to the range (fast when far off
    the reference, slow when on it).
The co-regulation law is ``mode="rate_ref"`` with a constant rate reference
(the params' ``x_c,ref``): its cyber controller (thesis eq. 4.2) moves the
rate with the physical error on its own.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

import coreg
import coreg.gym


def run(env: coreg.gym.RateControlEnv, policy, seed: int) -> dict:
    obs, _ = env.reset(seed=seed)
    total, done, info, err = 0.0, False, {}, 0.0
    while not done:
        action = np.array([policy(obs)], dtype=np.float32)
        obs, r, done, _, info = env.step(action)
        total += r
        err += info["position_error_sq"] * info["period"]
    return {"return": total, "error_m2s": err, "executions": info["executions"],
            "lost": info["lost_control"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("mission", nargs="?", default="square")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--turbulence", default="light", help="Dryden level or sigma (m/s)")
    args = ap.parse_args()
    dist = {"turbulence": args.turbulence}
    env = coreg.gym.RateControlEnv(args.mission, mode="rate", disturbance=dist)
    lo, hi = env.action_space.low[0], env.action_space.high[0]
    policies = {
        "fixed-100Hz": lambda obs: 100.0,
        "error-proportional": lambda obs: float(np.clip(lo + 400.0 * np.linalg.norm(obs[:3]), lo, hi)),
    }
    results = {name: run(env, p, args.seed) for name, p in policies.items()}
    law = coreg.gym.RateControlEnv(args.mission, mode="rate_ref", disturbance=dist)
    rate_ref = float(json.loads(law.params.to_json())["cyber"]["rate_ref"])
    results[f"co-regulation (x_c,ref={rate_ref:g} Hz)"] = run(law, lambda obs: rate_ref, args.seed)
    print(f"{args.mission}, turbulence {args.turbulence}, seed {args.seed}; reward weights:"
          f" error {env.error_weight}/m^2 s, computation {env.compute_weight}/execution")
    print(f"{'policy':38} {'return':>10} {'error m^2 s':>12} {'executions':>11}  lost")
    for name, r in results.items():
        print(f"{name:38} {r['return']:10.4f} {r['error_m2s']:12.4f} {r['executions']:11d}  {r['lost']}")


if __name__ == "__main__":
    main()
