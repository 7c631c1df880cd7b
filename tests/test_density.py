"""Summation density (P7) on a uniform lattice in a fully periodic box: rho = rho0 within 0.1 %.

Measured |rho/rho0 - 1| (quintic spline, lattice sum): 2D 6.3e-5 (h = dx), 1.6e-4 (h = 1.5 dx);
3D 2.0e-5 (h = dx), 7.7e-5 (h = 1.5 dx).
"""
import numpy as np
import pytest

from builders import TWO_PHASES, make_solver, periodic_box, two_phase_box

# 3D at h = 1.5 dx needs L >= 3 supports = 13.5 dx: 14 particles per side
CASES = [(2, 1.0, None), (2, 1.5, 20), (3, 1.0, None), (3, 1.5, 14)]


@pytest.mark.parametrize("dim, h_factor, n_side", CASES)
def test_lattice_density(ti_cpu, dim, h_factor, n_side):
    if n_side is None:
        setup = two_phase_box(dim)  # the canonical box of the other tests: two phases, density ratio 2
    else:
        setup = periodic_box(dim, n_side, h_factor=h_factor, phases=TWO_PHASES, phase_of=lambda x: x[:, -1] > 0.5)
    sim = make_solver(setup)
    snap = sim.snapshot()
    rho0 = np.array([p.rho0 for p in TWO_PHASES])[snap["phase"]]
    assert set(snap["phase"]) == {0, 1}
    ratio = snap["rho"] / rho0
    print(f"dim {dim} h/dx {h_factor}: rho/rho0 - 1 = {ratio.mean() - 1:.3e}")
    np.testing.assert_allclose(ratio, 1.0, atol=1e-3)
    # every lattice site sees the same neighbourhood: rho/rho0 is uniform to round-off, both phases
    assert np.ptp(ratio) < 1e-12
    # V_i = 1 / sum_j W_ij = m_i / rho_i, and the volumes tile the unit box to the same 0.1 %
    np.testing.assert_allclose(snap["vol"], rho0 * setup.dx**dim / snap["rho"], rtol=1e-12)
    assert snap["vol"].sum() == pytest.approx(1.0, rel=1e-3)
    # one reference pressure for all phases (tisph/model/numerics.py): the two phases are at the same pressure
    assert np.ptp(snap["p"]) < 1e-12 * snap["p"].max()
