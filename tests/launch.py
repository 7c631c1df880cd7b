"""How the tests start tisph and other programs: `python -m tisph ...` in a subprocess (as a user runs it, from
any folder), cli.main in this process (for runs whose files the test compares bitwise, and for the bad-input
table), a script of the repository (demos, benchmarks) in a subprocess; and whether this is CI, where a
missing system package (Xvfb, a Vulkan driver) fails a test instead of skipping it."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
ENV = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""),
           TI_SKIP_VERSION_CHECK="ON", MPLBACKEND="Agg")


def on_ci() -> bool:
    """CI sets CI (.ci/run runs with CI=true): there every system package a test needs is installed."""
    return os.environ.get("CI", "").lower() not in ("", "0", "false")


def require(available: bool, missing: str):
    """Skip the test when `available` is false (a developer's machine without the package), fail it on CI."""
    if not available:
        if on_ci():
            pytest.fail(f"{missing} (on CI: .ci/run installs it)", pytrace=False)
        pytest.skip(missing)


def python(*args, cwd=ROOT, env=None, timeout=300, headless=False) -> subprocess.CompletedProcess:
    """`python ARGS` of this interpreter (a script path or -m/-c first), output captured as text; env replaces
    ENV; headless: no DISPLAY (a demo must not try a window)."""
    env = dict(ENV if env is None else env)
    if headless:
        env.pop("DISPLAY", None)
    return subprocess.run([sys.executable, *map(str, args)], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=timeout)


def tisph(*args, cwd=ROOT, timeout=300, wait=True, env=None):
    """`python -m tisph ARGS` (the subcommand first, e.g. "run"), output captured as text: the finished
    process, or with wait=False the running Popen; env replaces ENV (e.g. ENV plus a DISPLAY)."""
    if not wait:
        cmd = [sys.executable, "-m", "tisph", *map(str, args)]
        return subprocess.Popen(cmd, cwd=cwd, env=ENV if env is None else env, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
    return python("-m", "tisph", *args, cwd=cwd, env=env, timeout=timeout)


def tisph_run(*args, cwd, wait=True, timeout=300):
    """`python -m tisph run ARGS` from the folder cwd."""
    return tisph("run", *args, cwd=cwd, wait=wait, timeout=timeout)


def run_in_process(*args) -> int:
    """`python -m tisph run ARGS` through cli.main in this process; its exit code."""
    from tisph import cli

    return cli.main(["run", *map(str, args)])
