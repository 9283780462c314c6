"""Run a validated Spec: in-process (1 worker), on a local process pool (default), or on a
Dask distributed cluster (--scheduler). The same task function computes every point on
every backend, so the tables agree to the last digit.

The model's compiled kernel is a shared library loaded at import, so workers need no
warm-up; setup time is the pool's start or the cluster connection.
"""
from __future__ import annotations

import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context
from pathlib import Path

from ..errors import RprFlexError
from .spec import Point, Spec
from .store import Store, make_row
from .task import evaluate

FLUSH_SECONDS = 1.0  # rows reach disk at least this often: a kill loses no more


def default_workers() -> int:
    """The cores this process may run on."""
    return len(os.sched_getaffinity(0))


def max_workers() -> int:
    """More processes than 4 per usable core only cost memory and start-up time."""
    return 4 * default_workers()


def check_workers(workers: int | None) -> int:
    """The pool size: the default, or a requested one within 1..max_workers()."""
    if workers is not None and not 1 <= workers <= max_workers():
        raise RprFlexError(f"--workers = {workers} is out of range: must be 1..{max_workers()} "
                           f"(4 per usable core)")
    return workers or default_workers()


# Each backend is a generator: it first yields None once set up (pool started, cluster
# reached), then (point, outcome) per finished point, so setup and throughput are timed apart.

def _inline(points: list[Point]):
    yield None
    for p in points:
        yield p, evaluate(p.task)


def _pool(points: list[Point], workers: int):
    with ProcessPoolExecutor(workers, mp_context=get_context("fork")) as pool:
        yield None
        futures = {pool.submit(evaluate, p.task): p for p in points}
        try:
            for fut in as_completed(futures):
                yield futures[fut], fut.result()
        finally:
            for fut in futures:
                fut.cancel()


def _dask(points: list[Point], address: str):
    from distributed import Client
    from distributed import as_completed as dask_completed
    try:
        client = Client(address, timeout="20s")
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        raise RprFlexError(f"cannot reach the Dask scheduler at {address}: {exc}") from None
    with client:
        yield None
        futures = {client.submit(evaluate, p.task, key=f"rpr-flex-point-{p.key}", pure=False): p
                   for p in points}
        try:
            for fut in dask_completed(futures):
                yield futures[fut], fut.result()
        finally:
            client.cancel(list(futures))


def run(spec: Spec, output: str | Path, workers: int | None = None,
        scheduler: str | None = None, resume: bool = False, progress: bool = True) -> dict:
    """Compute every point not yet in the store at `output`; returns a summary with the keys
    computed in this run, counts, setup time (pool, cluster), compute wall time and
    throughput (points per second of compute wall time)."""
    from tqdm import tqdm
    workers = check_workers(workers)
    store = Store(output, spec, resume)
    pending = [p for p in spec.points if p.key not in store.done]
    backend = (f"dask {scheduler}" if scheduler else
               "in-process" if workers == 1 or len(pending) == 1 else f"pool of {workers}")
    summary = {"spec": spec.name, "points": len(spec.points),
               "stored_before": len(spec.points) - len(pending), "backend": backend,
               "computed": 0, "failed": 0, "computed_keys": [], "setup_s": 0.0}
    start = time.perf_counter()
    if pending:
        source = (_dask(pending, scheduler) if scheduler else
                  _inline(pending) if backend == "in-process" else _pool(pending, min(workers, len(pending))))
        next(source)
        summary["setup_s"] = time.perf_counter() - start
        start = time.perf_counter()
        bar = tqdm(total=len(pending), unit="pt", desc=spec.name, file=sys.stderr,
                   disable=not progress, smoothing=0.1)
        flushed = time.monotonic()
        try:
            for point, outcome in source:
                store.add(make_row(point, outcome))
                summary["computed"] += 1
                summary["computed_keys"].append(point.key)
                summary["failed"] += outcome["status"] != "ok"
                bar.set_postfix(failed=summary["failed"], refresh=False)
                bar.update()
                if time.monotonic() - flushed > FLUSH_SECONDS:
                    store.flush()
                    flushed = time.monotonic()
        finally:
            bar.close()
            store.flush()
            source.close()
    seconds = time.perf_counter() - start
    summary.update(seconds=seconds, rows=store.finish(),
                   points_per_s=summary["computed"] / seconds if summary["computed"] else 0.0)
    store.log_run({k: v for k, v in summary.items() if k != "computed_keys"} |
                  {"workers": workers if not scheduler else None, "rate_Hz": spec.rate,
                   "finished": time.strftime("%Y-%m-%dT%H:%M:%S")})
    return summary
