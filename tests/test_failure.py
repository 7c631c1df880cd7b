"""Numerical failure: every check of Solver.check on constructed bad states (speed, non-finite, wall, density,
negative surfactant), NaN detection in Solver.step, and the runner's exit code 3 with state_last_good.npz."""
import json

import numpy as np
import pytest

import tisph.app.run
from builders import couette_solver, make_solver, scene_setup, scene_solver, two_phase_box
from tisph.model.setup import FLUID
from tisph.sph.solver import GAMMA_CHECK_EVERY, NumericalFailure, Solver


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


def test_list_overflow_stops_the_run(ti_cpu):
    """Particles squeezed to half the spacing (4x the lattice density, 2D): a particle sees ~4 x 24 neighbours,
    more than the row capacity (72), and the build raises NeighbourOverflow naming both counts; a row is never
    cut short silently."""
    from tisph.model.grid import row_capacity
    from tisph.sph.neighbors import NeighbourOverflow

    setup = two_phase_box(2)
    setup.x = 0.5 + 0.5 * (setup.x - 0.5)
    capacity = row_capacity(2, 3.0 * setup.dx, setup.dx)
    with pytest.raises(NeighbourOverflow, match=rf"a particle has \d+ neighbours, above the list capacity {capacity}"):
        make_solver(setup, density_error_bound=10.0)  # the first list build, in the constructor's refresh()


class OverflowingSolver(Solver):
    """Raises NeighbourOverflow (as the list build does) at step 5."""

    def step(self):
        if self.steps == 4:
            from tisph.sph.neighbors import NeighbourOverflow

            raise NeighbourOverflow("a particle has 999 neighbours, above the list capacity 72")
        return super().step()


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

    monkeypatch.setattr(tisph.app.run, "Solver", CorruptedSolver)
    out = tmp_path / "out"
    code = cli.main(["run", "couette", "--set", "Lz=2", "--t-end", "0.1", "--output-interval", "0.002",
                     "--out", str(out), "--no-render", "--quiet"])
    assert code == 3
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed" and "non-finite" in summary["failure"]
    state = np.load(out / "state_last_good.npz")
    assert np.isfinite(state["v"]).all() and np.isfinite(state["x"]).all()
    assert 0 < int(state["step"]) < 5 and state["x"].shape == (200 + 60, 2)


def test_a_failed_drop_run_keeps_the_regime_it_reached(tmp_path, monkeypatch):
    """A drop run that fails (a NaN at step 5) reports, beside the failure, the regime of the rows written
    before it (tisph/analysis/regime.py), as the sweep's table does: a drop at rest after four steps is steady."""
    from tisph import cli

    monkeypatch.setattr(tisph.app.run, "Solver", CorruptedSolver)
    out = tmp_path / "out"
    code = cli.main(["run", "shear_drop", "--res", "5", "--set", "Lx=3", "--set", "Lz=3", "--t-end", "0.1",
                     "--output-interval", "1e-4", "--out", str(out), "--no-render", "--quiet"])
    summary = json.loads((out / "summary.json").read_text())
    assert code == 3 and summary["status"] == "failed" and summary["regime"] == "steady"


def test_runner_exit_3_on_a_list_overflow(tmp_path, monkeypatch):
    """A list overflow ends the run as a numerical failure: exit 3, the message in summary.json, the last good
    state kept."""
    from tisph import cli

    monkeypatch.setattr(tisph.app.run, "Solver", OverflowingSolver)
    out = tmp_path / "out"
    code = cli.main(["run", "couette", "--set", "Lz=2", "--t-end", "0.1", "--out", str(out), "--no-render",
                     "--quiet"])
    summary = json.loads((out / "summary.json").read_text())
    assert code == 3 and summary["status"] == "failed" and "above the list capacity" in summary["failure"]
    assert int(np.load(out / "state_last_good.npz")["step"]) == 4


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
    _, values, setup = scene_setup("surfactant_diffusion", 2, 10, amplitude="0")
    sim = scene_solver(setup, values, density_error_bound=0.1)
    for _ in range(GAMMA_CHECK_EVERY - 1):
        sim.step()  # a healthy state passes the check
    mass = sim.surfactant.mass.to_numpy()
    i = int(np.argmax(mass))
    set_row(sim.surfactant.mass, i, -20.0 * mass[i])
    with pytest.raises(NumericalFailure, match=rf"^surfactant check: negative .* at step {GAMMA_CHECK_EVERY}"):
        sim.step()


@pytest.mark.parametrize("damage, message", [(-1e-6, "negative concentration Gamma_min = -"),
                                             (np.nan, "non-finite concentration Gamma")])
def test_surfactant_beyond_round_off_or_nan_is_caught(ti_cpu, damage, message):
    """The check itself, on the state after GAMMA_CHECK_EVERY healthy steps with one interface particle's m_s
    set to -1e-6 of the largest (negative beyond round-off: 1000 eps of f64 is 2e-13; a 5 % tolerance let it
    pass before) or to NaN (which every comparison let pass before)."""
    _, values, setup = scene_setup("surfactant_diffusion", 2, 10, amplitude="0")
    sim = scene_solver(setup, values)
    for _ in range(GAMMA_CHECK_EVERY):
        sim.step()
    sim.check()  # healthy: passes
    mass = sim.surfactant.mass.to_numpy()
    i = int(np.argmax(mass))
    set_row(sim.surfactant.mass, i, damage * mass[i])
    with pytest.raises(NumericalFailure, match=rf"^surfactant check: {message}"):
        sim.check()
