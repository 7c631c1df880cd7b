"""Conservation by the pair forces (P8, P9) in a fully periodic box, two phases (density ratio 2,
viscosity contrast 10), jittered particles with random velocities.

- Linear momentum: both (P8) and (P9) are antisymmetric in i <-> j, so sum_i m_i a_i = 0 and the total
  momentum is conserved to round-off (measured: |sum m a| / sum |m a| ~ 1e-16, drift over 100 steps
  ~ 1e-16 of sum m |v|).
- Angular momentum: the (P8) pressure force of a pair acts along r_ij (central), so it conserves angular
  momentum exactly; checked on an isolated cluster (no pair crosses a periodic boundary) with zero
  viscosity. The (P9) viscous force acts along v_i - v_j, which is not central: for a rigid rotation
  v_i - v_j = Omega x r_ij is perpendicular to r_ij and the pair torque r_ij x F_ij does not vanish, so
  (P9) does not conserve angular momentum (a known property of this SPH viscosity; not asserted here).
"""
import numpy as np
import pytest

from builders import UNIT_FACTORS, make_solver, two_phase_box
from tisph.model.setup import FLUID, Phase, Setup, lattice


def random_velocity(amplitude):
    return lambda x, rng: amplitude * rng.normal(size=x.shape)


def particle_mass(sim, snap):
    return sim.mass.to_numpy()[snap["phase"]]


@pytest.mark.parametrize("dim", [2, 3])
def test_linear_momentum(ti_cpu, dim):
    sim = make_solver(two_phase_box(dim, jitter=0.05, velocity=random_velocity(0.1), seed=dim),
                      density_error_bound=0.5)
    snap = sim.snapshot()
    m = particle_mass(sim, snap)
    force = m[:, None] * snap["acc"]
    assert np.abs(force.sum(axis=0)).max() < 1e-13 * np.abs(force).sum()
    p_start, ke_start = sim.measure()["momentum"], sim.measure()["kinetic_energy"]
    scale = np.sum(m * np.linalg.norm(snap["v"], axis=1))
    np.testing.assert_allclose(p_start, (m[:, None] * snap["v"]).sum(axis=0), atol=1e-14 * scale)
    for _ in range(100):
        sim.step()
    end = sim.measure()
    drift = np.abs(end["momentum"] - p_start).max() / scale
    print(f"dim {dim}: momentum drift / sum m|v| = {drift:.2e}, kinetic energy {ke_start:.4g} -> "
          f"{end['kinetic_energy']:.4g}")
    assert drift < 1e-12
    assert abs(end["kinetic_energy"] / ke_start - 1) > 0.01  # the forces did act


def cluster(dim):
    """A jittered ball of particles of radius 0.3 in a periodic box of side 1.2: > 1 support from its
    periodic images even after the short runs below, so all pair displacements are the plain x_i - x_j."""
    rng = np.random.default_rng(11)
    dx, length = 0.1 if dim == 3 else 0.05, 1.2
    x = lattice(np.zeros(dim), np.full(dim, length), dx)
    x = x[np.linalg.norm(x - length / 2, axis=1) < 0.3]
    x = x + 0.2 * dx * rng.uniform(-1, 1, x.shape)
    phase = (x[:, 0] > length / 2).astype(int)
    v = 0.5 * rng.normal(size=x.shape)
    return Setup(dim=dim, dx=dx, h_factor=1.0, box_lo=np.zeros(dim), box_hi=np.full(dim, length),
                 axes=("periodic",) * dim, x=x, phase=phase, kind=np.full(len(x), FLUID),
                 phases=(Phase(1.0, 0.0), Phase(2.0, 0.0)), v=v)


def cross(a, b):
    return np.cross(a, b) if a.shape[-1] == 3 else a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


@pytest.mark.parametrize("dim", [2, 3])
def test_pressure_forces_conserve_angular_momentum(ti_cpu, dim):
    # the ball spreads (low density at its rim); 20 steps of the unit factors keep it clear of its images
    sim = make_solver(cluster(dim), factors=UNIT_FACTORS, density_error_bound=0.99)
    centre = np.full(dim, 0.6)

    def torque_and_momentum():
        snap = sim.snapshot()
        m, r = particle_mass(sim, snap), snap["x"] - centre
        torque = cross(r, m[:, None] * snap["acc"])
        ang = cross(r, m[:, None] * snap["v"])
        t_scale = np.sum(np.linalg.norm(r, axis=1) * m * np.linalg.norm(snap["acc"], axis=1))
        a_scale = np.sum(np.linalg.norm(r, axis=1) * m * np.linalg.norm(snap["v"], axis=1))
        return torque.sum(axis=0), t_scale, ang.sum(axis=0), a_scale

    torque, t_scale, ang_start, a_scale = torque_and_momentum()
    assert np.abs(torque).max() < 1e-13 * t_scale
    for _ in range(20):
        sim.step()
    torque, t_scale, ang_end, _ = torque_and_momentum()
    assert np.abs(torque).max() < 1e-13 * t_scale
    drift = np.abs(ang_end - ang_start).max() / a_scale
    print(f"dim {dim}: angular momentum drift / sum |r| m |v| = {drift:.2e}")
    assert drift < 1e-12
    assert np.linalg.norm(sim.snapshot()["x"] - centre, axis=1).max() < 1.2 - 0.3 - 3 * sim.setup.dx
