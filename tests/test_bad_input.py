"""Bad input on the command line: exit code 2, one line on stderr naming the parameter, nothing written."""
import json
import re
from pathlib import Path

import pytest

from launch import tisph
from tisph.params import InputError, parse_res

ROOT = Path(__file__).resolve().parents[1]

CASES = {  # name: (arguments after `python -m tisph run`, text the error line must contain)
    "negative-viscosity": (["couette", "--set", "Re=-1"], "'Re'"),
    # Lz = 1.5 < 2R: the parameter range of Lz ([2.5, 100]) triggers before the build's drop-size check
    "box-smaller-than-drop": (["shear_drop", "--set", "Lz=1.5"], "'Lz'"),
    "unknown-key": (["couette", "--set", "viscosity=1"], "'viscosity'"),
    "non-numeric": (["couette", "--set", "Re=abc"], "'Re'"),
    "assignment-without-value": (["couette", "--set", "Re"], "--set"),
    "unknown-scene": (["no_such_scene"], "'no_such_scene'"),
    "bad-dim": (["couette", "--dim", "4"], "--dim"),
    "non-integer-dim": (["couette", "--dim", "two"], "--dim"),
    "bad-arch": (["couette", "--arch", "tpu"], "--arch"),
    "bad-res": (["couette", "--res", "1"], "--res"),
    "zero-res": (["static_drop", "--res", "0"], "--res 0: allowed a number of particles per R in [2, 400]"),
    "non-numeric-res": (["static_drop", "--res", "abc"], "--res abc: allowed a number"),
    "nan-res": (["static_drop", "--res", "nan"], "--res nan"),
    # refused by the memory estimate before the lattice (8.2e9 particles) is built
    "res-400-3d-too-big": (["shear_drop", "--dim", "3", "--res", "400"], "needs about"),
    "periodic-box-too-short": (["couette", "--set", "Lx=0.2"], "'Lx'"),
    "unwritable-out": (["couette", "--out", "{file}/sub"], "--out"),
    "out-is-a-file": (["couette", "--out", "{file}"], "--out"),
}


def tisph_run(args, cwd, timeout=120):
    return tisph("run", *args, "--no-render", "--quiet", cwd=cwd, timeout=timeout)


@pytest.mark.parametrize("case", CASES)
def test_bad_input_exits_2_and_writes_nothing(tmp_path, case):
    args, needle = CASES[case]
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory\n")
    args = [a.format(file=blocker) for a in args]
    if "--out" not in args:
        args += ["--out", str(tmp_path / "out")]
    proc = tisph_run(args, tmp_path)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("error: ") and needle in lines[0], lines[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]  # no out/, no runs/ in the cwd
    assert blocker.read_text() == "not a directory\n"


def test_res_400_in_3d_is_refused_by_the_memory_estimate_without_building(tmp_path):
    """8.2e9 particles: the lattice alone would take ~200 GB of numpy. The estimate refuses it (a build would
    die with a MemoryError traceback), naming the estimate and the memory; tests/test_memory.py checks that
    prepare() refuses before build() is called."""
    proc = tisph_run(["shear_drop", "--dim", "3", "--res", "400", "--out", str(tmp_path / "out")], tmp_path)
    assert proc.returncode == 2, proc.stderr
    line = proc.stderr.strip()
    assert re.fullmatch(r"error: --res 400 in 3D needs about [\d.]+ TB \(8\.2e9 particles\) but [\d.]+ [kMGT]?B of "
                        r"memory is available: lower --res or the box size", line), line
    assert list(tmp_path.iterdir()) == []


def test_fractional_res_runs(tmp_path):
    """--res 12.5 (PySPH's rod case R/dx = 12.5): the 4R box holds 50 spacings, dx = 0.08; config.json keeps 12.5."""
    out = tmp_path / "out"
    proc = tisph_run(["static_drop", "--res", "12.5", "--max-steps", "2", "--out", str(out)], tmp_path)
    assert proc.returncode == 0, proc.stderr
    config = json.loads((out / "config.json").read_text())
    summary = json.loads((out / "summary.json").read_text())
    assert config["res"] == 12.5 and config["derived"]["dx"] == pytest.approx(0.08, rel=1e-12)
    assert summary["n_fluid"] == 50 * 50 and summary["steps"] == 2 and summary["status"] == "ok"


def test_parse_res_keeps_whole_numbers_int():
    """res 10 stays the int 10 (same dx = 1/10, printed as 10 in config.json, labels and file names)."""
    for raw in ("10", 10, 10.0, "1e1"):
        assert parse_res(raw) == 10 and type(parse_res(raw)) is int
    assert parse_res("12.5") == 12.5 and parse_res(2) == 2 and parse_res("400") == 400
    for bad in ("0", "-5", "1.99", "400.5", "abc", "", "nan", "inf", None, True, [10]):
        with pytest.raises(InputError, match=r"^--res .*: allowed a number of particles per R in \[2, 400\]$"):
            parse_res(bad, "R")
