"""PySPH's environment for the benchmarks that run it beside tisph: a virtual environment in .pysph-venv/ of this
checkout (git-ignored), with PySPH 1.0b2 (the version of the committed results) and Cython, which PySPH needs
at run time to compile the code it generates.

    python benchmarks/pysph_env.py            # make .pysph-venv/ (about 5 minutes of two cores: PySPH compiles
                                              # its C++ extensions; needs g++ and network access to PyPI)
    python benchmarks/pysph_env.py --check    # say whether the environment is there and imports PySPH

Which sections use it: `benchmarks/throughput.py --sections pysph` (benchmarks/pysph_wcsph3d.py) and
`benchmarks/time_vs_error.py --parts pysph` (benchmarks/pysph_rod.py). Both take the environment's Python from
--pysph-python, else $PYSPH_PYTHON, else .pysph-venv/bin/python (default_python()); where it is missing or has
no PySPH, they skip that section with one line saying how to get it (missing()) and run the rest.
"""
from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
VENV = ROOT / ".pysph-venv"
PACKAGES = ("pysph==1.0b2", "cython")
HOW = "python benchmarks/pysph_env.py"  # the command that makes it (from the repository root)


def default_python() -> str:
    """The PySPH environment's Python: $PYSPH_PYTHON, else .pysph-venv/bin/python of this checkout."""
    return os.environ.get("PYSPH_PYTHON") or str(VENV / "bin" / "python")


def shown(path) -> str:
    """A path as a result file records it: relative to the repository when inside it, else as given (a bare
    command name, found on PATH, as it is)."""
    if os.sep not in str(path):
        return str(path)
    try:
        return str(Path(path).absolute().relative_to(ROOT))
    except ValueError:
        return str(path)


def missing(python) -> str | None:
    """None when `python` runs and imports pysph; else one line: what is missing, and how to get it."""
    how = f"make it with `{HOW}` (about 5 minutes), or give --pysph-python PATH (or PYSPH_PYTHON)"
    where = shutil.which(str(python)) if os.sep not in str(python) else str(python)
    if not where or not os.path.isfile(where) or not os.access(where, os.X_OK):
        return f"no PySPH environment: {shown(python)} does not exist; {how}"
    try:
        proc = subprocess.run([where, "-c", "import pysph"], capture_output=True, text=True, timeout=120)
    except (OSError, subprocess.TimeoutExpired) as err:
        return f"{shown(python)} does not run ({type(err).__name__}); {how}"
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or [f"exit {proc.returncode}"])[-1]
        return f"{shown(python)} cannot import pysph ({last}); {how}"
    return None


def make(venv: Path = VENV, python: str = sys.executable) -> int:
    """Create the virtual environment `venv` with `python` and install PACKAGES into it; the exit code."""
    if shutil.which("g++") is None:
        print("error: PySPH compiles C++ extensions and needs g++ (e.g. apt-get install g++)", file=sys.stderr)
        return 1
    steps = ([python, "-m", "venv", str(venv)],
             [str(venv / "bin" / "python"), "-m", "pip", "install", "--upgrade", "pip", "setuptools", "wheel"],
             [str(venv / "bin" / "python"), "-m", "pip", "install", *PACKAGES])
    for cmd in steps:
        print("+ " + " ".join(cmd), flush=True)
        if subprocess.run(cmd).returncode != 0:
            print(f"error: `{' '.join(cmd)}` failed; remove {shown(venv)}/ and try again", file=sys.stderr)
            return 1
    problem = missing(venv / "bin" / "python")
    if problem:
        print(f"error: {problem}", file=sys.stderr)
        return 1
    print(f"PySPH environment ready: {shown(venv / 'bin' / 'python')}")
    return 0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--check", action="store_true", help="only say whether the environment is usable")
    p.add_argument("--python", default=sys.executable, help="the Python the environment is made from "
                                                            "(default: this one)")
    args = p.parse_args(argv)
    if args.check:
        problem = missing(default_python())
        print(problem or f"PySPH environment ready: {shown(default_python())}")
        return 1 if problem else 0
    return make(VENV, args.python)


if __name__ == "__main__":
    sys.exit(main())
