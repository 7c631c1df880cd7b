"""`python -m tisph sweep`: every kind of bad spec is one line and exit 2 with nothing written; a tiny real
sweep on the local pool makes its case folders, table and map, a second call reruns nothing, an interrupted
case resumes from its checkpoint and a half-written one starts afresh; a failing case is recorded and the
sweep goes on; on a Dask cluster that loses a worker mid-case every case is in the table once, ok."""
import csv
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from launch import tisph
from tisph import sweep as sweep_module
from tisph.cli import main

ROOT = Path(__file__).resolve().parent.parent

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


@pytest.mark.parametrize("text,message", [s[1:] for s in BAD_SPECS], ids=[s[0] for s in BAD_SPECS])
def test_bad_spec_is_one_line_and_writes_nothing(tmp_path, capsys, text, message):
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
    assert (out / "map.png").stat().st_size > 1000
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
    assert (tmp_path / "map.png").stat().st_size > 1000


def executing(dask_worker) -> int:
    """The number of tasks a Dask worker is running now (client.run passes the worker)."""
    return len(dask_worker.state.executing)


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
