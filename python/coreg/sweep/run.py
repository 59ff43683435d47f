"""Running a sweep on Ray: the flights not done yet, in batches (one Ray
task flies a batch with one native call, the interpreter's lock released),
each finished batch written as a Parquet part as it comes back."""

from __future__ import annotations

import json
import os
import signal
import threading
from typing import Any, Callable, Optional

from .spec import Job, Spec
from . import store

#: Tasks in flight per worker CPU: enough to keep the workers busy while
#: the driver writes, few enough that a kill loses little.
_QUEUE_PER_CPU = 2

_worker_cache: dict[str, Any] = {}


def _loaded(kind: str, text: str, origin: str) -> Any:
    """Params and missions parsed once per worker process."""
    import coreg

    key = f"{kind}:{origin}:{hash(text)}"
    if key not in _worker_cache:
        cls = coreg.Params if kind == "params" else coreg.Mission
        _worker_cache[key] = cls.from_toml(text, origin)
    return _worker_cache[key]


def fly_batch(
    params: tuple[str, str],
    missions: list[tuple[str, str]],
    jobs: list[tuple[int, str]],
) -> list[str]:
    """Fly one batch (what a Ray task runs); params and missions as
    ``(text, origin)`` so that a worker on another machine needs no files."""
    from coreg import _native

    p = _loaded("params", *params)
    ms = [_loaded("mission", *m) for m in missions]
    return _native.fly_batch(p, ms, jobs)


def batches(spec: Spec, todo: list[Job]) -> list[list[Job]]:
    return [todo[i : i + spec.batch] for i in range(0, len(todo), spec.batch)]


def run(
    spec: Spec,
    out: str,
    address: Optional[str] = None,
    progress: bool = True,
    on_part: Optional[Callable[[str], None]] = None,
) -> dict:
    """Fly every flight of `spec` not yet in `out` on Ray (a running
    ``ray.init`` is used as it is; otherwise a local one, or `address`).
    Returns counts: ``total``, ``skipped`` (already done), ``flown``."""
    import coreg
    import ray

    os.makedirs(out, exist_ok=True)
    done = store.done_ids(out)
    todo = [j for j in spec.jobs if j.flight_id not in done]
    counts = {"total": len(spec.jobs), "skipped": len(spec.jobs) - len(todo), "flown": 0}
    if not todo:
        return counts
    params = coreg.Params.load(spec.params) if spec.params else coreg.Params.load()
    params_ref = (params.to_toml(), str(params.path))
    names = sorted({j.mission for j in todo})
    missions = {n: coreg.Mission.load(n) for n in names}
    if not ray.is_initialized():
        ray.init(address=address, include_dashboard=False, log_to_driver=False)
    remote = ray.remote(num_cpus=1)(fly_batch)
    cpus = max(1, int(ray.cluster_resources().get("CPU", 1)))
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=counts["total"], initial=counts["skipped"], unit="flight", smoothing=0.1)
    pending: dict[Any, list[Job]] = {}
    queue = batches(spec, todo)
    queue.reverse()

    def submit() -> None:
        while queue and len(pending) < _QUEUE_PER_CPU * cpus:
            batch = queue.pop()
            used = sorted({j.mission for j in batch})
            index = {n: i for i, n in enumerate(used)}
            ms = [(missions[n].text, str(missions[n].path)) for n in used]
            jobs = [(index[j.mission], j.options_json()) for j in batch]
            pending[remote.remote(params_ref, ms, jobs)] = batch

    # Ctrl-C stops the sweep at the next batch boundary, whatever native code
    # (Ray's wait, Arrow's writer) the signal lands in: the handler only
    # notes it, and the loop, which wakes at least every 0.2 s, acts on it.
    interrupted = threading.Event()
    in_main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, lambda *_: interrupted.set()) if in_main else None
    try:
        submit()
        while pending:
            if interrupted.is_set():
                raise KeyboardInterrupt
            ready, _ = ray.wait(list(pending), num_returns=1, timeout=0.2)
            for ref in ready:
                batch = pending.pop(ref)
                results = ray.get(ref)
                rows = [
                    store.row(j, str(params.path), json.loads(r)) for j, r in zip(batch, results)
                ]
                path = store.write_part(out, rows)
                counts["flown"] += len(rows)
                if bar is not None:
                    bar.update(len(rows))
                if on_part is not None:
                    on_part(path)
            submit()
    finally:
        if in_main:
            signal.signal(signal.SIGINT, previous if previous is not None else signal.SIG_DFL)
        if bar is not None:
            bar.close()
    return counts
