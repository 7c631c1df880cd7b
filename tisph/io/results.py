"""Reading a run folder back: diagnostics.csv as arrays, and the config.json beside it."""
import csv
import json
from pathlib import Path

import numpy as np


def read_diagnostics(path) -> dict:
    """diagnostics.csv as {column: float array} (empty cells become NaN)."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]

    def number(text):
        try:
            return float(text)
        except ValueError:
            return np.nan

    return {name: np.array([number(r[i]) if i < len(r) else np.nan for r in body]) for i, name in enumerate(header)}


def run_config(csv_path) -> dict:
    """The run's config.json beside diagnostics.csv ({} when there is none or it does not parse)."""
    try:
        return json.loads((Path(csv_path).parent / "config.json").read_text())
    except (OSError, ValueError):
        return {}
