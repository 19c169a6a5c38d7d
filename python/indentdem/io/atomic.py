"""Atomic file writes: a file is written to a temporary name in the same folder, flushed
to disk and renamed over its final name, so a reader (or a resumed study after a crash)
sees either the previous complete file or the new complete one, never half of one."""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Iterable, Sequence
from pathlib import Path

from indentdem.errors import OutputError


def write_bytes(path: str | os.PathLike, data: bytes) -> None:
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as e:
        try:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass
        raise OutputError(f"could not write {path}: {e.strerror or e}; files written before are intact") from e
    try:  # make the rename itself durable
        fd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
    except OSError:
        pass


def write_text(path: str | os.PathLike, text: str) -> None:
    write_bytes(path, text.encode())


def _clean(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    return x


def write_json(path: str | os.PathLike, obj) -> None:
    """JSON with NaN/inf written as null."""
    write_text(path, json.dumps(_clean(obj), indent=2, sort_keys=False) + "\n")


def csv_text(header: Sequence[str], rows: Iterable[Sequence]) -> str:
    """CSV with floats in full precision (repr) and NaN as an empty field."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for row in rows:
        w.writerow(["" if isinstance(v, float) and not math.isfinite(v) else (repr(v) if isinstance(v, float) else v)
                    for v in row])
    return buf.getvalue()


def write_csv(path: str | os.PathLike, header: Sequence[str], rows: Iterable[Sequence]) -> None:
    write_text(path, csv_text(header, rows))


def write_parquet(path: str | os.PathLike, header: Sequence[str], rows: Sequence[Sequence]) -> bool:
    """The same table as Parquet, where pyarrow (the ``[parquet]`` extra) is installed;
    returns whether it was written. NaN stays NaN (a missing value in CSV)."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return False
    columns = {h: [r[k] for r in rows] for k, h in enumerate(header)}
    buf = pa.BufferOutputStream()
    pq.write_table(pa.table(columns), buf)
    write_bytes(path, buf.getvalue().to_pybytes())
    return True
