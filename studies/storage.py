"""Atomic writes: every result goes to a temporary file in the same folder and is renamed.

A write that is killed half-way leaves the previous file intact (``os.replace`` is atomic on
POSIX within one file system).
"""
from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

__all__ = ["atomic_path", "write_json", "write_npz", "write_table", "read_table"]


class atomic_path:
    """Context manager yielding a temporary path beside ``path``; renamed onto it on success."""

    def __init__(self, path, suffix=""):
        self.path = Path(path)
        self.suffix = suffix or "".join(self.path.suffixes)

    def __enter__(self) -> Path:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=".tmp" + self.suffix,
                                   dir=self.path.parent)
        os.close(fd)
        self.tmp = Path(tmp)
        return self.tmp

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            # data on disk before the rename, and the rename on disk before we return
            with open(self.tmp, "rb") as fh:
                os.fsync(fh.fileno())
            os.replace(self.tmp, self.path)
            dfd = os.open(self.path.parent, os.O_RDONLY)
            try:
                os.fsync(dfd)
            finally:
                os.close(dfd)
        else:
            self.tmp.unlink(missing_ok=True)
        return False


def write_json(path, obj) -> Path:
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(obj, indent=2, sort_keys=True, default=_jsonable))
    return Path(path)


def write_npz(path, **arrays) -> Path:
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)
    return Path(path)


def write_table(df: pd.DataFrame, stem) -> tuple[Path, Path]:
    """Write ``df`` as ``stem.parquet`` and ``stem.csv`` atomically; attrs go to ``stem.json``."""
    stem = Path(stem)
    pq, csv = stem.with_suffix(".parquet"), stem.with_suffix(".csv")
    plain = pd.DataFrame(df)
    plain.attrs = {}
    with atomic_path(pq) as tmp:
        plain.to_parquet(tmp)
    with atomic_path(csv) as tmp:
        plain.to_csv(tmp, index=False)
    if df.attrs:
        write_json(stem.with_suffix(".json"), df.attrs)
    return pq, csv


def read_table(stem) -> pd.DataFrame:
    stem = Path(stem)
    df = pd.read_parquet(stem.with_suffix(".parquet"))
    meta = stem.with_suffix(".json")
    if meta.exists():
        df.attrs.update(json.loads(meta.read_text()))
    return df


def _jsonable(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if hasattr(o, "__dataclass_fields__"):
        import dataclasses
        return {"type": type(o).__name__, **dataclasses.asdict(o)}
    if isinstance(o, Path):
        return str(o)
    return repr(o)
