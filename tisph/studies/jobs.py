"""The shared job runner of the studies (validate, sweep) and the benchmarks: `python -m tisph` in a
subprocess on a given number of Taichi CPU threads, a wait with a timeout and signals, the last error line of
a finished process, and the provenance (commit, command line) every result file records (the commit lookup:
tisph/io/provenance.py)."""
from __future__ import annotations

import json
import os
import shlex
import signal
import subprocess
import sys
from pathlib import Path

from tisph.io.provenance import git_commit  # also imported from here (benchmarks/throughput.py)


def tisph_process(arguments: list, threads: int, **kwargs) -> subprocess.CompletedProcess:
    """`python -m tisph ARGUMENTS` in a subprocess on `threads` Taichi CPU threads, its output captured;
    kwargs go to subprocess.run."""
    env = dict(os.environ, TI_SKIP_VERSION_CHECK="ON", TI_CPU_MAX_NUM_THREADS=str(threads))
    return subprocess.run([sys.executable, "-m", "tisph", *arguments], env=env, capture_output=True, text=True,
                          **kwargs)


def last_line(proc: subprocess.CompletedProcess) -> str:
    """The last line a finished process wrote to stderr (its error message), else its exit code."""
    return (proc.stderr.strip().splitlines()[-1:] or [f"exit {proc.returncode}"])[0]


def recorded_run(out: Path) -> tuple[list, dict] | None:
    """The run in folder `out` as it recorded itself: its config.json command split into words, and its
    summary.json; None when either file is missing or unreadable (no finished run there)."""
    try:
        config = json.loads((out / "config.json").read_text())
        summary = json.loads((out / "summary.json").read_text())
    except (OSError, ValueError):
        return None
    return shlex.split(config.get("command", "")), summary


def wait(proc, timeout: float, grace: float, group: bool = False) -> tuple[int, bool]:
    """(exit code, timed out): SIGTERM at the timeout (group: SIGINT to the process group, as Ctrl-C sends it,
    for a sweep started in its own session), SIGKILL `grace` seconds later."""
    try:
        return proc.wait(timeout=max(timeout, 1.0)), False
    except subprocess.TimeoutExpired:
        if group:
            os.killpg(proc.pid, signal.SIGINT)
        else:
            proc.send_signal(signal.SIGTERM)
        try:
            return proc.wait(timeout=grace), True
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL) if group else proc.kill()
            return proc.wait(), True


def provenance(program: str) -> dict:
    """What a result file records of how it was made: the commit and the command line (`program` followed by
    this process's arguments), for validate and every benchmark."""
    return {"commit": git_commit(), "command": " ".join([program, *sys.argv[1:]])}
