"""The options of one flight as the native module takes them: each key is a
``coreg fly`` flag (underscores for dashes) and each value the flag's value,
so that a flight from Python is checked, and flown, as the command line flies
it. Numbers become text with ``repr``, which reads back as the same float."""

from __future__ import annotations

import json
from typing import Any, Mapping, Optional, Sequence, Union

Number = Union[int, float]

#: Option keys and the type of their value (for sweeps' Parquet columns).
OPTION_TYPES: dict[str, type] = {
    "controller": str,
    "rate": float,
    "rate_ref": float,
    "gain_source": str,
    "reference": str,
    "traj_time": float,
    "traj_min_time": bool,
    "pseudo": bool,
    "rate_plan": float,
    "leg_time": float,
    "duration": float,
    "saturation": str,
    "rtol": float,
    "atol": float,
    "init": str,
    "ground": bool,
    "seed": int,
    "wind": str,
    "turbulence": str,
    "turbulence_altitude": float,
    "gust": str,
    "kick": str,
    "sensors": str,
    "noise": str,
}


def _num(x: Number) -> str:
    return repr(float(x)) if not isinstance(x, int) or isinstance(x, bool) else str(x)


def _numbers(v: Union[str, Sequence[Number]]) -> str:
    return v if isinstance(v, str) else ",".join(_num(x) for x in v)


def disturbance_options(disturbance: Optional[Mapping[str, Any]]) -> dict[str, Any]:
    """``fly(disturbance=...)`` as flags. Keys: ``wind`` (north, east[, up]
    air velocity, m/s), ``turbulence`` (``"light"``, ``"moderate"``,
    ``"severe"`` or sigma in m/s), ``turbulence_altitude`` (m), ``gusts``
    (``[t, north, east, up, duration]`` each), ``kicks`` (``["force"|"torque",
    t, duration, x, y, z]`` each); as ``coreg fly --wind/--turbulence/--gust/--kick``."""
    if not disturbance:
        return {}
    known = {"wind", "turbulence", "turbulence_altitude", "gusts", "kicks"}
    unknown = set(disturbance) - known
    if unknown:
        raise ValueError(f"disturbance: unknown keys {sorted(unknown)}; known: {sorted(known)}")
    out: dict[str, Any] = {}
    if disturbance.get("wind") is not None:
        out["wind"] = _numbers(disturbance["wind"])
    t = disturbance.get("turbulence")
    if t is not None:
        out["turbulence"] = t if isinstance(t, str) else _num(t)
    if disturbance.get("turbulence_altitude") is not None:
        out["turbulence_altitude"] = float(disturbance["turbulence_altitude"])
    if disturbance.get("gusts"):
        out["gust"] = [_numbers(g) for g in disturbance["gusts"]]
    if disturbance.get("kicks"):
        out["kick"] = [
            k if isinstance(k, str) else ",".join([str(k[0])] + [_num(x) for x in k[1:]])
            for k in disturbance["kicks"]
        ]
    return out


def normalise(options: Mapping[str, Any]) -> dict[str, Any]:
    """Flat options with ``None`` left out and values in the flags' form
    (``init`` a ``{name: value}`` mapping or ``NAME=VALUE`` strings; ``gust``
    and ``kick`` one string or a list)."""
    out: dict[str, Any] = {}
    for k, v in options.items():
        if v is None:
            continue
        if k not in OPTION_TYPES:
            raise ValueError(f"unknown flight option {k!r}; known: {', '.join(OPTION_TYPES)}")
        if k == "init" and isinstance(v, Mapping):
            v = [f"{name}={_num(x)}" for name, x in v.items()]
        elif k in ("gust", "kick", "init") and isinstance(v, str):
            v = [v]
        elif k in ("wind",) and not isinstance(v, str):
            v = _numbers(v)
        elif k == "turbulence" and not isinstance(v, str):
            v = _num(v)
        elif OPTION_TYPES[k] is float:
            v = float(v)
        elif OPTION_TYPES[k] is int:
            v = int(v)
        out[k] = v
    return out


def to_json(options: Mapping[str, Any]) -> str:
    """The normalised options as the native module's JSON (keys sorted)."""
    return json.dumps(normalise(options), sort_keys=True)
