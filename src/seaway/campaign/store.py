"""The campaign's Parquet results: ``runs.parquet`` (one row per run) and
``ships.parquet`` (one row per run and ship).

While a campaign runs, finished rows go to part files in ``parts/`` every few runs;
at the end (also after an interruption) the parts are merged into the two files.
Rows are keyed by the run's ``key``; the last row written for a key wins.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

RUNS_FILE = "runs.parquet"      # one row per run
SHIPS_FILE = "ships.parquet"    # one row per run and ship

# columns whose values depend on the machine and the moment, not on the run
TIMING_COLUMNS = ("wall_time_s", "realtime_factor", "worker_wall_s", "traceback")
TIMING_PREFIXES = ("solve_time_ms.", "step_time_ms.")


def is_timing(col: str) -> bool:
    return col in TIMING_COLUMNS or col.startswith(TIMING_PREFIXES)


def _column(values: list[Any]) -> pa.Array:
    try:
        return pa.array(values)
    except (pa.ArrowInvalid, pa.ArrowTypeError):      # mixed kinds: keep as JSON text
        return pa.array([None if v is None else v if isinstance(v, str) else json.dumps(v)
                         for v in values], type=pa.string())


def to_table(rows: list[dict[str, Any]]) -> pa.Table:
    """Rows with possibly different keys as one table (missing values are null)."""
    cols: list[str] = []
    seen: set[str] = set()
    for r in rows:
        for k in r:
            if k not in seen:
                seen.add(k)
                cols.append(k)
    return pa.table({c: _column([r.get(c) for r in rows]) for c in cols})


def _read(path: Path) -> pa.Table | None:
    return pq.read_table(path) if path.exists() else None


def _concat(tables: list[pa.Table]) -> pa.Table | None:
    tables = [t for t in tables if t is not None and t.num_rows]
    if not tables:
        return None
    try:
        return pa.concat_tables(tables, promote_options="permissive")
    except (pa.ArrowInvalid, pa.ArrowTypeError):
        # columns of incompatible kinds across parts: fall back to text for those
        rows = [r for t in tables for r in t.to_pylist()]
        return to_table(rows)


def _dedupe(table: pa.Table) -> pa.Table:
    keys = table.column("key").to_pylist()
    last = {k: i for i, k in enumerate(keys)}
    idx = sorted(last.values())
    table = table.take(pa.array(idx))
    if "index" in table.column_names and "ship" not in table.column_names:
        order = sorted(range(table.num_rows),
                       key=lambda i: (table.column("index")[i].as_py() is None,
                                      table.column("index")[i].as_py() or 0))
        table = table.take(pa.array(order, type=pa.int64()))
    return table


class ResultStore:
    """Reads what a results folder holds and appends to it."""

    def __init__(self, out: str | Path, flush_every: int = 10, flush_s: float = 30.0) -> None:
        self.out = Path(out)
        self.parts = self.out / "parts"
        self.flush_every, self.flush_s = flush_every, flush_s
        self._runs: list[dict[str, Any]] = []
        self._ships: list[dict[str, Any]] = []
        self._last = time.monotonic()
        self._n = 0

    @property
    def runs_path(self) -> Path:
        return self.out / RUNS_FILE

    @property
    def ships_path(self) -> Path:
        return self.out / SHIPS_FILE

    def _part_files(self, kind: str) -> list[Path]:
        return sorted(self.parts.glob(f"{kind}-*.parquet")) if self.parts.exists() else []

    def load(self, kind: str = "runs") -> pa.Table | None:
        """Everything written so far (merged file and parts), one row per key (runs)."""
        main = self.runs_path if kind == "runs" else self.ships_path
        t = _concat([_read(main), *(_read(p) for p in self._part_files(kind))])
        if t is None:
            return None
        if kind == "runs":
            return _dedupe(t)
        return t

    def done(self, retry_errors: bool = False) -> set[str]:
        """Keys of the runs already in the results (without errors, if asked)."""
        t = self.load("runs")
        if t is None:
            return set()
        keys = t.column("key").to_pylist()
        if not retry_errors or "error" not in t.column_names:
            return set(keys)
        errs = t.column("error").to_pylist()
        return {k for k, e in zip(keys, errs, strict=True) if e is None}

    def add(self, result: dict[str, Any]) -> None:
        self._runs.append(result["run"])
        self._ships.extend(result["ships"])
        if (len(self._runs) >= self.flush_every
                or time.monotonic() - self._last >= self.flush_s):
            self.flush()

    def flush(self) -> None:
        """Write the buffered rows as a new part (atomically: temp file, then rename)."""
        self._last = time.monotonic()
        if not self._runs:
            return
        self.parts.mkdir(parents=True, exist_ok=True)
        stamp = f"{time.time_ns()}-{os.getpid()}-{self._n:05d}"
        self._n += 1
        # ship rows first: a run counts as done only once its runs row exists
        if self._ships:
            self._write(to_table(self._ships), self.parts / f"ships-{stamp}.parquet")
        self._write(to_table(self._runs), self.parts / f"runs-{stamp}.parquet")
        self._runs, self._ships = [], []

    @staticmethod
    def _write(table: pa.Table, path: Path) -> None:
        tmp = path.with_suffix(".tmp")
        pq.write_table(table, tmp)
        os.replace(tmp, path)

    def compact(self) -> None:
        """Merge parts into runs.parquet / ships.parquet and remove them.

        Ship rows of a run that was rerun (``--retry-errors``) are replaced by the
        latest run's rows."""
        self.flush()
        runs = self.load("runs")
        ships = self.load("ships")
        if runs is not None:
            self._write(runs, self.runs_path)
        if ships is not None:
            if runs is not None:
                keep = set(runs.column("key").to_pylist())
                rows = [r for r in ships.to_pylist() if r["key"] in keep]
                seen: dict[tuple[str, str], dict[str, Any]] = {}
                for r in rows:
                    seen[(r["key"], r["ship"])] = r
                order = {k: i for i, k in enumerate(runs.column("key").to_pylist())}
                rows = sorted(seen.values(), key=lambda r: (order.get(r["key"], 0),))
                ships = to_table(rows) if rows else None
            if ships is not None:
                self._write(ships, self.ships_path)
        for kind in ("runs", "ships"):
            for p in self._part_files(kind):
                p.unlink()
