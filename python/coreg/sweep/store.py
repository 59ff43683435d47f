"""A sweep's results on disk: one Parquet file per finished batch under
``OUT/parts/``, written to a temporary name and renamed into place, so a
part is either whole or absent whatever kills the sweep. Together the parts
are one Parquet dataset, one row per flight, keyed by ``flight_id``."""

from __future__ import annotations

import glob
import hashlib
import json
import os
from typing import Any, Iterable, Mapping, Optional

import pyarrow as pa
import pyarrow.parquet as pq

from .._options import OPTION_TYPES

METRIC_KEYS = ["CSE", "MSE", "CE", "TE", "PSE", "CR", "PWR", "MXP"]

_ARROW = {str: pa.string(), float: pa.float64(), int: pa.int64(), bool: pa.bool_()}

#: Every part has this schema (a setting a flight does not set is null).
SCHEMA = pa.schema(
    [
        ("flight_id", pa.string()),
        ("params", pa.string()),
        ("mission", pa.string()),
        *[(k, _ARROW[t]) for k, t in OPTION_TYPES.items()],
        *[(k, pa.float64()) for k in METRIC_KEYS],
        ("status", pa.string()),
        ("lost_time", pa.float64()),
        ("lost_reason", pa.string()),
        ("t_end", pa.float64()),
        ("executions", pa.int64()),
        ("label", pa.string()),
        ("error", pa.string()),
        ("settings_json", pa.string()),
    ]
)


def row(job: Any, params: str, flight_json: Mapping[str, Any]) -> dict:
    """One flight's row: its settings as the spec gave them, and what
    ``coreg fly --json`` reports (or the refusal in ``error``)."""
    r: dict[str, Any] = {"flight_id": job.flight_id, "params": params, "mission": job.mission}
    for k in OPTION_TYPES:
        v = job.options.get(k)
        if isinstance(v, list):
            v = json.dumps(v)
        r[k] = v
    if "error" in flight_json:
        r["error"] = flight_json["error"]
        r["status"] = "refused"
        return r
    m = flight_json["metrics"]
    for k in METRIC_KEYS:
        r[k] = m[k]
    out = flight_json["outcome"]
    r["status"] = out["status"]
    r["lost_time"] = out.get("time")
    r["lost_reason"] = out.get("reason")
    r["t_end"] = flight_json["t_end"]
    r["executions"] = flight_json["control_task"]["executions"]
    r["label"] = flight_json["label"]
    r["settings_json"] = json.dumps(flight_json["settings"], sort_keys=True)
    return r


def parts_dir(out: str) -> str:
    return os.path.join(out, "parts")


def done_ids(out: str) -> set[str]:
    """The ids of the flights whose batch was written."""
    ids: set[str] = set()
    for path in sorted(glob.glob(os.path.join(parts_dir(out), "*.parquet"))):
        ids.update(pq.read_table(path, columns=["flight_id"]).column(0).to_pylist())
    return ids


def write_part(out: str, rows: Iterable[Mapping[str, Any]]) -> str:
    """Write one batch's rows atomically; the name is a hash of its ids."""
    rows = list(rows)
    d = parts_dir(out)
    os.makedirs(d, exist_ok=True)
    key = hashlib.sha256("".join(sorted(r["flight_id"] for r in rows)).encode()).hexdigest()[:16]
    path = os.path.join(d, f"part-{key}.parquet")
    tmp = os.path.join(d, f".part-{key}.{os.getpid()}.tmp")
    table = pa.Table.from_pylist([dict(r) for r in rows], schema=SCHEMA)
    pq.write_table(table, tmp)
    with open(tmp, "rb") as f:
        os.fsync(f.fileno())
    os.replace(tmp, path)
    return path


def load(out: str, columns: Optional[list[str]] = None) -> pa.Table:
    """Every row of a sweep's results as one table."""
    paths = sorted(glob.glob(os.path.join(parts_dir(out), "*.parquet")))
    if not paths:
        return SCHEMA.empty_table()
    return pa.concat_tables([pq.read_table(p, columns=columns) for p in paths])
