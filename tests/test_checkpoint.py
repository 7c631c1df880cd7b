"""Checkpoints (tisph/io/checkpoint.py): the file round trip and its runner state, corrupt files, resume == the
uninterrupted run (bitwise, CPU f64), a later end time, SIGINT/SIGTERM, and SIGKILL (every file complete)."""
import csv
import json
import signal
import time
from pathlib import Path

import numpy as np
import pytest

import tisph
from builders import EMPTY_RUNNER, make_solver, two_phase_box
from launch import run_in_process, tisph_run
from tisph.io import checkpoint
from tisph.model.params import InputError

COUETTE = ["couette", "--set", "Lz=2", "--no-render", "--quiet"]  # 200 fluid + 60 wall particles


def test_runner_state_with_another_version_or_a_missing_entry_is_refused(tmp_path):
    path = tmp_path / checkpoint.NAME
    for text, message in ((json.dumps({"version": checkpoint.VERSION + 1}), "format version"),
                          (json.dumps({"version": checkpoint.VERSION, "next_out": 1.0}), "no runner entry 'dt'")):
        np.savez(path, **{"solver.x": np.zeros((2, 2)), "solver.v": np.zeros((2, 2)), "solver.t": 0.0,
                          "solver.steps": 0, "runner": np.array(text)})
        with pytest.raises(InputError, match=message):
            checkpoint.load(path)


# ---- checkpoint file ------------------------------------------------------------------------------------
def test_checkpoint_round_trip(ti_cpu, tmp_path):
    sim = make_solver(two_phase_box(2))
    for _ in range(3):
        sim.step()
    state, good = sim.state(), sim.snapshot()
    runner = checkpoint.RunnerState(0.1 + 0.2, 1e-3, [{"step": 3, "t": sim.t, "x": float("nan")}], {}, {"Re": 1.0},
                                    [], None, None)
    path = tmp_path / checkpoint.NAME
    checkpoint.save(path, state, good, runner)
    assert [p.name for p in tmp_path.iterdir()] == [checkpoint.NAME]  # no temporary file left
    state2, good2, runner2 = checkpoint.load(path)
    assert set(state2) == set(state) and all(np.array_equal(state[k], state2[k]) for k in state)
    assert good2["t"] == good["t"] and good2["step"] == good["step"]
    assert all(np.array_equal(good[k], good2[k]) for k in good if k not in ("t", "step"))
    assert runner2.next_out == runner.next_out and np.isnan(runner2.history[0]["x"])
    assert runner2.live_values == {"Re": 1.0}
    sim2 = make_solver(two_phase_box(2))
    sim2.load_state(state2)
    sim.step()
    sim2.step()
    assert np.array_equal(sim.state()["x"], sim2.state()["x"]) and sim.t == sim2.t


@pytest.mark.parametrize("damage", ["truncated", "garbage", "empty"])
def test_corrupt_checkpoint_is_an_input_error(tmp_path, damage):
    path = tmp_path / checkpoint.NAME
    checkpoint.save(path, {"x": np.zeros((4, 2)), "v": np.zeros((4, 2)), "t": 0.0, "steps": 0}, {}, EMPTY_RUNNER)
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
    assert ra.history == rb.history and ra.next_out == rb.next_out


def test_resume_equals_uninterrupted_run(tmp_path):
    common = [*COUETTE, "--t-end", "0.1", "--output-interval", "0.007", "--checkpoint-every", "20"]
    assert run_in_process(*common, "--out", tmp_path / "whole") == 0
    whole = json.loads((tmp_path / "whole" / "summary.json").read_text())["steps"]  # 40
    # first session stops at step 25 (between output times and checkpoints), a second one finishes
    assert run_in_process(*common, "--out", tmp_path / "split", "--max-steps", 25) == 0
    summary = json.loads((tmp_path / "split" / "summary.json").read_text())
    assert summary["steps"] == 25 < whole
    assert run_in_process("--resume", tmp_path / "split", "--quiet") == 0
    assert_same_run(tmp_path / "whole", tmp_path / "split")
    summary = json.loads((tmp_path / "split" / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["sessions"] == 2 and summary["steps"] == whole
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


def test_resume_keeps_the_original_version_and_commit(tmp_path):
    """config.json records the version and the commit of the run's start; a resume (maybe by a newer tisph)
    keeps them, appending its command to "resumed"."""
    out = tmp_path / "run"
    assert run_in_process(*COUETTE, "--t-end", "0.02", "--checkpoint-every", "1000", "--out", out) == 0
    config = json.loads((out / "config.json").read_text())
    assert config["version"] == tisph.__version__ and "commit" in config
    (out / "config.json").write_text(json.dumps({**config, "version": "0.0.1", "commit": "abc1234"}))
    assert run_in_process("--resume", out, "--t-end", "0.03", "--quiet") == 0
    resumed = json.loads((out / "config.json").read_text())
    assert resumed["version"] == "0.0.1" and resumed["commit"] == "abc1234" and len(resumed["resumed"]) == 1
    assert resumed["t_end"] == 0.03


def test_wall_clock_trigger_writes_checkpoints_while_running(tmp_path, monkeypatch):
    """--checkpoint-seconds S: a checkpoint whenever S seconds of wall clock passed since the last one. The
    clock is replaced by one that advances 0.3 s per reading (the schedule reads it once a step), so with S = 1
    a checkpoint falls every 4th step: the steps saved are 4, 8, 12, ... and the run's end, and the file on disk
    is the end's."""
    from tisph.app import run as runner

    clock = iter(0.3 * k for k in range(10**6))
    monkeypatch.setattr(checkpoint.time, "monotonic", lambda: next(clock))
    saved = []
    save = runner.Runner.save_checkpoint

    def counted(self):
        saved.append(self.sim.steps)
        save(self)

    monkeypatch.setattr(runner.Runner, "save_checkpoint", counted)
    out = tmp_path / "run"
    assert run_in_process(*COUETTE, "--max-steps", "14", "--checkpoint-seconds", "1", "--out", out) == 0
    assert saved == [4, 8, 12, 14]
    assert int(np.load(out / checkpoint.NAME)["solver.steps"]) == 14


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
    args = [*COUETTE, "--t-end", "2.0", "--output-interval", "0.01", "--checkpoint-every", "500"]
    proc = tisph_run(*args, "--out", tmp_path / "split", cwd=tmp_path, wait=False)
    wait_for_rows(tmp_path / "split" / "diagnostics.csv", 15, proc)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    assert f"interrupted by {sig.name}" in err and "--resume" in err
    summary = json.loads((tmp_path / "split" / "summary.json").read_text())
    assert summary["status"] == "interrupted" and 0 < summary["steps"] < 800  # of 800 to t = 2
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


@pytest.mark.slow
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


