"""The co-regulation gain search of ``coreg tune`` on Ray Tune.

``coreg tune`` minimises, by Nelder-Mead on one machine, the cost

    J = PSE_step / PSE_step(DLQR) + PSE_5wp / PSE_5wp(DLQR)
        + w * (CR_step / CR_step(DLQR) + CR_5wp / CR_5wp(DLQR))

of the gains ``k_cp`` (one value on the three position errors, one on the
three attitude errors) and ``k_c``, each flight relative to fixed-rate DLQR
at the rate reference. Here Ray Tune searches the same space with the same
cost: each trial scores one point with the native objective
(:class:`coreg._native.TuneObjective`, the Rust code ``coreg tune`` calls), so
a point scores the same here as in ``coreg tune``. The search algorithm is
Ray Tune's: seeded random search in log space by default (its first trial is
``coreg tune``'s starting point), or any Ray Tune searcher passed in.

    python -m coreg.tune --rate-ref 30 --cr-weight 1 --samples 64 --out DIR [--address ADDR]

A re-run with the same ``--out`` resumes the experiment: finished trials are
kept, unfinished ones run, nothing is scored twice.
"""

from __future__ import annotations

import json
import os
from typing import Any, Optional

from .. import _native
from .._native import CoregError, Params

__all__ = ["SPACE_DECADES", "START", "search"]

#: ``coreg tune``'s Nelder-Mead start (src/experiments/tune.rs): k_cp on
#: position 10 Hz/s per m, on attitude 10 Hz/s per rad, k_c 2 1/s.
START = {"k_cp_position": 10.0, "k_cp_attitude": 10.0, "k_c": 10.0**0.3}

#: Half-width of the search box around :data:`START`, in decades (the
#: simplex starts one decade wide; two either side keeps the tuned gains of
#: params/hummingbird.toml well inside).
SPACE_DECADES = 2.0

_TERMS = ("pse_step", "pse_traj", "cr_step", "cr_traj")
_objectives: dict[tuple, Any] = {}


def _objective(settings: dict) -> Any:
    """The native objective, built once per worker process (it flies the
    DLQR baseline) for each distinct setting."""
    key = tuple(sorted(settings.items()))
    if key not in _objectives:
        s = dict(settings)
        params = Params.from_toml(s.pop("params_toml"), s.pop("params_origin"))
        _objectives[key] = _native.TuneObjective(params, **s)
    return _objectives[key]


def _trial(config: dict) -> dict:
    """One Ray Tune trial: the cost of one point (its final and only result)."""
    obj = _objective(config["settings"])
    cost, terms = obj.cost(config["k_cp_position"], config["k_cp_attitude"], config["k_c"])
    return {"cost": cost, **dict(zip(_TERMS, terms))}


def _read_json(path: str) -> Any:
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def search(
    rate_ref: float = 30.0,
    cr_weight: float = 1.0,
    samples: int = 64,
    *,
    params: Optional[Params] = None,
    saturation: str = "rotor",
    gain_source: str = "schedule",
    seed: int = 0,
    search_alg: Any = None,
    storage_path: Optional[str] = None,
    name: str = "coreg-tune",
) -> dict:
    """Search the gains on Ray Tune (a running ``ray.init`` is used as it is,
    otherwise a local one). Returns what ``coreg tune`` prints as JSON:
    ``k_cp_position``, ``k_cp_attitude``, ``k_c``, ``cost``, ``evaluations``,
    ``best_terms`` and ``baseline_terms`` (``(pse_step, pse_traj, cr_step,
    cr_traj)``), plus ``trials`` (every scored point) and ``path`` (the Ray
    Tune experiment directory; searching again into it resumes it).

    Raises:
        CoregError: the settings were refused (before Ray starts), with the
            command line's message.
    """
    import ray
    from ray import tune
    from ray.tune.search import BasicVariantGenerator

    if samples < 1:
        raise CoregError(f"--samples {samples}: must be at least 1")
    p = params if params is not None else Params.load()
    settings = {
        "params_toml": p.to_toml(),
        "params_origin": str(p.path),
        "rate_ref": float(rate_ref),
        "cr_weight": float(cr_weight),
        "saturation": saturation,
        "gain_source": gain_source,
    }
    # Refuse bad settings here, and get the baseline the trials divide by.
    baseline = list(_objective(settings).baseline)
    span = 10.0**SPACE_DECADES
    space = {
        k: tune.loguniform(v / span, v * span) for k, v in START.items()
    }
    space["settings"] = settings
    if search_alg is None:
        search_alg = BasicVariantGenerator(points_to_evaluate=[dict(START)], random_state=seed)
    storage = os.path.abspath(storage_path or os.path.join("out", "tune"))
    path = os.path.join(storage, name)
    trainable = tune.with_resources(_trial, {"cpu": 1})
    if not ray.is_initialized():
        ray.init(include_dashboard=False, log_to_driver=False)
    recorded = os.path.join(path, "coreg-search.json")
    this_search = {"settings": settings, "samples": samples, "seed": seed,
                   "search_alg": type(search_alg).__name__}
    if tune.Tuner.can_restore(path):
        if _read_json(recorded) != this_search:
            raise CoregError(
                f"{path} holds a search with other settings (see {recorded}); "
                "pass another storage path to start a new one"
            )
        tuner = tune.Tuner.restore(path, trainable=trainable, resume_errored=True)
    else:
        tuner = tune.Tuner(
            trainable,
            param_space=space,
            tune_config=tune.TuneConfig(
                metric="cost", mode="min", num_samples=samples, search_alg=search_alg
            ),
            run_config=tune.RunConfig(storage_path=storage, name=name, verbose=0),
        )
        os.makedirs(path, exist_ok=True)
        with open(recorded, "w") as f:
            json.dump(this_search, f, sort_keys=True)
    grid = tuner.fit()
    trials = []
    for r in grid:
        if r.error is not None or r.metrics is None or "cost" not in r.metrics:
            continue
        trials.append(
            {
                **{k: r.config[k] for k in START},
                "cost": r.metrics["cost"],
                "terms": [r.metrics[t] for t in _TERMS],
            }
        )
    if not trials:
        raise CoregError(f"no trial of {path} finished")
    best = min(trials, key=lambda t: t["cost"])
    return {
        **{k: best[k] for k in START},
        "cost": best["cost"],
        "evaluations": len(trials),
        "best_terms": best["terms"],
        "baseline_terms": baseline,
        "trials": trials,
        "path": path,
    }
