"""A fluid at rest stays at rest: lattice particles, zero velocity, 200 steps (f64).

On a lattice every particle sees a symmetric neighbourhood and both phases sit at the same pressure (one
p0 for all phases), so the forces cancel to round-off; with walls the dummy particles take the fluid's
pressure and density (Adami et al. 2012), so the wall layers do not push either. Measured max speed after
200 steps: ~1e-16 or below (periodic and shear box).
"""
import numpy as np
import pytest

from builders import couette_solver, make_solver, two_phase_box

STEPS = 200


def assert_stays_at_rest(sim):
    for _ in range(STEPS):
        sim.step()
    speed = np.linalg.norm(sim.snapshot()["v"][sim.snapshot()["kind"] == 0], axis=1).max()
    print(f"max speed after {STEPS} steps: {speed:.2e}")
    assert sim.steps == STEPS and sim.t > 0
    assert speed < 1e-10


@pytest.mark.parametrize("dim", [2, 3])
def test_periodic_two_phase_box_stays_at_rest(ti_cpu, dim):
    assert_stays_at_rest(make_solver(two_phase_box(dim)))


@pytest.mark.parametrize("dim, overrides", [(2, {}), (3, {"Ly": 0.5})])
def test_shear_box_with_resting_walls_stays_at_rest(ti_cpu, dim, overrides):
    _, sim = couette_solver(dim, Lz=2.0, **overrides)  # the geometry of test_couette.py
    sim.set_live(u_wall=0.0)
    sim.refresh()
    assert_stays_at_rest(sim)


def test_particles_on_the_mirror_planes_stay_finite(ti_cpu):
    """A 3D lattice whose first and last y layers lie exactly on the two symmetry planes: each of those
    particles meets its own mirror image at r = 0, where (dW/dr)/r is 0/0 unless written as its limit
    (Kernel.f). Their image also doubles their own W(0) in the density sum (+~50 % here), so the density
    bound is lifted to 1. Ten steps: every velocity finite (the solver's non-finite check raises otherwise),
    and the flow stays symmetric about the planes (v_y = 0 on them to round-off)."""
    from tisph.model.setup import FLUID, Phase, Setup, lattice

    n_side, dx = 10, 0.1
    x = lattice(np.zeros(3), np.ones(3), dx)
    x[:, 1] -= 0.5 * dx  # y layers at 0, dx, ..., 1 - dx: the first and last on the planes
    lo, hi = np.zeros(3), np.array([1.0, 1.0 - dx, 1.0])
    setup = Setup(dim=3, dx=dx, h_factor=1.0, box_lo=lo, box_hi=hi, axes=("periodic", "mirror", "periodic"),
                  x=x, phase=np.zeros(len(x), int), kind=np.full(len(x), FLUID), phases=(Phase(1.0, 0.1),))
    sim = make_solver(setup, density_error_bound=1.0)
    assert np.sum(np.isclose(x[:, 1], 0.0) | np.isclose(x[:, 1], 1.0 - dx)) == 2 * n_side**2
    for _ in range(10):
        sim.step()
    snap = sim.snapshot()
    on_plane = np.isclose(snap["x"][:, 1], 0.0, atol=1e-12) | np.isclose(snap["x"][:, 1], 1.0 - dx, atol=1e-12)
    assert np.isfinite(snap["v"]).all() and on_plane.sum() == 2 * n_side**2
    assert np.abs(snap["v"][on_plane, 1]).max() < 1e-12
