"""Bad input: exit code 2 (4 for a checkpoint --resume cannot continue from: checkpoint.EXIT_CHECKPOINT, on
which `sweep` starts a case afresh), one line on stderr naming the parameter or option, and nothing written:
one table of cases (the command line, live files, resume folders), each run in a folder holding an earlier
run's files, which must stay byte for byte as they were (a fresh --out folder must not appear); the memory
estimate.

The table runs through the command line's entry point (cli.main) in this process: the same parsing, checks
and messages as `python -m tisph run`, without a Taichi import per case. SUBPROCESS_CASES run again as real
processes, for the exit code and stderr a shell sees."""
import contextlib
import io
import json
import os
import re
import shlex
from pathlib import Path

import numpy as np
import pytest

import tisph
from builders import EMPTY_RUNNER
from launch import tisph_run
from tisph import cli
from tisph.io import checkpoint
from tisph.io.provenance import git_commit
from tisph.model.params import InputError, parse_res

LIVE_FILES = {"malformed": "Ca = = 1\n", "unknown": "viscosity = 2\n", "structural": "res = 20\n",
              "range": "Ca = -1\n", "type": "Ca = 'high'\n"}
CONFIG = {"scene": "couette", "dim": 2, "res": 10, "t_end": 0.1, "arch": "cpu", "precision": "f64",
          "output_interval": 0.001, "parameters": {"Lz": 2.0}}
GOOD_CHECKPOINT = {"solver.x": np.zeros((7, 2)), "solver.v": np.zeros((7, 2)), "solver.t": 0.0, "solver.steps": 0,
                   "runner": EMPTY_RUNNER.to_json()}  # 7 particles: the wrong count

BAD_INPUTS = {  # name: (arguments; {EARLIER} is an earlier run directory, {TMP} the test's folder), needle
    "unknown-scene": (["no_such_scene"], "'no_such_scene'"),
    "unknown-preset": (["--preset", "fig99"], "'fig99'"),
    "unknown-key": (["couette", "--set", "viscosity=1"], "'viscosity'"),
    "float-wrong-type": (["couette", "--set", "Re=fast"], "'Re'"),
    "int-wrong-type": (["surfactant_diffusion", "--set", "mode=2.5"], "'mode'"),
    "bool-wrong-type": (["shear_drop", "--set", "half_y=maybe"], "'half_y'"),
    "choice-unknown": (["shear_drop", "--set", "curvature=exact"], "'curvature'"),
    "Ca-zero": (["shear_drop", "--set", "Ca=0"], "'Ca'"),
    "Ca-nan": (["shear_drop", "--set", "Ca=nan"], "'Ca'"),
    "Re-too-large": (["shear_drop", "--set", "Re=1e6"], "'Re'"),
    "Re-infinite": (["couette", "--set", "Re=inf"], "'Re'"),
    "viscosity-ratio-zero": (["shear_drop", "--set", "viscosity_ratio=0"], "'viscosity_ratio'"),
    "density-ratio-too-large": (["shear_drop", "--set", "density_ratio=1e5"], "'density_ratio'"),
    "dt-factor-too-large": (["couette", "--set", "dt_factor=3"], "'dt_factor'"),
    "cfl-factor-too-large": (["couette", "--set", "cfl_factor=9"], "'cfl_factor'"),
    "factor-product-too-large": (["couette", "--set", "dt_factor=1.5", "--set", "viscous_factor=3"],
                                 "'dt_factor' x 'viscous_factor' = 4.5: allowed at most 3"),
    "drop-larger-than-box": (["static_drop", "--res", "5", "--set", "box=3"], "'box'"),
    "half-y-needs-mirror": (["shear_drop", "--dim", "3", "--res", "4", "--set", "half_y=true", "--set",
                             "y_boundary=periodic"], "'half_y'"),
    "box-not-whole-spacings": (["shear_drop", "--set", "Lx=8.05"], "'Lx'"),
    "resolution-too-coarse": (["couette", "--res", "2"], "kernel"),
    "res-too-fine": (["couette", "--res", "1000"], "--res"),
    "dim-4": (["couette", "--dim", "4"], "--dim"),
    "t-end-negative": (["couette", "--t-end", "-1"], "--t-end"),
    "t-end-text": (["couette", "--t-end", "soon"], "--t-end"),
    "max-steps-zero": (["couette", "--max-steps", "0"], "--max-steps"),
    "frames-negative": (["couette", "--frames", "-1"], "--frames"),
    "output-interval-negative": (["couette", "--output-interval", "-0.1"], "--output-interval"),
    "output-interval-zero": (["couette", "--output-interval", "0"], "--output-interval 0.0: allowed a positive"),
    "output-interval-nan": (["couette", "--output-interval", "nan"], "--output-interval nan"),
    "half-y-in-2d": (["shear_drop", "--set", "half_y=true"], "'half_y' = true: allowed in 3D only"),
    "precision-f16": (["couette", "--precision", "f16"], "--precision"),
    "arch-unknown": (["couette", "--arch", "tpu"], "--arch"),
    "checkpoint-every-zero": (["couette", "--checkpoint-every", "0"], "--checkpoint-every"),
    "checkpoint-seconds-negative": (["couette", "--checkpoint-seconds", "-5"], "--checkpoint-seconds"),
    "out-under-a-file": (["couette", "--out", "{TMP}/a_file/sub"], "--out"),
    "out-is-a-file": (["couette", "--out", "{TMP}/a_file"], "--out"),
    "live-malformed": (["couette", "--live", "{TMP}/malformed.toml"], "live file"),
    "live-unknown-key": (["couette", "--live", "{TMP}/unknown.toml"], "'viscosity'"),
    "live-structural-key": (["couette", "--live", "{TMP}/structural.toml"], "'res'"),
    "live-out-of-range": (["shear_drop", "--live", "{TMP}/range.toml"], "'Ca'"),
    "live-wrong-type": (["shear_drop", "--live", "{TMP}/type.toml"], "'Ca'"),
    "live-directory-missing": (["couette", "--live", "{TMP}/missing/live.toml"], "--live"),
    "resume-not-a-run": (["--resume", "{TMP}/a_dir"], "config.json"),
    "resume-checkpoint-missing": (["--resume", "{EARLIER}"], "missing"),
    "resume-checkpoint-garbage": (["--resume", "{EARLIER}"], "corrupt"),
    "resume-checkpoint-truncated": (["--resume", "{EARLIER}"], "corrupt"),
    "resume-checkpoint-wrong-run": (["--resume", "{EARLIER}"], "particles"),
    "resume-with-structural-option": (["--resume", "{EARLIER}", "--set", "Re=2"], "--set"),
    # with a fresh --out folder: it must not be created
    "negative-viscosity": (["couette", "--set", "Re=-1", "--out", "{TMP}/fresh"], "'Re'"),
    # Lz = 1.5 < 2R: the parameter range of Lz ([2.5, 100]) triggers before the build's drop-size check
    "box-smaller-than-drop": (["shear_drop", "--set", "Lz=1.5", "--out", "{TMP}/fresh"], "'Lz'"),
    "assignment-without-value": (["couette", "--set", "Re", "--out", "{TMP}/fresh"], "--set"),
    "non-integer-dim": (["couette", "--dim", "two", "--out", "{TMP}/fresh"], "--dim"),
    "res-one": (["couette", "--res", "1", "--out", "{TMP}/fresh"], "--res"),
    "zero-res": (["static_drop", "--res", "0", "--out", "{TMP}/fresh"],
                 "--res 0: allowed a number of particles per R in [2, 400]"),
    "non-numeric-res": (["static_drop", "--res", "abc", "--out", "{TMP}/fresh"], "--res abc: allowed a number"),
    "nan-res": (["static_drop", "--res", "nan", "--out", "{TMP}/fresh"], "--res nan"),
    "periodic-box-too-short": (["couette", "--set", "Lx=0.2", "--out", "{TMP}/fresh"], "'Lx'"),
    "unknown-scene-fresh-out": (["no_such_scene", "--out", "{TMP}/fresh"], "'no_such_scene'"),
}


def earlier_run(folder: Path, case: str) -> Path:
    """A directory holding an earlier run's files (the checkpoint damaged as the case asks)."""
    folder.mkdir()
    (folder / "config.json").write_text(json.dumps(CONFIG))
    (folder / "diagnostics.csv").write_text("step,t\n0,0.0\n")
    (folder / "summary.json").write_text('{"status": "ok"}\n')
    if case != "resume-checkpoint-missing":
        checkpoint.save(folder / checkpoint.NAME, {"x": np.zeros((260, 2)), "v": np.zeros((260, 2)), "t": 0.0,
                                                   "steps": 0}, {}, EMPTY_RUNNER)
    path = folder / checkpoint.NAME
    if case == "resume-checkpoint-garbage":
        path.write_bytes(os.urandom(3000))
    elif case == "resume-checkpoint-truncated":
        path.write_bytes(path.read_bytes()[:-200])
    elif case == "resume-checkpoint-wrong-run":
        np.savez(path, **GOOD_CHECKPOINT)
    return folder


def files_of(folder: Path) -> dict:
    """Every path under folder (folders too: a created empty folder counts) with the bytes of each file."""
    return {str(p.relative_to(folder)): p.read_bytes() if p.is_file() else None for p in sorted(folder.rglob("*"))}


UNUSABLE_CHECKPOINT = ("resume-checkpoint-garbage", "resume-checkpoint-truncated", "resume-checkpoint-wrong-run")
SUBPROCESS_CASES = ("unknown-scene", "t-end-text", "resume-checkpoint-garbage", "live-out-of-range")


def cli_in_process(args, cwd: Path):
    """cli.main(["run", *args]) with cwd as the working folder: (exit code, stderr); argparse's errors exit
    through SystemExit, as they do in a process."""
    err = io.StringIO()
    with contextlib.chdir(cwd), contextlib.redirect_stderr(err):
        try:
            code = cli.main(["run", *args])
        except SystemExit as stop:
            code = stop.code
    return code, err.getvalue()


def run_bad_input(root: Path, case: str, subprocess: bool = False):
    """(exit code, stderr, files before, files after) of one case, in a folder of its own under root."""
    tmp = root / case
    tmp.mkdir()
    (tmp / "a_file").write_text("not a directory\n")
    (tmp / "a_dir").mkdir()
    for name, text in LIVE_FILES.items():
        (tmp / f"{name}.toml").write_text(text)
    earlier = earlier_run(tmp / "earlier", case)
    args = [a.format(TMP=tmp, EARLIER=earlier) for a in BAD_INPUTS[case][0]]
    if "--out" not in args and "--resume" not in args:
        args += ["--out", str(earlier)]
    before = files_of(tmp)
    if subprocess:
        proc = tisph_run(*args, "--quiet", cwd=tmp, timeout=300)
        code, stderr = proc.returncode, proc.stderr
    else:
        code, stderr = cli_in_process([*args, "--quiet"], tmp)
    return code, stderr, before, files_of(tmp)


def assert_refused(result, case):
    code, stderr, before, after = result
    needle = BAD_INPUTS[case][1]
    assert code == (checkpoint.EXIT_CHECKPOINT if case in UNUSABLE_CHECKPOINT else 2), stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert lines[0].startswith("error: ") and needle in lines[0], lines[0]
    assert after == before  # nothing written, nothing removed, the earlier run untouched


@pytest.mark.parametrize("case", BAD_INPUTS)
def test_bad_input_is_refused_with_one_line_and_leaves_output_intact(tmp_path, case):
    assert_refused(run_bad_input(tmp_path, case), case)


@pytest.mark.parametrize("case", SUBPROCESS_CASES)
def test_bad_input_in_a_process_is_refused_with_one_line(tmp_path, case):
    """The same cases as `python -m tisph run` processes: an argparse error, a scene, a resume, a live file."""
    assert_refused(run_bad_input(tmp_path, case, subprocess=True), case)


def test_res_400_in_3d_is_refused_by_the_memory_estimate_without_building(tmp_path):
    """8.2e9 particles: the lattice alone would take ~200 GB of numpy. The estimate refuses it (a build would
    die with a MemoryError traceback), naming the estimate and the memory; tests/test_memory.py checks that
    prepare() refuses before build() is called."""
    proc = tisph_run("shear_drop", "--dim", "3", "--res", "400", "--no-render", "--out", str(tmp_path / "out"),
                     cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    line = proc.stderr.strip()
    assert re.fullmatch(r"error: --res 400 in 3D needs about [\d.]+ TB \(8\.2e9 particles\) but [\d.]+ [kMGT]?B of "
                        r"memory is available: lower --res or the box size", line), line
    assert list(tmp_path.iterdir()) == []


def test_fractional_res_runs(tmp_path):
    """--res 12.5 (PySPH's rod case R/dx = 12.5): the 4R box holds 50 spacings, dx = 0.08; config.json keeps 12.5,
    and records the package's version and the git commit (tisph/io/provenance.py) beside the command."""
    out = tmp_path / "out"
    proc = tisph_run("static_drop", "--res", "12.5", "--max-steps", "2", "--no-render", "--quiet", "--out", str(out),
                     cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    config = json.loads((out / "config.json").read_text())
    summary = json.loads((out / "summary.json").read_text())
    assert config["res"] == 12.5 and config["derived"]["dx"] == pytest.approx(0.08, rel=1e-12)
    assert config["command"] == ("python -m tisph run static_drop --res 12.5 --max-steps 2 --no-render --quiet "
                                 f"--out {shlex.quote(str(out))}")  # as a user types it again
    assert config["version"] == tisph.__version__ and config["commit"] == git_commit()
    assert summary["n_fluid"] == 50 * 50 and summary["steps"] == 2 and summary["status"] == "ok"


def test_parse_res_keeps_whole_numbers_int():
    """res 10 stays the int 10 (same dx = 1/10, printed as 10 in config.json, labels and file names)."""
    for raw in ("10", 10, 10.0, "1e1"):
        assert parse_res(raw) == 10 and type(parse_res(raw)) is int
    assert parse_res("12.5") == 12.5 and parse_res(2) == 2 and parse_res("400") == 400
    for bad in ("0", "-5", "1.99", "400.5", "abc", "", "nan", "inf", None, True, [10]):
        with pytest.raises(InputError, match=r"^--res .*: allowed a number of particles per R in \[2, 400\]$"):
            parse_res(bad, "R")
