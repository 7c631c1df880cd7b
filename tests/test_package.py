"""The package as users meet it (pyproject.toml): `--version` through cli.main, `python -m tisph` and the
`tisph` console script (the script exits with main()'s return code: 2 for bad input, 3 for a numerical
failure); the version's one source (tisph/_version.py) and an `import tisph` free of Taichi; requires-python
admitting exactly the CPython versions taichi 1.7.4 has wheels for (3.11-3.13). That every run's config.json
records the version and the commit: tests/test_bad_input.py::test_fractional_res_runs, and that a resumed run
keeps them: tests/test_checkpoint.py::test_resume_keeps_the_original_version_and_commit."""
import contextlib
import importlib.metadata
import io
import shutil
import sys
import tomllib
from pathlib import Path

import pytest

import tisph
from launch import ROOT, python
from launch import tisph as tisph_process
from tisph import cli

PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
TAICHI_WHEELS = ("3.11", "3.12", "3.13")  # taichi 1.7.4's CPython wheels on Linux


def console_script() -> str | None:
    """The `tisph` console script of this interpreter's environment (beside sys.executable), else the one on
    PATH; None when the package is not installed with its scripts."""
    return shutil.which("tisph", path=str(Path(sys.executable).parent)) or shutil.which("tisph")


def test_version_through_main():
    out = io.StringIO()
    with contextlib.redirect_stdout(out), pytest.raises(SystemExit) as exit_:
        cli.main(["--version"])
    assert exit_.value.code in (0, None) and out.getvalue() == f"tisph {tisph.__version__}\n"


def test_python_m_tisph_version():
    proc = tisph_process("--version")
    assert proc.returncode == 0 and proc.stdout == f"tisph {tisph.__version__}\n", proc.stderr


def test_console_script_version_and_exit_codes(tmp_path):
    script = console_script()
    if script is None:
        pytest.skip("no tisph console script (pip install -e . installs it)")
    proc = python(script, "--version", cwd=tmp_path)  # this interpreter: the script's own shebang may differ
    assert proc.returncode == 0 and proc.stdout == f"tisph {tisph.__version__}\n", proc.stderr
    proc = python(script, "run", "shear_drop", "--res", "0", "--out", tmp_path / "out", cwd=tmp_path)
    assert proc.returncode == 2 and proc.stderr.strip().endswith("error: --res 0: allowed a number of particles "
                                                                 "per R in [2, 400]"), proc.stderr
    assert list(tmp_path.iterdir()) == []
    # the wrapper exits with whatever main() returns: 3 (a numerical failure) too
    proc = python("-c", "import runpy, sys, tisph.cli; tisph.cli.main = lambda: 3; "
                        f"sys.argv = [{script!r}]; runpy.run_path({script!r}, run_name='__main__')", cwd=tmp_path)
    assert proc.returncode == 3, proc.stderr


def test_console_script_entry_point():
    assert PYPROJECT["project"]["scripts"] == {"tisph": "tisph.cli:main"}
    try:
        scripts = importlib.metadata.distribution("tisph").entry_points.select(group="console_scripts")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("tisph is not installed (pip install -e .)")
    assert {e.name: e.value for e in scripts} == {"tisph": "tisph.cli:main"}


def test_one_version_source_and_import_without_taichi():
    project = PYPROJECT["project"]
    assert "version" not in project and project["dynamic"] == ["version"]
    assert PYPROJECT["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "tisph._version.__version__"}
    proc = python("-c", "import sys, tisph; print(tisph.__version__, 'taichi' in sys.modules)")
    assert proc.stdout.split() == [tisph.__version__, "False"], proc.stderr
    try:
        installed = importlib.metadata.version("tisph")
    except importlib.metadata.PackageNotFoundError:
        return
    assert installed == tisph.__version__, "the installed metadata is stale: pip install -e ."


def test_requires_python_is_taichis_wheels():
    specifiers = pytest.importorskip("packaging.specifiers")
    allowed = specifiers.SpecifierSet(PYPROJECT["project"]["requires-python"])
    for minor in range(8, 16):
        version = f"3.{minor}"
        assert (f"{version}.0" in allowed) == (version in TAICHI_WHEELS), version
        assert (f"{version}.9" in allowed) == (version in TAICHI_WHEELS), version
    classifiers = PYPROJECT["project"]["classifiers"]
    listed = tuple(c.rsplit(" ", 1)[1] for c in classifiers if c.startswith("Programming Language :: Python :: 3."))
    assert listed == TAICHI_WHEELS
    assert f"{sys.version_info.major}.{sys.version_info.minor}" in TAICHI_WHEELS  # the interpreter running this


def test_license():
    assert PYPROJECT["project"]["license"] == "MIT" and PYPROJECT["project"]["license-files"] == ["LICENSE"]
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("MIT License") and "Copyright (c) 2026 the tisph developers" in text
    assert not any(c.startswith("License ::") for c in PYPROJECT["project"]["classifiers"])  # PEP 639: not both
