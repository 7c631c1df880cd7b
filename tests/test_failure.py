"""Numerical failure: NaN detection in Solver.step, and the runner's exit code 3 with state_last_good.npz."""
import json

import numpy as np
import pytest

import tisph.run
from builders import make_solver, two_phase_box
from tisph.model import FLUID
from tisph.solver import NumericalFailure, Solver


def test_nan_velocity_raises(ti_cpu):
    sim = make_solver(two_phase_box(2))
    sim.step()
    v = sim.v.to_numpy()
    v[17, 0] = np.nan  # all particles are fluid here
    sim.v.from_numpy(v)
    with pytest.raises(NumericalFailure, match="non-finite"):
        sim.step()


def test_density_error_bound_raises(ti_cpu):
    """Particles squeezed together: the summation density exceeds the bound at the first check."""
    setup = two_phase_box(2)
    setup.x[:, 0] = 0.5 + 0.8 * (setup.x[:, 0] - 0.5)  # 25 % denser along x (still within list capacity)
    sim = make_solver(setup)
    with pytest.raises(NumericalFailure, match="density error"):
        sim.step()


class CorruptedSolver(Solver):
    """Writes a NaN into one velocity before step 5: the solver's own checks must catch it."""

    def step(self):
        if self.steps == 4:
            v = self.v.to_numpy()
            v[np.flatnonzero(self.kind.to_numpy() == FLUID)[3], 0] = np.nan  # walls get their speed reset
            self.v.from_numpy(v)
        return super().step()


def test_runner_exit_3_keeps_last_good_state(tmp_path, monkeypatch):
    from tisph import cli

    monkeypatch.setattr(tisph.run, "Solver", CorruptedSolver)
    out = tmp_path / "out"
    code = cli.main(["run", "couette", "--set", "Lz=2", "--t-end", "0.1", "--output-interval", "0.002",
                     "--out", str(out), "--no-render", "--quiet"])
    assert code == 3
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed" and "non-finite" in summary["failure"]
    state = np.load(out / "state_last_good.npz")
    assert np.isfinite(state["v"]).all() and np.isfinite(state["x"]).all()
    assert 0 < int(state["step"]) < 5 and state["x"].shape == (200 + 60, 2)
