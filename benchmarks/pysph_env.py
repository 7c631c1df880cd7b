"""PySPH's environment for the benchmarks that run it beside tisph: a virtual environment in .pysph-venv/ of this
checkout (git-ignored), with PySPH 1.0b2 (the version of the committed results) and Cython, which PySPH needs
at run time to compile the code it generates.

    python benchmarks/pysph_env.py            # make .pysph-venv/ (about 5 minutes of two cores: PySPH compiles
                                              # its C++ extensions; needs g++ and network access to PyPI)
    python benchmarks/pysph_env.py --check    # say whether the environment is there and imports PySPH

Which sections use it: `benchmarks/throughput.py --sections pysph` (benchmarks/pysph_wcsph3d.py) and
`benchmarks/time_vs_error.py --parts pysph` (benchmarks/pysph_rod.py). Both take the environment's Python from
--pysph-python, else $PYSPH_PYTHON, else .pysph-venv/bin/python; where it is missing or has no PySPH, they skip
that section with one line saying how to get it and run the rest (benchmarks/_common.py: default_pysph_python,
pysph_missing).
"""
from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from pathlib import Path

from _common import PYSPH_VENV, default_pysph_python, pysph_missing, shown

PACKAGES = ("pysph==1.0b2", "cython")


def make(venv: Path = PYSPH_VENV, python: str = sys.executable) -> int:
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
    problem = pysph_missing(venv / "bin" / "python")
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
        problem = pysph_missing(default_pysph_python())
        print(problem or f"PySPH environment ready: {shown(default_pysph_python())}")
        return 1 if problem else 0
    return make(PYSPH_VENV, args.python)


if __name__ == "__main__":
    sys.exit(main())
