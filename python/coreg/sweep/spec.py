"""A sweep's spec (TOML) and the flights it stands for.

```toml
[sweep]
params = "params/hummingbird.toml"   # optional; default the bundled set
batch = 50                           # flights per Ray task
mode = "grid"                        # or "random"
samples = 100                        # random: how many flights
sample_seed = 0                      # random: seed of the draw

[fixed]                              # options every flight takes
duration = 10.0

[[grid]]                             # grid: the product of the lists;
mission = ["square", "circle"]       # several [[grid]] tables are joined
controller = ["dlqr"]
rate = [50, 100, 200]
seed = [0, 1]

[random]                             # random: each key a list to pick from,
mission = ["square"]                 # or {min, max[, log]} (a float) or
rate = { min = 20, max = 500, log = true }  # {int = [lo, hi]} (inclusive)
```

Every key besides ``mission`` is a ``coreg fly`` flag (underscores for
dashes, values in the flags' form: ``wind = "3,0"``, ``turbulence =
"light"``). A flight's id is a hash of its mission and options, so a
re-run finds the flights already done whatever the order.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import random
import sys
from dataclasses import dataclass, field
from typing import Any, Iterator, Mapping, Optional

from .._options import OPTION_TYPES, normalise

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib  # type: ignore[no-redef]

#: The columns of the settings, in order: the mission, then every flag.
SETTING_KEYS = ["mission", *OPTION_TYPES]


@dataclass(frozen=True)
class Job:
    """One flight of a sweep."""

    flight_id: str
    mission: str
    options: dict = field(hash=False)

    def options_json(self) -> str:
        return json.dumps(self.options, sort_keys=True)


def flight_id(mission: str, options: Mapping[str, Any], params: str) -> str:
    """A stable id: the first 16 hex digits of the SHA-256 of the
    parameters' name, the mission and the normalised options."""
    key = json.dumps({"params": params, "mission": mission, "options": options}, sort_keys=True)
    return hashlib.sha256(key.encode()).hexdigest()[:16]


@dataclass
class Spec:
    """A parsed sweep spec."""

    jobs: list[Job]
    params: Optional[str]
    batch: int
    base_dir: str

    @staticmethod
    def load(path: str) -> "Spec":
        with open(path, "rb") as f:
            data = tomllib.load(f)
        return Spec.from_dict(data, os.path.dirname(os.path.abspath(path)), origin=path)

    @staticmethod
    def from_dict(data: Mapping[str, Any], base_dir: str = ".", origin: str = "spec") -> "Spec":
        sweep = dict(data.get("sweep", {}))
        known = {"params", "batch", "mode", "samples", "sample_seed"}
        bad = set(sweep) - known
        if bad:
            raise ValueError(f"{origin}: [sweep] unknown keys {sorted(bad)}; known: {sorted(known)}")
        mode = sweep.get("mode", "grid")
        fixed = dict(data.get("fixed", {}))
        if mode == "grid":
            grids = data.get("grid")
            if grids is None:
                raise ValueError(f"{origin}: mode \"grid\" needs a [grid] table (or [[grid]] tables)")
            if isinstance(grids, Mapping):
                grids = [grids]
            points = [p for g in grids for p in _grid(g, origin)]
        elif mode == "random":
            if "random" not in data:
                raise ValueError(f"{origin}: mode \"random\" needs a [random] table")
            samples = int(sweep.get("samples", 0))
            if samples <= 0:
                raise ValueError(f"{origin}: mode \"random\" needs [sweep] samples > 0")
            points = list(_random(data["random"], samples, int(sweep.get("sample_seed", 0)), origin))
        else:
            raise ValueError(f"{origin}: [sweep] mode {mode!r}: expected \"grid\" or \"random\"")
        params = sweep.get("params")
        if params is not None:
            params = _resolve(params, base_dir)
        jobs: dict[str, Job] = {}
        for point in points:
            settings = {**fixed, **point}
            if "mission" not in settings:
                raise ValueError(f"{origin}: every flight needs a mission")
            mission = _resolve(str(settings.pop("mission")), base_dir)
            try:
                options = normalise(settings)
            except ValueError as e:
                raise ValueError(f"{origin}: {e}") from None
            fid = flight_id(mission, options, params or "")
            jobs.setdefault(fid, Job(fid, mission, options))
        batch = int(sweep.get("batch", 50))
        if batch <= 0:
            raise ValueError(f"{origin}: [sweep] batch must be positive")
        return Spec(list(jobs.values()), params, batch, base_dir)


def _resolve(path: str, base_dir: str) -> str:
    """A file next to the spec by its path; otherwise the text as given (a
    bundled mission's name, or a path from the working directory)."""
    candidate = os.path.join(base_dir, path)
    return os.path.abspath(candidate) if os.path.isfile(candidate) else path


def _grid(g: Mapping[str, Any], origin: str) -> Iterator[dict]:
    keys = list(g)
    values = []
    for k in keys:
        v = g[k]
        values.append(v if isinstance(v, list) else [v])
    for combo in itertools.product(*values):
        yield dict(zip(keys, combo))


def _random(r: Mapping[str, Any], n: int, seed: int, origin: str) -> Iterator[dict]:
    rng = random.Random(seed)
    for _ in range(n):
        point = {}
        for k, v in r.items():
            if isinstance(v, list):
                point[k] = v[rng.randrange(len(v))]
            elif isinstance(v, Mapping) and "int" in v:
                lo, hi = v["int"]
                point[k] = rng.randint(int(lo), int(hi))
            elif isinstance(v, Mapping) and "min" in v and "max" in v:
                lo, hi = float(v["min"]), float(v["max"])
                if v.get("log"):
                    point[k] = math.exp(rng.uniform(math.log(lo), math.log(hi)))
                else:
                    point[k] = rng.uniform(lo, hi)
            else:
                point[k] = v
        yield point
