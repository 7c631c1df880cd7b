"""Where a result came from: the git commit of the checkout the package runs from. Every run's config.json
records it beside the package's version (tisph/app/run.py: config_record), every result file of the studies
and the benchmarks beside the command line (tisph/studies/jobs.py: provenance)."""
from __future__ import annotations

import subprocess
from pathlib import Path


def git_commit() -> str | None:
    """The short commit hash of the checkout holding this package, or None outside a git checkout (a
    non-editable install) or without git."""
    try:
        proc = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                              cwd=Path(__file__).resolve().parent)
    except OSError:
        return None
    return proc.stdout.strip() or None
