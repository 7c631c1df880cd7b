"""`python -m tisph sweep`: every kind of bad spec is one line and exit 2 with nothing written; a tiny real
sweep on the local pool makes its case folders, table and map, a second call reruns nothing, an interrupted
case resumes from its checkpoint and a half-written one starts afresh; a failing case is recorded and the
sweep goes on; on a Dask cluster that loses a worker mid-case every case is in the table once, ok."""
import contextlib
import csv
import io
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from builders import EMPTY_RUNNER
from launch import ROOT, tisph
from pictures import not_blank
from tisph import scenes
from tisph.analysis import regime
from tisph.cli import main
from tisph.io import checkpoint
from tisph.model.params import InputError
from tisph.studies import sweep as sweep_module

# clean drop (no surfactant kernels to compile), 2D, R/dx = 5: ~4 s a case on one thread, mostly compiling
TINY = """scene = "shear_drop"
dim = 2
res = 5
t_end = {t_end}
[derive]
viscosity_ratio = "Re"
[axes]
Ca = [0.2, 0.4]
Re = [0.5, 1]
"""
NAMES = ["Ca=0.2,Re=0.5", "Ca=0.2,Re=1", "Ca=0.4,Re=0.5", "Ca=0.4,Re=1"]


def write(tmp_path, text, name="spec.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def cli(*args, timeout=300):
    return tisph("sweep", *args, timeout=timeout)


BASE = 'scene = "shear_drop"\nres = 5\nt_end = 0.05\n'
BAD_SPECS = [
    ("unknown-key", BASE + "foo = 1\n[axes]\nCa = [0.2]\n", "unknown key 'foo': allowed preset, scene, dim"),
    ("not-toml", BASE + "[axes\n", "not valid TOML"),
    ("preset-and-scene", BASE + 'preset = "fig2-clean"\n[axes]\nCa = [0.2]\n', "exactly one of 'preset'"),
    ("unknown-preset", 'preset = "nope"\n[axes]\nCa = [0.2]\n', "preset = 'nope': allowed one of fig2-clean"),
    ("unknown-axis", BASE + "[axes]\nCx = [0.2]\n", "axes.Cx: unknown parameter: scene shear_drop takes Ca"),
    ("unknown-set", BASE + "[set]\nFoo = 1\n[axes]\nCa = [0.2]\n", "set.Foo: unknown parameter"),
    ("set-list", BASE + "[set]\nRe = [1, 2]\n[axes]\nCa = [0.2]\n", "set.Re = [1, 2]: allowed a single value"),
    ("no-axes", BASE, "no [axes]"),
    ("empty-axes", BASE + "[axes]\n", "axes: empty"),
    ("empty-axis", BASE + "[axes]\nCa = []\n", "axes.Ca = []: allowed a non-empty list of values"),
    ("empty-second-table", BASE + "[[axes]]\nCa = [0.2]\n[[axes]]\n", "axes[1]: empty"),
    ("axis-out-of-range", BASE + "[axes]\nCa = [0.2, 9]\n",
     "axes.Ca = 9: parameter 'Ca' = 9 is invalid: allowed a number in [0.01, 5]"),
    ("bad-dim", BASE + "dim = 4\n[axes]\nCa = [0.2]\n", "dim = 4: allowed 2 or 3"),
    ("bad-res", 'scene = "shear_drop"\nres = 1\n[axes]\nCa = [0.2]\n', "res = 1: allowed a number of particles "
     "per R in [2, 400]"),
    ("bad-t_end", 'scene = "shear_drop"\nt_end = -1\n[axes]\nCa = [0.2]\n', "t_end = -1: allowed a positive"),
    ("axis-in-set", BASE + "[set]\nCa = 0.3\n[axes]\nCa = [0.2]\n", "axes.Ca: also in [set]"),
    ("axis-derived", BASE + '[derive]\nCa = "Re"\n[axes]\nCa = [0.2]\n', "axes.Ca: also in [derive]"),
    ("derive-syntax", BASE + '[derive]\nRe = "1 +"\n[axes]\nCa = [0.2]\n', "derive.Re = '1 +': not an expression"),
    ("derive-call", BASE + '[derive]\nRe = "__import__(\'os\')"\n[axes]\nCa = [0.2]\n', "'Call' is not allowed"),
    ("derive-name", BASE + '[derive]\nRe = "2 * Cb"\n[axes]\nCa = [0.2]\n', "'Cb' is not a parameter it may use"),
    ("derive-range", BASE + '[derive]\nRe = "1000 * Ca"\n[axes]\nCa = [0.2]\n',
     "case Ca=0.2: derive.Re = 200.0: parameter 'Re' = 200.0 is invalid: allowed a number in [0.01, 100]"),
    ("derive-zero", BASE + '[set]\ngamma0 = 1\n[derive]\nalpha_hat_ratio = "1 / (1 - beta * gamma0)"\n'
     "[axes]\nbeta = [0.5, 1]\n", "case beta=1: derive.alpha_hat_ratio = '1 / (1 - beta * gamma0)': float division"),
    ("inconsistent-case", BASE + "[set]\ngamma0 = 1\n[axes]\nbeta = [0.3333333333333333, 0.1]\n",
     "case beta=0.1: parameters 'alpha_hat_ratio' = 1.5 and 'beta' = 0.1 are inconsistent"),
    ("box-resolution", BASE + "[axes]\nLx = [8, 8.1]\n", "case Lx=8.1: parameter 'Lx' = 8.1 is not a whole number"),
    ("bad-arch", BASE + 'arch = "tpu"\n[axes]\nCa = [0.2]\n', "case Ca=0.2: --arch tpu: allowed one of cpu"),
    ("vulkan-f64", BASE + 'arch = "vulkan"\nprecision = "f64"\n[axes]\nCa = [0.2]\n',
     "--arch vulkan --precision f64: not supported"),
    ("arch-not-a-name", BASE + "arch = 1\n[axes]\nCa = [0.2]\n", "arch = 1: allowed a name"),
]


def refuse_memory(*args, **kwargs):
    raise InputError("--res 5 in 2D needs about 9 GiB but 1 GiB of memory is free (the test's refusal)")


@pytest.fixture
def client_builds_nothing(monkeypatch):
    """The machine that launches a sweep builds no particle and checks no memory: here both raise."""
    def build(self, *args):
        raise AssertionError(f"{self.name}.build called on the sweep's client")

    monkeypatch.setattr("tisph.app.run.check_memory", refuse_memory)
    for scene in scenes.SCENES.values():
        monkeypatch.setattr(type(scene), "build", build)


@pytest.mark.parametrize("text,message", [s[1:] for s in BAD_SPECS], ids=[s[0] for s in BAD_SPECS])
def test_bad_spec_is_one_line_and_writes_nothing(tmp_path, capsys, client_builds_nothing, text, message):
    """Every bad value is found without a build or the memory check (the fixture makes both raise)."""
    out = tmp_path / "out"
    assert main(["sweep", str(write(tmp_path, text)), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and message in err[0], err
    assert not out.exists()


def test_bad_options_and_missing_spec(tmp_path, capsys):
    spec = write(tmp_path, BASE + "[axes]\nCa = [0.2]\n")
    for args, message in ((["--workers", "0"], "--workers 0: allowed"), (["--threads-per-case", "0"], "allowed"),
                          (["--checkpoint-seconds", "0"], "--checkpoint-seconds 0"),
                          (["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "--workers is for the local"),
                          (["--map-only"], "has no cases/ folder")):
        assert main(["sweep", str(spec), "--out", str(tmp_path / "out"), *args]) == 2
        assert message in capsys.readouterr().err
    assert main(["sweep", str(tmp_path / "none.toml"), "--out", str(tmp_path / "out")]) == 2
    assert "no such file" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_scheduler_without_dask_names_the_extra(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "dask", None)
    monkeypatch.setitem(sys.modules, "dask.distributed", None)
    spec = write(tmp_path, BASE + "[axes]\nCa = [0.2]\n")
    assert main(["sweep", str(spec), "--out", str(tmp_path / "out"), "--scheduler", "tcp://127.0.0.1:1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "pip install -e '.[cluster]'" in err[0]
    assert not (tmp_path / "out").exists()


def test_arch_and_precision_reach_every_case(tmp_path):
    spec = write(tmp_path, BASE + 'arch = "cpu"\nprecision = "f32"\n[axes]\nCa = [0.2, 0.3]\n')
    plan = sweep_module.load(spec, tmp_path / "out")
    for case in plan.cases:
        i = case.arguments.index("--arch")
        assert case.arguments[i:i + 4] == ("--arch", "cpu", "--precision", "f32")
    for case in sweep_module.load(spec, tmp_path / "out", {"arch": "vulkan"}).cases:  # --arch replaces the spec's
        i = case.arguments.index("--arch")
        assert case.arguments[i:i + 4] == ("--arch", "vulkan", "--precision", "f32")
    assert sweep_module.default_out(spec, None, None, "cpu") == Path("runs/sweep-spec-cpu")


def test_command_line_res_and_t_end_replace_the_spec(tmp_path, capsys):
    spec = write(tmp_path, BASE + "[axes]\nCa = [0.2, 0.3]\n")
    plan = sweep_module.load(spec, tmp_path / "out", {"res": 7.5, "t_end": 2.0})
    for case in plan.cases:
        i = case.arguments.index("--res")
        assert case.arguments[i:i + 4] == ("--res", "7.5", "--t-end", "2.0")
    assert sweep_module.default_out(spec, 15.0, None) == Path("runs/sweep-spec-res15")
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out), "--res", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "res = 1.0: allowed a number of particles per R in [2, 400]" in err[0], err
    assert not out.exists()


def test_union_of_axis_tables_without_duplicates(tmp_path):
    """[[axes]]: a Ca line at Re = 1 and a Re line at Ca = 0.4 share the case Ca = 0.4, Re = 1 (listed once);
    derived values and the preset's come through to the run arguments."""
    spec = write(tmp_path, 'preset = "fig4-clean"\nres = 5\nt_end = 0.05\n[derive]\nviscosity_ratio = "2 * Re"\n'
                           "[[axes]]\nCa = [0.2, 0.4]\nRe = [1]\n[[axes]]\nRe = [0.5, 1.0]\nCa = [0.4]\n")
    plan = sweep_module.load(spec, tmp_path / "out")
    assert [c.name for c in plan.cases] == ["Ca=0.2,Re=1", "Ca=0.4,Re=1", "Ca=0.4,Re=0.5"]
    case = plan.cases[2]
    assert case.parameters["viscosity_ratio"] == 1.0 and case.parameters["Lx"] == 18.0  # derived; the preset's
    assert case.arguments[:3] == ("run", "--preset", "fig4-clean") and "viscosity_ratio=1.0" in case.arguments
    assert not (tmp_path / "out").exists()


def mtimes(out: Path) -> dict:
    return {name: (out / "cases" / name / "summary.json").stat().st_mtime_ns for name in NAMES}


@pytest.mark.slow
def test_local_sweep_skips_finished_and_resumes(tmp_path):
    out = tmp_path / "out"
    spec = write(tmp_path, TINY.format(t_end=0.05))
    proc = cli(spec, "--out", out, "--workers", 2)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert sorted(p.name for p in (out / "cases").iterdir()) == NAMES
    with open(out / "sweep.csv") as f:
        table = list(csv.DictReader(f))
    assert [r["dir"] for r in table] == [f"cases/{n}" for n in NAMES]
    assert all(r["status"] == "ok" and r["exit_code"] == "0" and float(r["wall_s"]) > 0 for r in table)
    record = json.loads((out / "sweep.json").read_text())
    assert record["axes"] == ["Ca", "Re"] and len(record["rows"]) == 4 and record["commit"] is not None
    assert all(r["D"] is not None for r in record["rows"])
    assert not_blank(out / "map.png")
    assert any(line.split()[:3] == ["Ca", "Re", "status"] for line in proc.stdout.splitlines())  # the table
    config = json.loads((out / "cases" / "Ca=0.4,Re=0.5" / "config.json").read_text())
    assert config["parameters"]["viscosity_ratio"] == 0.5 and config["parameters"]["Ca"] == 0.4  # derived
    for name in NAMES:  # ordinary run directories, made by `python -m tisph run`
        assert {"case.json", "config.json", "summary.json", "diagnostics.csv", "checkpoint.npz"} <= {
            p.name for p in (out / "cases" / name).iterdir()}

    before = mtimes(out)
    again = cli(spec, "--out", out, "--workers", 2)
    assert again.returncode == 0 and mtimes(out) == before  # nothing reran

    # interrupted: no summary, a checkpoint (the run's last); half-written: no summary, no checkpoint, leftovers
    resumed, fresh = out / "cases" / NAMES[0], out / "cases" / NAMES[3]
    (resumed / "summary.json").unlink()
    (fresh / "summary.json").unlink()
    (fresh / "checkpoint.npz").unlink()
    (fresh / "leftover.txt").write_text("half-written")
    third = cli(spec, "--out", out, "--workers", 2)
    assert third.returncode == 0, third.stderr[-2000:]
    after = mtimes(out)
    assert after[NAMES[1]] == before[NAMES[1]] and after[NAMES[2]] == before[NAMES[2]]
    summary = json.loads((resumed / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["sessions"] == 2  # continued from its checkpoint
    assert any("--resume" in c for c in json.loads((resumed / "config.json").read_text())["resumed"])
    assert "sessions" not in json.loads((fresh / "summary.json").read_text()) and not (fresh / "leftover.txt").exists()

    redraw = cli(spec, "--out", out, "--map-only")
    assert redraw.returncode == 0 and mtimes(out) == after and "4 ok" in redraw.stdout

    changed = cli(write(tmp_path, TINY.format(t_end=0.06)), "--out", out)
    err = changed.stderr.strip().splitlines()
    assert changed.returncode == 2 and len(err) == 1 and "made for another case" in err[0], changed.stderr
    assert mtimes(out) == after


def test_failed_and_crashed_cases_are_recorded(tmp_path, monkeypatch, capsys):
    """A blow-up (exit 3, status failed) and a crash (exit 1, no summary) are rows of the table; the other
    cases still run; the sweep exits 1 for the crash. (Runs replaced by a stand-in writing summary.json.)"""
    def fake(arguments, threads, **kwargs):
        folder = Path(arguments[arguments.index("--out") + 1])
        ca = folder.name.split(",")[0]
        if ca == "Ca=0.4" and folder.name.endswith("Re=1"):
            return subprocess.CompletedProcess(arguments, 1, "", "Traceback\nRuntimeError: boom\n")
        failed = ca == "Ca=0.4"
        summary = {"status": "failed" if failed else "ok", "wall_s": 1.5, "D": None if failed else 0.1,
                   "regime": None if failed else "steady"}
        if failed:
            summary["failure"] = "density error 0.2 above the bound"
        (folder / "summary.json").write_text(json.dumps(summary))
        return subprocess.CompletedProcess(arguments, 3 if failed else 0, "", "")

    monkeypatch.setattr(sweep_module, "tisph_process", fake)
    out = tmp_path / "out"
    assert sweep_module.sweep(write(tmp_path, TINY.format(t_end=0.05)), out, workers=2) == 1
    rows = {r["case"]: r for r in json.loads((out / "sweep.json").read_text())["rows"]}
    assert [rows[n]["status"] for n in NAMES] == ["ok", "ok", "failed", "error"]
    assert [rows[n]["exit_code"] for n in NAMES] == [0, 0, 3, 1]
    assert rows[NAMES[3]]["message"] == "RuntimeError: boom" and "density error" in rows[NAMES[2]]["message"]
    assert [sweep_module.regime(rows[n]) for n in NAMES] == ["steady", "steady", "failed", "unknown"]
    assert (out / "map.png").exists() and "not finished: Ca=0.4,Re=1" in capsys.readouterr().err


def test_single_axis_map_and_categories(tmp_path):
    """One axis is drawn along x; a non-numeric axis as categories; log x beyond a 10x span."""
    assert sweep_module.positions([1.0, 10.0, 100.0]) == ([1.0, 10.0, 100.0], True, None)
    assert sweep_module.positions([0.2, 0.4]) == ([0.2, 0.4], False, None)
    assert sweep_module.positions(["quintic", "wendland2", "quintic"]) == ([0, 1, 0], False,
                                                                         ["quintic", "wendland2"])
    plan = sweep_module.load(write(tmp_path, BASE + "[axes]\nCa = [0.1, 0.2, 2]\n"), tmp_path / "out")
    rows = [sweep_module.case_row(c, tmp_path / "out" / "cases" / c.name) for c in plan.cases]
    assert [r["status"] for r in rows] == ["not run"] * 3
    sweep_module.draw_map(plan, rows, tmp_path / "map.png")
    assert not_blank(tmp_path / "map.png")


def test_map_only_and_the_spec_check_build_nothing_and_leave_memory_to_the_run(tmp_path, client_builds_nothing):
    """A spec whose every case the memory check of this machine would refuse (and whose build raises) still
    loads, and --map-only still draws its map: the client checks values, the run checks memory where it runs."""
    spec = write(tmp_path, TINY.format(t_end=0.05))
    out = tmp_path / "out"
    plan = sweep_module.load(spec, out)
    assert [c.name for c in plan.cases] == NAMES and plan.cases[0].parameters["viscosity_ratio"] == 0.5
    for case in plan.cases:  # finished case folders, as a cluster left them
        folder = out / "cases" / case.name
        folder.mkdir(parents=True)
        (folder / "case.json").write_text(json.dumps({"case": case.name, **sweep_module.identity(case),
                                                      "exit_code": 0}))
        (folder / "summary.json").write_text(json.dumps({"status": "ok", "regime": "breakup", "D": 0.5}))
    assert sweep_module.sweep(spec, out, map_only=True) == 0
    rows = json.loads((out / "sweep.json").read_text())["rows"]
    assert [r["regime"] for r in rows] == ["breakup"] * 4 and not_blank(out / "map.png")


CHECK_BUILD_CASES = [  # scene, dim, res, values: what scene.build refuses, with the same message
    ("shear_drop", 2, 10, {"Lx": 8.05}),
    ("shear_drop", 2, 4, {"Lx": 2.5, "h_factor": 2.0}),
    ("shear_drop", 3, 4, {"half_y": True, "y_boundary": "periodic"}),
    ("shear_drop", 2, 4, {"half_y": True}),
    ("shear_drop", 2, 10, {"gamma0": 1.0, "beta": 0.1}),
    ("shear_drop", 2, 10, {"gamma0": 1.0, "isotherm": "langmuir", "gamma_inf": 1.0}),
    ("shear_drop", 2, 10, {"gamma0": 1.0, "soluble_in": "bulk", "gamma_inf": 1.0, "isotherm": "langmuir"}),
    ("couette", 2, 10, {"Lx": 0.2}),
    ("couette", 2, 10, {"Lz": 4.05}),
    ("static_drop", 2, 5, {"box": 3.0}),
    ("static_drop", 2, 10, {"box": 4.05}),
    ("oscillating_drop", 2, 5, {"box": 3.0}),
    ("surfactant_diffusion", 2, 10, {"box": 4.05}),
    ("soluble_drop", 2, 10, {"bulk_mode": 0.5, "soluble_in": "bulk"}),
    ("soluble_drop", 2, 10, {"gamma0": 1.0, "gamma_inf": 1.0}),
]


@pytest.mark.parametrize("name,dim,res,given", CHECK_BUILD_CASES)
def test_scene_check_refuses_what_build_refuses(name, dim, res, given):
    """Scene.check (what the sweep's client runs: no particles) refuses each of build's refusals, with the
    message build gives."""
    scene = scenes.SCENES[name]
    try:
        values = scene.resolve(given)
    except InputError as err:
        pytest.fail(f"not a build-time refusal: {err}")
    with pytest.raises(InputError) as built:
        scene.build(values, dim, res)
    with pytest.raises(InputError) as checked:
        scene.check(values, dim, res)
    assert str(checked.value) == str(built.value)


@pytest.mark.parametrize("name", sorted(scenes.SCENES))
def test_scene_check_passes_what_build_builds(name):
    scene = scenes.SCENES[name]
    values = scene.resolve({})
    scene.build(values, 2, scene.default_res)
    scene.check(values, 2, scene.default_res)


def in_process(calls):
    """A stand-in for validate.tisph_process running `python -m tisph ARGS` through cli.main in this process
    (so that a patch of the run's memory check applies); records each call's arguments."""
    def run(arguments, threads, **kwargs):
        calls.append(list(arguments))
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            code = main([str(a) for a in arguments])
        return subprocess.CompletedProcess(arguments, code, "", err.getvalue())
    return run


def interrupted_case(tmp_path, damage=None):
    """A case folder as a killed run leaves it: case.json, config.json, diagnostics.csv and checkpoint.npz
    (damaged as asked), no summary.json."""
    case = sweep_module.load(write(tmp_path, TINY.format(t_end=0.05)), tmp_path / "out").cases[0]
    folder = tmp_path / "out" / "cases" / case.name
    folder.mkdir(parents=True)
    (folder / "case.json").write_text(json.dumps({"case": case.name, "axes": case.axes,
                                                  **sweep_module.identity(case)}))
    (folder / "config.json").write_text(json.dumps({
        "scene": "shear_drop", "dim": 2, "res": 5, "t_end": 0.05, "arch": "cpu", "precision": "f64",
        "output_interval": 0.0005, "parameters": case.parameters, "options": {}, "command": "python -m tisph run"}))
    (folder / "diagnostics.csv").write_text("step,t\n0,0.0\n")
    checkpoint.save(folder / checkpoint.NAME, {"x": np.zeros((7, 2)), "v": np.zeros((7, 2)), "t": 0.0,
                                               "steps": 0}, {}, EMPTY_RUNNER)
    if damage == "garbage":
        (folder / checkpoint.NAME).write_bytes(b"not a checkpoint" * 50)
    return case, folder


def test_a_resume_refused_by_the_memory_check_deletes_nothing(tmp_path, monkeypatch):
    """Exit code 2 from `run --resume` (here the memory check, as under --workers N pressure) left the case
    folder cleared and restarted from nothing; now the folder stays as it was (checkpoint and all) and the row
    says why, for a later call to resume."""
    case, folder = interrupted_case(tmp_path)
    before = {p.name: p.read_bytes() for p in folder.iterdir() if p.name != "case.json"}
    calls = []
    monkeypatch.setattr(sweep_module, "tisph_process", in_process(calls))
    monkeypatch.setattr("tisph.app.run.check_memory", refuse_memory)
    row = sweep_module.run_case(case, str(folder), 1, 60.0)
    assert [c[:2] for c in calls] == [["run", "--resume"]]  # no fresh start after the refusal
    assert {p.name: p.read_bytes() for p in folder.iterdir() if p.name not in ("case.json", ".lock")} == before
    assert row["status"] == "error" and row["exit_code"] == 2 and "memory is free" in row["message"]
    assert json.loads((folder / "case.json").read_text())["exit_code"] == 2


def test_an_unusable_checkpoint_has_its_own_exit_code_and_the_case_starts_afresh(tmp_path, monkeypatch, capsys):
    """A corrupt checkpoint: `run --resume` exits with checkpoint.EXIT_CHECKPOINT (4), one line; the case
    runner then clears the folder and starts the case afresh (here a stand-in for the fresh run)."""
    case, folder = interrupted_case(tmp_path, damage="garbage")
    assert checkpoint.EXIT_CHECKPOINT == 4
    assert main(["run", "--resume", str(folder)]) == checkpoint.EXIT_CHECKPOINT
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "checkpoint.npz is corrupt" in err[0]
    (tmp_path / "plain").mkdir()  # no checkpoint at all: bad input, exit code 2
    assert main(["run", "--resume", str(tmp_path / "plain")]) == 2
    calls, resume = [], in_process([])

    def run(arguments, threads, **kwargs):
        calls.append(list(arguments))
        if "--resume" in arguments:
            return resume(arguments, threads)
        (folder / "summary.json").write_text(json.dumps({"status": "ok", "regime": "steady"}))
        return subprocess.CompletedProcess(arguments, 0, "", "")

    monkeypatch.setattr(sweep_module, "tisph_process", run)
    row = sweep_module.run_case(case, str(folder), 1, 60.0)
    assert [c[1] for c in calls] == ["--resume", "shear_drop"] and row["status"] == "ok"
    assert not (folder / checkpoint.NAME).exists() and not (folder / "config.json").exists()  # cleared


def test_a_failed_case_keeps_the_regime_it_reached(tmp_path, monkeypatch):
    """A numerical failure after a confirmed breakup: the row has status failed and the regime (and the other
    columns) of the last diagnostics row; the map draws the breakup marker under the failure's cross."""
    def fake(arguments, threads, **kwargs):
        folder = Path(arguments[arguments.index("--out") + 1])
        failed = folder.name.startswith("Ca=0.4")
        (folder / "diagnostics.csv").write_text(
            "step,t,D,n_fragments,n_droplets,largest_fraction,split_pieces,regime\n0,0.0,0.0,1,1,1.0,,steady\n"
            f"9,9.0,0.8,3,2,0.6,,{'breakup' if failed else 'steady'}\n")
        summary = {"status": "failed", "failure": "density error above the bound", "wall_s": 2.0} if failed else {
            "status": "ok", "regime": "steady", "D": 0.1, "wall_s": 1.0}
        (folder / "summary.json").write_text(json.dumps(summary))
        return subprocess.CompletedProcess(arguments, 3 if failed else 0, "", "")

    monkeypatch.setattr(sweep_module, "tisph_process", fake)
    out = tmp_path / "out"
    assert sweep_module.sweep(write(tmp_path, TINY.format(t_end=0.05)), out, workers=2) == 0
    rows = {r["case"]: r for r in json.loads((out / "sweep.json").read_text())["rows"]}
    failed = rows["Ca=0.4,Re=1"]
    assert failed["status"] == "failed" and failed["regime"] == "breakup" and failed["n_droplets"] == 2
    assert failed["D"] == 0.8 and failed["wall_s"] == 2.0 and "density error" in failed["message"]
    assert rows["Ca=0.2,Re=1"]["regime"] == "steady" and rows["Ca=0.2,Re=1"]["D"] == 0.1  # from its summary
    assert sweep_module.regime(failed) == "breakup"
    assert sweep_module.regime({"status": "failed", "regime": None}) == "failed"
    assert set(regime.OUTCOMES) <= set(sweep_module.REGIMES)  # every regime has a marker
    with open(out / "sweep.csv") as f:
        assert {r["dir"]: r["regime"] for r in csv.DictReader(f)}["cases/Ca=0.4,Re=0.5"] == "breakup"


# ---- the benchmarks' peer (PySPH) on a fresh clone: its section skipped with one line, the rest runs ----------
def benchmark(name: str):
    """benchmarks/NAME.py as a module (the benchmarks are scripts, not a package; _common is what they share)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(f"benchmark_{name}", ROOT / "benchmarks" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_a_missing_pysph_environment_skips_only_its_section(tmp_path, monkeypatch):
    """No PySPH environment (a fresh clone): throughput.py and time_vs_error.py drop the pysph section with one
    line naming the script that makes it; a Python without PySPH is refused the same way; one that imports it
    keeps the section. The default is the checkout's own .pysph-venv (git-ignored), not a path outside it."""
    monkeypatch.delenv("PYSPH_PYTHON", raising=False)
    common, throughput, time_vs_error = (benchmark(n) for n in ("_common", "throughput", "time_vs_error"))
    assert Path(common.default_pysph_python()) == ROOT / ".pysph-venv" / "bin" / "python"
    assert ".pysph-venv/" in (ROOT / ".gitignore").read_text().split()
    fake = tmp_path / "python"  # a "Python" whose `import pysph` succeeds
    fake.write_text("#!/bin/sh\nexit 0\n")
    fake.chmod(0o755)
    for absent in (tmp_path / "no-venv" / "bin" / "python", sys.executable):  # missing; no PySPH in it
        sections, lines = throughput.runnable_sections(["main", "pysph", "soluble"], absent)
        assert sections == ["main", "soluble"] and len(lines) == 1
        assert "skipping section pysph" in lines[0] and "python benchmarks/pysph_env.py" in lines[0], lines
        parts, lines = time_vs_error.runnable_parts(["numerics", "pysph"], absent)
        assert parts == ["numerics"] and len(lines) == 1 and "python benchmarks/pysph_env.py" in lines[0]
    assert throughput.runnable_sections(["main", "pysph"], fake) == (["main", "pysph"], [])
    assert time_vs_error.runnable_parts(["pysph"], fake) == (["pysph"], [])
    assert throughput.runnable_sections(["main"], tmp_path / "none") == (["main"], [])  # not asked: not checked


def test_benchmark_commands_name_repository_paths_relative_to_it():
    common, throughput = benchmark("_common"), benchmark("throughput")
    cmd = throughput.pysph_command(ROOT / ".pysph-venv" / "bin" / "python", 2, False,
                                   ROOT / "benchmarks" / "results" / "pysph_positions.npz",
                                   ROOT / "benchmarks" / "results" / "pysph_2.json")
    assert cmd[:4] == [".pysph-venv/bin/python", "benchmarks/pysph_wcsph3d.py", "--positions",
                       "benchmarks/results/pysph_positions.npz"] and str(ROOT) not in " ".join(cmd)
    assert common.shown("/opt/elsewhere/python") == "/opt/elsewhere/python" and common.shown("python3") == "python3"


def executing(dask_worker) -> int:
    """The number of tasks a Dask worker is running now (client.run passes the worker)."""
    return len(dask_worker.state.executing)


@pytest.mark.slow
def test_dask_sweep_survives_a_killed_worker(tmp_path):
    """Two local Dask worker processes (loopback, no dashboard); one is SIGKILLed while it runs a case. Dask
    reruns that task elsewhere; the case's folder lock makes the rerun wait for the orphaned run and take its
    result. Every case is in the table exactly once, ok, and no diagnostics row was written twice."""
    pytest.importorskip("distributed")
    from distributed import Client, LocalCluster

    out = tmp_path / "out"
    spec = write(tmp_path, TINY.format(t_end=0.2))
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster, Client(cluster) as client:
        pids = client.run(os.getpid)
        result = {}
        thread = threading.Thread(target=lambda: result.update(
            code=sweep_module.sweep(spec, out, scheduler=cluster.scheduler_address)))
        thread.start()
        deadline, victim = time.monotonic() + 120, None
        while victim is None and time.monotonic() < deadline:
            time.sleep(0.2)
            if not list(out.glob("cases/*/config.json")):  # no run under way yet
                continue
            busy = [w for w, n in client.run(executing).items() if n]
            victim = busy[0] if busy else None
        assert victim is not None, "no case started"
        os.kill(pids[victim], signal.SIGKILL)
        thread.join(timeout=240)
        assert not thread.is_alive()
    assert result["code"] == 0
    rows = json.loads((out / "sweep.json").read_text())["rows"]
    assert sorted(r["case"] for r in rows) == NAMES and all(r["status"] == "ok" for r in rows)
    for name in NAMES:
        with open(out / "cases" / name / "diagnostics.csv") as f:
            t = [float(r["t"]) for r in csv.DictReader(f)]
        assert t == sorted(set(t)) and t[-1] >= 0.2 - 1e-9


@pytest.mark.parametrize("spec", sorted(p.name for p in (ROOT / "sweeps").glob("*.toml")))
def test_every_committed_spec_is_accepted(spec, tmp_path):
    """Each spec in sweeps/ passes the sweep's checks with today's parameters and their bounds (a default that
    moves, like the time-step factors, must not turn a committed spec into bad input), on the CPU."""
    from tisph.studies import sweep_spec

    sweep = sweep_spec.load(ROOT / "sweeps" / spec, tmp_path, {"arch": "cpu"})
    assert len(sweep.cases) >= 2
