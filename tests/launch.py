"""The command line as the tests run it: `python -m tisph ...` in a subprocess (as a user runs it, from any
folder), or cli.main in this process (for runs whose files the test compares bitwise)."""
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ENV = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""),
           TI_SKIP_VERSION_CHECK="ON", MPLBACKEND="Agg")


def tisph(*args, cwd=ROOT, timeout=300, wait=True, env=None):
    """`python -m tisph ARGS` (the subcommand first, e.g. "run"), output captured as text: the finished
    process, or with wait=False the running Popen; env replaces ENV (e.g. ENV plus a DISPLAY)."""
    cmd = [sys.executable, "-m", "tisph", *map(str, args)]
    env = ENV if env is None else env
    if not wait:
        return subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    return subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)


def run_in_process(*args) -> int:
    """`python -m tisph run ARGS` through cli.main in this process; its exit code."""
    from tisph import cli

    return cli.main(["run", *map(str, args)])
