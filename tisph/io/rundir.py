"""Run directory: config/summary JSON, diagnostics CSV, state files. Every file is written atomically
(temporary file in the same directory, then rename), so a killed run never leaves a half-written file."""
from __future__ import annotations

import csv
import io
import json
import os
import tempfile
from pathlib import Path

import numpy as np

from tisph.model.params import InputError


def check_writable(out: Path):
    """Fail early (exit 2) if the output directory cannot be created or written; creates nothing."""
    probe = Path(out).resolve()
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir() or not os.access(probe, os.W_OK | os.X_OK):
        raise InputError(f"--out {out}: '{probe}' is not a writable directory")
    if Path(out).exists() and not Path(out).is_dir():
        raise InputError(f"--out {out}: exists and is not a directory")


def atomic_write(path: Path, data: bytes | str):
    path = Path(path)
    raw = data.encode() if isinstance(data, str) else data
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(raw)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def json_safe(data):
    """Plain JSON types: numpy values converted, inf/nan (not valid JSON) written as strings."""
    if isinstance(data, dict):
        return {str(k): json_safe(v) for k, v in data.items()}
    if isinstance(data, (list, tuple, np.ndarray)):
        return [json_safe(v) for v in data]
    if isinstance(data, (np.floating, np.integer, np.bool_)):
        data = data.item()
    if isinstance(data, float) and not np.isfinite(data):
        return str(data)
    if data is None or isinstance(data, (bool, int, float, str)):
        return data
    return str(data)


def write_json(path: Path, data: dict):
    atomic_write(path, json.dumps(json_safe(data), indent=2, allow_nan=False) + "\n")


class DiagnosticsCSV:
    """diagnostics.csv: a header row, then one row per output interval; rewritten atomically each row."""

    def __init__(self, path: Path):
        self.path, self.rows, self.header = Path(path), [], None

    def append(self, row: dict):
        if self.header is None:
            self.header = list(row)
        self.rows.append([row.get(k, "") for k in self.header])
        self.write()

    def restore(self, history: list):
        """Start over from these rows (a resumed run: rows written after its checkpoint are dropped)."""
        self.header, self.rows = None, []
        for row in history[:-1]:
            self.header = self.header or list(row)
            self.rows.append([row.get(k, "") for k in self.header])
        if history:
            self.append(history[-1])

    def write(self):
        buf = io.StringIO()
        writer = csv.writer(buf)
        writer.writerow(self.header)
        writer.writerows(self.rows)
        atomic_write(self.path, buf.getvalue())


def save_state(path: Path, snapshot: dict):
    buf = io.BytesIO()
    np.savez_compressed(buf, **{k: np.asarray(v) for k, v in snapshot.items()})
    atomic_write(path, buf.getvalue())
