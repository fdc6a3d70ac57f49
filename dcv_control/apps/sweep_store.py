"""The output directory of a ``dcv-sweep``: the row journal ``rows.jsonl`` (appended
as runs finish, read back on a resumed sweep), the ``results.parquet`` and
``results.csv`` tables, and each run's series in ``series/<run_id>.npz``."""

from __future__ import annotations

import csv
import json
import os
from pathlib import Path
from typing import Any

__all__ = [
    "CSV_FILE",
    "PARQUET_FILE",
    "ROWS_FILE",
    "SERIES_DIR",
    "read_rows",
    "read_series",
    "store_series",
    "write_tables",
]

ROWS_FILE = "rows.jsonl"
PARQUET_FILE = "results.parquet"
CSV_FILE = "results.csv"
SERIES_DIR = "series"


def store_series(out: Path, row: dict[str, Any]) -> dict[str, Any]:
    """Move the row's arrays to ``DIR/series/<run_id>.npz`` (atomic); the row names it."""
    series = row.pop("series", None)
    if series:
        import numpy as np

        folder = out / SERIES_DIR
        folder.mkdir(exist_ok=True)
        path = folder / f"{row['run_id']}.npz"
        tmp = path.with_suffix(".tmp.npz")
        np.savez(tmp, **series)
        os.replace(tmp, path)
        row["series_file"] = f"{SERIES_DIR}/{path.name}"
    return row


def read_series(out: str | os.PathLike[str], row: dict[str, Any]) -> dict[str, Any]:
    """The arrays stored for ``row`` (name -> numpy array; empty if it has none)."""
    name = row.get("series_file")
    if not name:
        return {}
    import numpy as np

    with np.load(Path(out) / name) as data:
        return {k: data[k] for k in data.files}


def read_rows(out: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """Rows of DIR's journal (a torn last line of an interrupted sweep is skipped)."""
    path = Path(out) / ROWS_FILE
    rows: list[dict[str, Any]] = []
    if path.is_file():
        for line in path.read_text().splitlines():
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue
            if isinstance(row, dict) and "run_id" in row:
                rows.append(row)
    return rows


def write_tables(out: Path, rows: list[dict[str, Any]]) -> dict[str, Path]:
    """results.parquet and results.csv from ``rows`` (each written atomically)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    columns: list[str] = []
    for row in rows:
        columns += [k for k in row if k not in columns]
    arrays = []
    for c in columns:
        values = [r.get(c) for r in rows]
        try:
            arrays.append(pa.array(values))
        except (pa.ArrowInvalid, pa.ArrowTypeError):  # mixed types: the column as text
            arrays.append(pa.array([None if v is None else str(v) for v in values]))
    table = pa.Table.from_arrays(arrays, names=columns)
    paths = {"parquet": out / PARQUET_FILE, "csv": out / CSV_FILE}
    pq.write_table(table, paths["parquet"].with_suffix(".parquet.tmp"))
    os.replace(paths["parquet"].with_suffix(".parquet.tmp"), paths["parquet"])
    tmp = paths["csv"].with_suffix(".csv.tmp")
    with tmp.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns)
        writer.writeheader()
        writer.writerows({c: _csv_value(r.get(c)) for c in columns} for r in rows)
    os.replace(tmp, paths["csv"])
    return paths


def _csv_value(v: Any) -> Any:
    return "" if v is None else v
