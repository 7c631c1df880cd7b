"""Long runs made safe (issue 6): failure checks on constructed bad states, checkpoint round trip, resume ==
uninterrupted (bitwise, CPU f64), SIGINT/SIGKILL, the bad-input table, and a sample of the stress matrix."""
import csv
import json
import os
import signal
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from builders import couette_solver, make_solver, two_phase_box
from launch import run_in_process, tisph
from tisph import checkpoint
from tisph.model import FLUID
from tisph.params import InputError
from tisph.solver import GAMMA_CHECK_EVERY, NumericalFailure

ROOT = Path(__file__).resolve().parents[1]
COUETTE = ["couette", "--set", "Lz=2", "--no-render", "--quiet"]  # 200 fluid + 60 wall particles


def tisph_run(*args, cwd, wait=True, timeout=240):
    return tisph("run", *args, cwd=cwd, wait=wait, timeout=timeout)


# ---- failure checks on constructed bad states -----------------------------------------------------------
def fluid_index(sim, key):
    """Memory index of the fluid particle maximising key(x)."""
    x, fluid = sim.x.to_numpy(), sim.kind.to_numpy() == FLUID
    return int(np.flatnonzero(fluid)[np.argmax(key(x[fluid]))])


def set_row(field, i, value):
    data = field.to_numpy()
    data[i] = value
    field.from_numpy(data)


def test_speed_check_names_check_step_and_time(ti_cpu):
    sim = make_solver(two_phase_box(2))
    sim.step()
    c = sim.speed_limit()
    assert c == pytest.approx(min(sim.numerics.sound_speed)) and c >= 9.9 * sim.setup.velocity_scale
    set_row(sim.v, 5, [2.0 * c, 0.0])
    with pytest.raises(NumericalFailure, match=r"^speed check: .* at step 2, t = "):
        sim.step()


def test_infinite_velocity_is_non_finite(ti_cpu):
    sim = make_solver(two_phase_box(2))
    set_row(sim.v, 3, [np.inf, 0.0])
    with pytest.raises(NumericalFailure, match=r"^non-finite check: .* at step 1"):
        sim.step()


def test_wall_check_catches_a_particle_in_the_wall(ti_cpu):
    _, sim = couette_solver(2, Lz=2.0)
    i = fluid_index(sim, lambda x: x[:, -1])
    x = sim.x.to_numpy()[i]
    set_row(sim.x, i, [x[0], sim.setup.box_hi[-1] + 0.5 * sim.setup.dx])
    with pytest.raises(NumericalFailure, match=r"^wall check: 1 fluid particles passed through a wall at step 1"):
        sim.step()


def test_density_check_names_the_bound(ti_cpu):
    setup = two_phase_box(2)
    setup.x[:, 0] = 0.5 + 0.8 * (setup.x[:, 0] - 0.5)
    with pytest.raises(NumericalFailure, match=r"^density check: .* exceeds the bound 0.1 at step 1"):
        make_solver(setup).step()


def test_negative_surfactant_is_caught(ti_cpu):
    from tisph.numerics import derive
    from tisph.scenes import SCENES
    from tisph.solver import Solver

    scene = SCENES["surfactant_diffusion"]
    values = scene.resolve({"amplitude": "0"})
    setup = scene.build(values, 2, 10)
    sim = Solver(setup, derive(setup, values["dt_factor"], values["density_variation"]), 0.1)
    for _ in range(GAMMA_CHECK_EVERY - 1):
        sim.step()  # a healthy state passes the check
    mass = sim.surfactant.mass.to_numpy()
    i = int(np.argmax(mass))
    set_row(sim.surfactant.mass, i, -20.0 * mass[i])
    with pytest.raises(NumericalFailure, match=rf"^surfactant check: negative .* at step {GAMMA_CHECK_EVERY}"):
        sim.step()


# ---- checkpoint file ------------------------------------------------------------------------------------
def test_checkpoint_round_trip(ti_cpu, tmp_path):
    sim = make_solver(two_phase_box(2))
    for _ in range(3):
        sim.step()
    state, good = sim.state(), sim.snapshot()
    runner = {"next_out": 0.1 + 0.2, "history": [{"step": 3, "t": sim.t, "x": float("nan")}], "frames": None}
    path = tmp_path / checkpoint.NAME
    checkpoint.save(path, state, good, runner)
    assert [p.name for p in tmp_path.iterdir()] == [checkpoint.NAME]  # no temporary file left
    state2, good2, runner2 = checkpoint.load(path)
    assert set(state2) == set(state) and all(np.array_equal(state[k], state2[k]) for k in state)
    assert good2["t"] == good["t"] and good2["step"] == good["step"]
    assert all(np.array_equal(good[k], good2[k]) for k in good if k not in ("t", "step"))
    assert runner2["next_out"] == runner["next_out"] and np.isnan(runner2["history"][0]["x"])
    sim2 = make_solver(two_phase_box(2))
    sim2.load_state(state2)
    sim.step()
    sim2.step()
    assert np.array_equal(sim.state()["x"], sim2.state()["x"]) and sim.t == sim2.t


@pytest.mark.parametrize("damage", ["truncated", "garbage", "empty"])
def test_corrupt_checkpoint_is_an_input_error(tmp_path, damage):
    path = tmp_path / checkpoint.NAME
    checkpoint.save(path, {"x": np.zeros((4, 2)), "v": np.zeros((4, 2)), "t": 0.0, "steps": 0}, {}, {})
    raw = path.read_bytes()
    path.write_bytes({"truncated": raw[: len(raw) // 2], "garbage": b"not a zip" * 50, "empty": b""}[damage])
    with pytest.raises(InputError, match="checkpoint.npz is corrupt"):
        checkpoint.load(path)


# ---- resume == uninterrupted (in-process runs, CPU f64) -------------------------------------------------
def assert_same_run(a: Path, b: Path):
    """Diagnostics byte for byte, and the final checkpoints (state + last good snapshot) bitwise."""
    assert (a / "diagnostics.csv").read_bytes() == (b / "diagnostics.csv").read_bytes()
    with np.load(a / checkpoint.NAME) as ca, np.load(b / checkpoint.NAME) as cb:
        assert sorted(ca.files) == sorted(cb.files)
        for key in ca.files:
            if key != "runner":
                assert np.array_equal(ca[key], cb[key]), key
    ra, rb = (checkpoint.load(p / checkpoint.NAME)[2] for p in (a, b))
    assert ra["history"] == rb["history"] and ra["next_out"] == rb["next_out"]


def test_resume_equals_uninterrupted_run(tmp_path):
    common = [*COUETTE, "--t-end", "0.1", "--output-interval", "0.007", "--checkpoint-every", "20"]
    assert run_in_process(*common, "--out", tmp_path / "whole") == 0
    # first session stops at step 45 (between output times and checkpoints), a second one finishes
    assert run_in_process(*common, "--out", tmp_path / "split", "--max-steps", 45) == 0
    summary = json.loads((tmp_path / "split" / "summary.json").read_text())
    assert summary["steps"] == 45
    assert run_in_process("--resume", tmp_path / "split", "--quiet") == 0
    assert_same_run(tmp_path / "whole", tmp_path / "split")
    summary = json.loads((tmp_path / "split" / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["sessions"] == 2 and summary["steps"] == 80
    config = json.loads((tmp_path / "split" / "config.json").read_text())
    assert len(config["resumed"]) == 1 and config["parameters"]["Lz"] == 2.0


def test_resume_to_a_later_end_time(tmp_path):
    out = tmp_path / "run"
    assert run_in_process(*COUETTE, "--t-end", "0.02", "--checkpoint-every", "1000", "--out", out) == 0
    rows = list(csv.DictReader(open(out / "diagnostics.csv")))
    assert run_in_process("--resume", out, "--t-end", "0.04", "--quiet") == 0
    rows2 = list(csv.DictReader(open(out / "diagnostics.csv")))
    steps = [int(r["step"]) for r in rows2]
    assert rows2[: len(rows)] == rows and steps == sorted(set(steps))  # no gaps, no duplicates
    assert float(rows2[-1]["t"]) >= 0.04 - 1e-12


# ---- signals --------------------------------------------------------------------------------------------
def wait_for_rows(path: Path, rows: int, proc, timeout=180):
    end = time.monotonic() + timeout
    while time.monotonic() < end and proc.poll() is None:
        if path.exists() and len(path.read_text().splitlines()) > rows:
            return
        time.sleep(0.2)
    err = proc.stderr.read() if proc.poll() else ""
    raise AssertionError(f"run did not reach {rows} rows (rc {proc.poll()}, {err})")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_writes_checkpoint_and_resume_matches(tmp_path, sig):
    args = [*COUETTE, "--t-end", "1.0", "--output-interval", "0.01", "--checkpoint-every", "500"]
    proc = tisph_run(*args, "--out", tmp_path / "split", cwd=tmp_path, wait=False)
    wait_for_rows(tmp_path / "split" / "diagnostics.csv", 15, proc)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    assert f"interrupted by {sig.name}" in err and "--resume" in err
    summary = json.loads((tmp_path / "split" / "summary.json").read_text())
    assert summary["status"] == "interrupted" and 0 < summary["steps"] < 800
    state = checkpoint.load(tmp_path / "split" / checkpoint.NAME)[0]
    assert int(state["steps"]) == summary["steps"]
    if sig == signal.SIGINT:  # the resumed run reproduces the uninterrupted one
        assert run_in_process("--resume", tmp_path / "split", "--quiet") == 0
        assert run_in_process(*args, "--out", tmp_path / "whole") == 0
        assert_same_run(tmp_path / "whole", tmp_path / "split")


def parse_every_file(folder: Path):
    """Every visible file of a run directory parses completely."""
    import imageio.v2 as imageio

    for path in folder.rglob("*"):
        if path.is_dir() or path.name.startswith("."):
            continue
        if path.suffix == ".json":
            json.loads(path.read_text())
        elif path.suffix == ".csv":
            rows = list(csv.reader(open(path)))
            assert len({len(r) for r in rows}) == 1, path
        elif path.suffix == ".npz":
            with np.load(path) as data:
                [data[k] for k in data.files]
        elif path.suffix == ".png":
            imageio.imread(path)
        elif path.suffix == ".mp4":
            imageio.get_reader(path).count_frames()
        else:
            raise AssertionError(f"unexpected file {path}")


def test_sigkill_leaves_no_corrupt_file_and_loses_at_most_one_interval(tmp_path):
    out, every = tmp_path / "run", 25
    proc = tisph_run(*COUETTE[:-2], "--quiet", "--t-end", "1.0", "--output-interval", "0.00125",
                 "--checkpoint-every", every, "--frames", 40, "--out", out, cwd=tmp_path, wait=False)
    wait_for_rows(out / "diagnostics.csv", 120, proc)
    proc.kill()
    proc.wait(timeout=60)
    parse_every_file(out)
    last_row = int(list(csv.reader(open(out / "diagnostics.csv")))[-1][0])
    saved = int(checkpoint.load(out / checkpoint.NAME)[0]["steps"])
    assert saved % every == 0 and 0 <= last_row - saved <= every
    done = tisph_run("--resume", out, "--t-end", "0.2", "--quiet", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert not [p for p in out.rglob(".*")]  # stale temporaries removed
    parse_every_file(out)
    frames = sorted(p.name for p in (out / "frames").glob("*.png"))
    assert frames == [f"frame_{k:04d}.png" for k in range(len(frames))] and len(frames) >= 8
    steps = [int(r[0]) for r in list(csv.reader(open(out / "diagnostics.csv")))[1:]]
    assert steps == sorted(set(steps))


# ---- bad input: exit 2, one line naming the problem, earlier output untouched ----------------------------
LIVE_FILES = {"malformed": "Ca = = 1\n", "unknown": "viscosity = 2\n", "structural": "res = 20\n",
              "range": "Ca = -1\n", "type": "Ca = 'high'\n"}
CONFIG = {"scene": "couette", "dim": 2, "res": 10, "t_end": 0.1, "arch": "cpu", "precision": "f64",
          "output_interval": 0.001, "parameters": {"Lz": 2.0}}
GOOD_CHECKPOINT = {"solver.x": np.zeros((7, 2)), "solver.v": np.zeros((7, 2)), "solver.t": 0.0, "solver.steps": 0,
                   "runner": json.dumps({"version": checkpoint.VERSION})}  # 7 particles: the wrong count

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
}


def earlier_run(folder: Path, case: str) -> Path:
    """A directory holding an earlier run's files (the checkpoint damaged as the case asks)."""
    folder.mkdir()
    (folder / "config.json").write_text(json.dumps(CONFIG))
    (folder / "diagnostics.csv").write_text("step,t\n0,0.0\n")
    (folder / "summary.json").write_text('{"status": "ok"}\n')
    if case != "resume-checkpoint-missing":
        checkpoint.save(folder / checkpoint.NAME, {"x": np.zeros((260, 2)), "v": np.zeros((260, 2)), "t": 0.0,
                                                   "steps": 0}, {}, {})
    path = folder / checkpoint.NAME
    if case == "resume-checkpoint-garbage":
        path.write_bytes(os.urandom(3000))
    elif case == "resume-checkpoint-truncated":
        path.write_bytes(path.read_bytes()[:-200])
    elif case == "resume-checkpoint-wrong-run":
        np.savez(path, **GOOD_CHECKPOINT)
    return folder


def files_of(folder: Path) -> dict:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def run_bad_input(root: Path, case: str):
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
    proc = tisph_run(*args, "--quiet", cwd=tmp, timeout=300)
    return proc, before, files_of(tmp)


@pytest.fixture(scope="module")
def bad_input_results(tmp_path_factory):
    """All cases at once, a few subprocesses at a time (most stop in prepare(), before Taichi compiles)."""
    root = tmp_path_factory.mktemp("bad_input")
    with ThreadPoolExecutor(max_workers=4) as pool:
        return dict(zip(BAD_INPUTS, pool.map(lambda c: run_bad_input(root, c), BAD_INPUTS)))


def test_bad_input_table_is_large_enough():
    assert len(BAD_INPUTS) >= 25


@pytest.mark.parametrize("case", BAD_INPUTS)
def test_bad_input_exits_2_with_one_line_and_leaves_output_intact(bad_input_results, case):
    proc, before, after = bad_input_results[case]
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("error: ") and BAD_INPUTS[case][1] in lines[0], lines[0]
    assert after == before  # nothing written, nothing removed, the earlier run untouched


def test_rejected_live_edit_changes_nothing(ti_cpu):
    from tisph.live import LiveParameters

    scene, sim = couette_solver(2, Lz=2.0)
    live = LiveParameters(scene, scene.resolve({"Lz": 2.0}), 2, 10, sim)
    eta = sim.eta.to_numpy().copy()
    for bad in ({"Re": -1}, {"Re": "fast"}, {"Lz": 3}, {"viscosity": 1}):
        with pytest.raises(InputError):
            live.set(**bad)
    assert live.values["Re"] == 1.0 and np.array_equal(sim.eta.to_numpy(), eta) and not live.log


# ---- a sample of the stress matrix ----------------------------------------------------------------------
def test_stress_matrix_sample(tmp_path):
    """benchmarks/stability.py --quick: sweeps/stability-quick.toml through the sweep engine (one case stable,
    one the density check stops, one with surfactant), each case's folder read back into stability.json/.png."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import stability

    committed = (stability.RESULTS / "stability.json").read_bytes()
    assert stability.main(["--quick", "--out", str(tmp_path)]) == 0
    assert (stability.RESULTS / "stability.json").read_bytes() == committed  # a quick run writes under --out
    assert (tmp_path / "stability.png").stat().st_size > 0
    record = json.loads((tmp_path / "stability.json").read_text())  # written with allow_nan=False: no NaN
    results = record["cases"]
    assert record["specs"]["stability-quick"]["cases"] == len(results) == 3
    for res in results:
        assert res["outcome"] in ("stable", "failed"), res
        assert (res["exit_code"] == 0) == (res["outcome"] == "stable") and res["exit_code"] in (0, 3)
        assert (tmp_path / "stability-quick" / "cases" / res["case"] / "summary.json").is_file()
        if res["outcome"] == "failed":  # the 1 % bound, exceeded within a few steps
            assert res["cause"] == "density check" and 0.0 < res["t_stop"] < res["t_end"], res
            assert "density check" in res["failure"] and res["density_error_max"] is not None
        else:  # the volumes the densities imply: small, and not zero by construction
            assert res["t_reached"] >= res["t_end"] - 1e-9
            assert 0.0 < res["fluid_volume_rel_error"] < 0.03
            assert 0.0 < res["drop_volume_rel_drift"] < 0.05
            assert res["momentum_x_rel"] < 1e-8  # the symmetric shear cell: zero net x momentum
    assert {r["outcome"] for r in results} == {"stable", "failed"}
    surfactant = [r for r in results if r.get("surfactant_rel_drift") is not None]
    assert len(surfactant) == 1 and abs(surfactant[0]["surfactant_rel_drift"]) < 1e-10
