"""Live parameters through the runner: an edit to the --live file reaches the run within LIVE_POLL_STEPS steps
and shows in diagnostics.csv; an invalid edit is rejected, logged, and the run goes on unchanged."""
import csv

import numpy as np
import pytest

from builders import couette_solver
from tisph.app import run as runner
from tisph.app.run import LIVE_POLL_STEPS, RunRequest
from tisph.model.params import InputError

EDIT_AT = 20


def run_with_edit(tmp_path, monkeypatch, edit: str):
    live = tmp_path / "live.toml"
    live.write_text("Ca = 0.2\n")
    step = runner.Solver.step

    def step_and_edit(self):
        dt = step(self)
        if self.steps == EDIT_AT:
            live.write_text(edit)
        return dt

    monkeypatch.setattr(runner.Solver, "step", step_and_edit)
    out = tmp_path / "out"
    code, summary = runner.run(RunRequest(scene="shear_drop", res=5, t_end=1.0, max_steps=EDIT_AT + 2 * LIVE_POLL_STEPS,
                                          output_interval=1e-6, overrides={"gamma0": "1"}, live=str(live),
                                          out=str(out), render=False, quiet=True))
    rows = list(csv.DictReader(open(out / "diagnostics.csv")))
    return code, summary, rows


def test_live_edit_reaches_the_run_within_the_poll_interval(tmp_path, monkeypatch):
    code, summary, rows = run_with_edit(tmp_path, monkeypatch, "Ca = 0.35\nPe_s = 20\n")
    assert code == 0
    changed = [int(r["step"]) for r in rows if float(r["Ca"]) == 0.35]
    assert changed and EDIT_AT <= changed[0] <= EDIT_AT + LIVE_POLL_STEPS
    assert all(float(r["Ca"]) == 0.2 for r in rows if int(r["step"]) < changed[0])
    assert float(rows[-1]["Pe_s"]) == 20.0
    names = {c["name"] for c in summary["live_changes"]}
    assert names == {"Ca", "Pe_s"}


@pytest.mark.parametrize("edit", ["Ca = oops\n", "Ca = 99\n", "dim = 3\n", "unknown_key = 1\n"])
def test_invalid_live_edit_is_rejected_and_the_run_goes_on(tmp_path, monkeypatch, edit):
    code, summary, rows = run_with_edit(tmp_path, monkeypatch, edit)
    assert code == 0 and summary["status"] == "ok"
    assert int(rows[-1]["step"]) == EDIT_AT + 2 * LIVE_POLL_STEPS  # the run went on to the end
    assert all(float(r["Ca"]) == 0.2 for r in rows)
    assert [c["name"] for c in summary["live_changes"]] == ["rejected"]


def test_live_file_created_after_the_start_reaches_the_run(tmp_path, monkeypatch):
    """--live names a file that does not exist yet: the run starts with its own values, and the file written at
    step EDIT_AT takes effect within the poll interval."""
    live = tmp_path / "live.toml"
    step = runner.Solver.step

    def step_and_create(self):
        dt = step(self)
        if self.steps == EDIT_AT:
            live.write_text("Ca = 0.35\n")
        return dt

    monkeypatch.setattr(runner.Solver, "step", step_and_create)
    out = tmp_path / "out"
    code, summary = runner.run(RunRequest(scene="shear_drop", res=5, t_end=1.0, max_steps=EDIT_AT + 2 * LIVE_POLL_STEPS,
                                          output_interval=1e-6, live=str(live), out=str(out), render=False,
                                          quiet=True))
    rows = list(csv.DictReader(open(out / "diagnostics.csv")))
    changed = [int(r["step"]) for r in rows if float(r["Ca"]) == 0.35]
    assert code == 0 and float(rows[0]["Ca"]) == 0.2  # the scene's default until the file appears
    assert changed and EDIT_AT <= changed[0] <= EDIT_AT + LIVE_POLL_STEPS
    assert [c["name"] for c in summary["live_changes"]] == ["Ca"]


def test_rejected_live_edit_changes_nothing(ti_cpu):
    from tisph.app.live import LiveParameters

    scene, sim = couette_solver(2, Lz=2.0)
    live = LiveParameters(scene, scene.resolve({"Lz": 2.0}), 2, 10, sim)
    eta = sim.eta.to_numpy().copy()
    for bad in ({"Re": -1}, {"Re": "fast"}, {"Lz": 3}, {"viscosity": 1},
                {"Re": 2.0, "viscosity": 1}, {"Re": 2.0, "Lz": 3}):  # the last two: one good key, one bad
        with pytest.raises(InputError):
            live.set(**bad)
    assert live.values["Re"] == 1.0 and np.array_equal(sim.eta.to_numpy(), eta) and not live.log
