"""The table printed at the end of a sweep: per mission and controller, how
many flights, how many completed, and the mean of each metric."""

from __future__ import annotations

from collections import defaultdict

import pyarrow as pa

from .store import METRIC_KEYS


def summary(table: pa.Table) -> str:
    rows = table.select(["mission", "controller", "status", *METRIC_KEYS]).to_pylist()
    groups: dict[tuple, list[dict]] = defaultdict(list)
    for r in rows:
        groups[(r["mission"], r["controller"] or "dlqr")].append(r)
    head = ["mission", "controller", "flights", "completed", *METRIC_KEYS]
    lines = [head]
    for (mission, controller), rs in sorted(groups.items()):
        ok = [r for r in rs if r["status"] == "completed"]
        means = []
        for k in METRIC_KEYS:
            vals = [r[k] for r in ok if r[k] is not None]
            means.append(f"{sum(vals) / len(vals):.4g}" if vals else "-")
        lines.append([mission, controller, str(len(rs)), str(len(ok)), *means])
    widths = [max(len(line[i]) for line in lines) for i in range(len(head))]
    text = ["  ".join(c.ljust(w) for c, w in zip(line, widths)) for line in lines]
    text.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(text)
