"""Resumable columnar store of a sweep: one row per point, the full parameter set flattened to
dotted columns (lists stay list columns), Parquet through pyarrow.

DIR/parts/part-NNNNNN.parquet   rows as they finish, each file written whole (tmp + rename)
DIR/results.parquet             all rows sorted by point, written when the sweep completes
DIR/spec.yaml                   the SPEC as read (for the report)
DIR/runs.jsonl                  one line per run: backend, points computed, time, throughput

A killed sweep loses at most the rows not yet flushed; --resume reads every stored row and
computes only the missing keys.
"""
from __future__ import annotations

import json
from pathlib import Path

import yaml

from .. import output
from ..errors import RprFlexError
from .spec import Point, Spec

RESULTS = "results.parquet"
PARTS = "parts"


def flatten(tree: dict, prefix: str = "") -> dict:
    """{'link': {'diameter': d}} -> {'link.diameter': d}; lists are kept as values."""
    out = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flatten(value, name + "."))
        else:
            out[name] = value
    return out


def make_row(point: Point, outcome: dict) -> dict:
    """Identity, outcome and metrics, the run settings, then every parameter."""
    t = point.task
    return {"point": point.index, "key": point.key, "manipulator": point.manipulator,
            **outcome, "run.duration_s": t.duration, "run.rate_Hz": t.rate,
            "run.window_s": t.window, **flatten(t.params)}


def _pa():
    import pyarrow as pa
    import pyarrow.parquet as pq
    return pa, pq


def _write(rows: list[dict], path: Path) -> None:
    pa, pq = _pa()
    with output.open_output(path, "wb") as fh:
        pq.write_table(pa.Table.from_pylist(rows), fh)


def _read(path: Path):
    """One Parquet file as a Table; a damaged or foreign file is named, never a traceback."""
    pa, pq = _pa()
    try:
        table = pq.read_table(path)
    except (pa.ArrowException, OSError) as exc:
        raise RprFlexError(f"{path}: not a readable Parquet file ({str(exc)[:120]}); move it "
                           f"away to recompute its rows") from None
    missing = {"point", "key"} - set(table.column_names)
    if missing:
        raise RprFlexError(f"{path}: not a sweep result (no column {sorted(missing)[0]!r})")
    return table


def read_rows(directory: str | Path) -> list[dict]:
    """Every stored row (consolidated table and parts, once per key), sorted by point."""
    directory = Path(directory)
    files = [directory / RESULTS] + sorted((directory / PARTS).glob("part-*.parquet"))
    rows = {r["key"]: r for f in files if f.exists() for r in _read(f).to_pylist()}
    return sorted(rows.values(), key=lambda r: r["point"])


def read_table(directory: str | Path):
    """The consolidated results of a finished sweep as a pyarrow Table."""
    path = Path(directory) / RESULTS
    if not path.exists():
        raise RprFlexError(f"{path} not found: run the sweep to completion first "
                           f"(rpr-flex sweep SPEC --output {directory} --resume)")
    return _read(path)


class Store:
    """Rows of one sweep in DIR; refuses to mix sweeps or to overwrite without resume."""

    def __init__(self, directory: str | Path, spec: Spec, resume: bool):
        self.dir = Path(directory)
        self.buffer: list[dict] = []
        rows = read_rows(self.dir) if self.dir.exists() else []
        if rows and not resume:
            raise RprFlexError(f"{self.dir} already holds {len(rows)} sweep rows: pass --resume "
                               f"to continue that sweep, or choose another --output")
        keys = {p.key for p in spec.points}
        foreign = [r for r in rows if r["key"] not in keys]
        if foreign:
            raise RprFlexError(f"{self.dir} holds points of another SPEC (e.g. point "
                               f"{foreign[0]['point']}, {foreign[0]['manipulator']}): resume "
                               f"needs the same SPEC and manipulator files")
        self.done = {r["key"] for r in rows}
        output.make_dir(self.dir / PARTS)
        output.write_text(self.dir / "spec.yaml", yaml.safe_dump(spec.source, sort_keys=False))
        self.next_part = len(list((self.dir / PARTS).glob("part-*.parquet")))

    def add(self, row: dict) -> None:
        """Buffer a finished point's row (written at the next flush)."""
        self.buffer.append(row)
        self.done.add(row["key"])

    def flush(self) -> None:
        """Write the buffered rows as one new part file."""
        if not self.buffer:
            return
        while (path := self.dir / PARTS / f"part-{self.next_part:06d}.parquet").exists():
            self.next_part += 1
        _write(self.buffer, path)
        self.buffer = []
        self.next_part += 1

    def finish(self) -> int:
        """Flush, write results.parquet (all rows by point), drop the parts; rows written."""
        self.flush()
        rows = read_rows(self.dir)
        _write(rows, self.dir / RESULTS)
        for part in (self.dir / PARTS).glob("part-*.parquet"):
            part.unlink()
        return len(rows)

    def log_run(self, record: dict) -> None:
        """Append one line to runs.jsonl (the whole file rewritten atomically: a full disk
        leaves the old lines whole)."""
        path = self.dir / "runs.jsonl"
        try:
            old = path.read_text() if path.exists() else ""
        except OSError as exc:
            raise RprFlexError(f"cannot read {path}: {exc.strerror}") from None
        output.write_text(path, old + json.dumps(record) + "\n")
