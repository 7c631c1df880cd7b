"""Surface tension (tisph/sph/interface.py, paper P10): curvature operators, drop curvature, Laplace jump, momentum.

Set-ups: a drop of radius R = 1 centred in a fully periodic box of side 3 (builders.periodic_box), or the
static_drop scene through the runner. Tolerances are measured values with a modest margin; each test
comments what it measured (CPU, f64).
"""
import math

import numpy as np
import pytest

from builders import UNIT_FACTORS, make_solver, periodic_box
from tisph.app.run import RunRequest, run
from tisph.model.setup import Phase
from tisph.scenes.drops import capillary_mode_2d
from tisph.sph.interface import InterfaceTerms
from tisph.sph.solver import init_taichi

L = 3.0  # box side; the drop (R = 1) sits at the box centre C0 unless moved
RES = {2: 20, 3: 10}  # R / dx of the lattice drops (task: 20 in 2D, 10 in 3D)


def drop_setup(dim, res, centre=None, jitter=0.0, eta=0.1, seed=0):
    """Two-phase periodic box: phase 1 (drop, at its Laplace pressure) inside |x - centre| < 1."""
    c0 = np.full(dim, L / 2) if centre is None else np.asarray(centre, float)
    st = periodic_box(dim, int(round(L * res)), length=L, jitter=jitter, seed=seed,
                      phases=(Phase(1.0, eta), Phase(1.0, eta, pressure=dim - 1.0)),
                      phase_of=lambda x: np.linalg.norm(x - c0, axis=1) < 1.0)
    st.alpha, st.capillary_pressure = 1.0, dim - 1.0
    return st


class Drop:
    """A solver on a lattice drop (default tangential curvature) plus a reproducing-scheme InterfaceTerms on
    the same particles; positions can be replaced (by particle id) and the interface fields overwritten."""

    def __init__(self, dim):
        init_taichi("cpu", "f64")
        self.dim, self.c0 = dim, np.full(dim, L / 2)
        self.setup = drop_setup(dim, RES[dim])
        self.sim = make_solver(self.setup)
        self.terms = {"tangential": self.sim.interface, "reproducing": InterfaceTerms(self.sim, "reproducing")}
        self.lattice = self.setup.x.copy()

    def place(self, x_by_pid):
        """New positions (indexed by particle id): cell sort, neighbour lists, volumes, colour gradient."""
        s = self.sim
        s.x.from_numpy(x_by_pid[s.pid.to_numpy()])
        s.grid.sort()
        s.grid.build()
        s.fluid.density()
        for t in self.terms.values():
            t.colour_gradient()

    def state(self):
        """Positions (sorted order), orientation sigma (+1 drop, -1 bulk) and the 'inner' mask of particles
        whose kernel support does not cross the periodic boundary (so x - c0 is continuous there)."""
        s = self.sim
        x = s.x.to_numpy()
        sigma = np.where(s.phase.to_numpy() == 1, 1.0, -1.0)
        inner = np.all(np.abs(x - self.c0) < L / 2 - s.numerics.support, axis=1)
        return x, sigma, inner

    def curvature_of(self, scheme, normal, has_normal):
        """Curvature of a prescribed normal field (alpha = 0: the force kernel adds nothing)."""
        t, s = self.terms[scheme], self.sim
        t.normal.from_numpy(normal)
        t.has_normal.from_numpy(has_normal.astype(np.int32))
        members = np.nonzero(has_normal)[0].astype(np.int32)
        t.members.from_numpy(np.r_[members, np.zeros(s.n - len(members), np.int32)])
        t.n_members[None] = len(members)
        s.set_live(alpha=0.0)
        t.curvature_and_force()
        s.set_live(alpha=1.0)
        return t.curvature.to_numpy()


@pytest.fixture(scope="module", params=[2, 3], ids=["2d", "3d"])
def drop(request):
    yield Drop(request.param)


# ---- 1. the divergence operators on prescribed normal fields --------------------------------------------

def test_reproducing_divergence_exact_for_linear_field(drop):
    """n = c (x - x0) (oriented per phase, as the colour-gradient normals are) on a disordered particle set:
    the reproducing operator returns d c to round-off (numerator = c * denominator, pair by pair)."""
    rng = np.random.default_rng(1)
    dx = 1.0 / RES[drop.dim]
    drop.place(drop.lattice + 0.3 * dx * rng.uniform(-1, 1, drop.lattice.shape))
    x, sigma, inner = drop.state()
    c = 0.7
    kappa = drop.curvature_of("reproducing", sigma[:, None] * c * (x - drop.c0), np.ones(len(x), bool))
    assert inner.sum() > 100
    err = np.abs(sigma * kappa - drop.dim * c)[inner]
    print(f"\n{drop.dim}D reproducing, n = c r on a jittered set: max relative error {err.max() / (drop.dim * c):.1e}")
    assert err.max() < 1e-12 * drop.dim * c  # measured 1.2e-15
    # control: the other scheme is not exact for this field (the test can tell them apart)
    kappa_t = drop.curvature_of("tangential", sigma[:, None] * c * (x - drop.c0), np.ones(len(x), bool))
    assert np.abs(sigma * kappa_t - drop.dim * c)[inner].max() > 1e-3


def test_tangential_curvature_of_unit_radial_field(drop):
    """n = r/|r| on the lattice: kappa = (d - 1)/|r|, with every particle carrying a normal and also when only
    a band |r - R| < 2h does (about the colour-gradient band: the truncation that biases the reproducing
    scheme, whose band-mean error is printed for comparison: measured +10 % (2D), +6.5 % (3D))."""
    drop.place(drop.lattice)
    x, sigma, inner = drop.state()
    r = np.linalg.norm(x - drop.c0, axis=1)
    normal = sigma[:, None] * (x - drop.c0) / r[:, None]
    h = drop.sim.numerics.h
    exact = (drop.dim - 1) / r
    shell = inner & (r > 0.6) & (r < 1.4)
    kappa = drop.curvature_of("tangential", normal, np.ones(len(x), bool))
    err_full = np.abs(sigma * kappa / exact - 1)[shell].max()
    band = np.abs(r - 1.0) < 2.0 * h
    core = band & inner & (np.abs(r - 1.0) < h)  # the outer half of the band sees a one-sided normal set
    kappa_b = drop.curvature_of("tangential", normal, band)
    err_band = np.abs(sigma * kappa_b / exact - 1)[core].max()
    kappa_r = drop.curvature_of("reproducing", normal, band)
    bias_rep = np.mean((sigma * kappa_r / exact - 1)[band & inner])
    print(f"\n{drop.dim}D unit radial field, tangential: max error {err_full:.2e} (all normals), {err_band:.2e} "
          f"(band, |r - R| < h); reproducing band mean error {bias_rep:+.2%}")
    # measured: all normals 1.7e-3 (2D), 1.7e-5 (3D); band core 8.1e-3 (2D), 1.6e-2 (3D)
    assert err_full < 5e-3
    assert err_band < {2: 0.015, 3: 0.03}[drop.dim]
    assert 0.03 < bias_rep < 0.15  # the reproducing scheme's band bias docs/validation.md documents (+6 to +10 %)


# ---- 2. curvature from the real colour-gradient normals --------------------------------------------------

def test_lattice_drop_curvature(drop):
    """Colour-gradient normals of the lattice drop, default (tangential) curvature: the area-weighted mean
    of the oriented curvature over all particles with a normal (both phases) is (d - 1)/R."""
    drop.place(drop.lattice)
    t = drop.terms["tangential"]
    t.curvature_and_force()
    has = t.has_normal.to_numpy() == 1
    kappa, area = t.curvature.to_numpy()[has], t.area.to_numpy()[has]
    sigma = np.where(drop.sim.phase.to_numpy()[has] == 1, 1.0, -1.0)
    mean = np.sum(sigma * kappa * area) / area.sum()
    exact = drop.dim - 1.0
    area_exact = 2 * math.pi if drop.dim == 2 else 4 * math.pi
    print(f"\n{drop.dim}D lattice drop: area-weighted kappa {mean:.4f} vs {exact}, "
          f"total area {area.sum():.4f} vs {area_exact:.4f}")
    # measured: kappa +0.31 % (2D, R/dx = 20), -0.48 % (3D, R/dx = 10); area +1.7 % (2D), +1.1 % (3D).
    # Per particle the curvature is very noisy on a lattice (staircase normals up to 25 deg off radial);
    # only the area-weighted mean, which sets the Laplace jump, is accurate.
    assert abs(mean / exact - 1) < 0.01
    assert abs(area.sum() / area_exact - 1) < 0.03


# ---- 3. and 5. static drops through the runner -----------------------------------------------------------

def run_static(tmp_path, res, t_end, **overrides):
    code, summary = run(RunRequest("static_drop", dim=2, res=res, t_end=t_end, overrides=overrides,
                                   out=str(tmp_path / "run"), render=False, quiet=True))
    assert code == 0 and summary["status"] == "ok", summary
    return summary


def test_laplace_jump_coarse(tmp_path):
    """2D, R/dx = 10, t_end = 1 (time mean over the second half): measured 0.9953 (-0.47 %), std 0.66 %."""
    s = run_static(tmp_path, 10, 1.0)
    print(f"\nLaplace jump R/dx = 10: {s['laplace_dp']:.4f} (error {s['laplace_rel_error']:.3%}), "
          f"std {s['laplace_dp_std_rel']:.3%}, spurious speed {s['max_spurious_speed']:.3g}")
    assert s["laplace_rel_error"] < 0.015
    assert 0 < s["laplace_rel_error_se"] < s["laplace_dp_std_rel"]  # the mean's error, below the fluctuation
    assert s["max_spurious_speed"] < 0.005 * 10.0  # 0.5 % of the capillary velocity alpha/eta = 10 (La = 100);
    # measured 0.031


def test_density_ratio_10_static_drop(tmp_path):
    """rho_drop / rho_bulk = 10, R/dx = 10, t_end = 1: stable, jump of the right sign and size. Measured
    1.160 (+16 %), volume drift -1.1e-4; at R/dx = 15 +8.3 % with a 25 % acoustic ringing (std), so the
    mean over so short a run is only a sanity check."""
    s = run_static(tmp_path, 10, 1.0, density_ratio="10")
    print(f"\ndensity ratio 10: Laplace jump {s['laplace_dp']:.4f} (error {s['laplace_rel_error']:.3%}), "
          f"spurious speed {s['max_spurious_speed']:.3g}, volume drift {s['drop_volume_rel_drift']:.2e}")
    assert s["laplace_dp"] > 0
    assert s["laplace_rel_error"] < 0.25
    assert abs(s["drop_volume_rel_drift"]) < 1e-3


# ---- 4. momentum with surface tension --------------------------------------------------------------------

def test_surface_force_momentum():
    init_taichi("cpu", "f64")
    st = drop_setup(2, 10, centre=(1.37, 1.61))  # off the lattice symmetry: no net force by symmetry
    sim = make_solver(st, factors=UNIT_FACTORS)  # the 100 steps its bound was measured with
    mass = sim.mass.to_numpy()[sim.phase.to_numpy()][:, None]
    total = mass * sim.acc.to_numpy()
    sim.set_live(alpha=0.0)
    sim.refresh()
    fluid = mass * sim.acc.to_numpy()
    sim.set_live(alpha=1.0)
    sim.refresh()
    surface = total - fluid
    net_fluid = np.linalg.norm(fluid.sum(0)) / np.linalg.norm(fluid, axis=1).sum()
    net_surface = np.linalg.norm(surface.sum(0)) / np.linalg.norm(surface, axis=1).sum()
    for _ in range(100):
        sim.step()
    m = sim.measure()
    mv = np.linalg.norm(mass * sim.v.to_numpy(), axis=1).sum()
    p_rel = np.linalg.norm(m["momentum"]) / mv
    print(f"\nnet fluid force {net_fluid:.2e}, net surface force {net_surface:.2e} (of sum |F|), "
          f"momentum after 100 steps {p_rel:.2e} of sum m|v| (t = {sim.t:.3g})")
    assert net_fluid < 1e-12
    # measured: fluid 1.4e-15 (pairwise antisymmetric), surface 3.7e-4 (P10 is per particle, not pairwise),
    # momentum 7.3e-3 of sum m|v| after 100 steps
    assert net_surface < 2e-3
    assert p_rel < 0.03


# ---- 6. the reference of the oscillating drop ------------------------------------------------------------

def test_viscous_capillary_mode_limits():
    """capillary_mode_2d against its two analytic limits. Between them (e.g. La = 1000, the oscillating_drop
    default) no closed form exists: there the SPH run is the independent check (validate's oscillating-drop-2d
    row, docs/validation.md), so no number of the function's own output is pinned here."""
    w0 = math.sqrt(6.0 / 2.0)
    s = capillary_mode_2d(2, 1.0, 1.0, 1e-7, 1e-7)
    assert abs(s.imag / w0 - 1) < 1e-3 and -s.real < 1e-3  # nearly inviscid: Lamb
    nu = 1e-3
    s = capillary_mode_2d(2, 1.0, 1e-6, nu, 1e-9)  # free drop: gamma -> 2 n (n - 1) nu = 4 nu
    assert abs(-s.real / (4 * nu) - 1) < 0.03 and abs(s.imag / math.sqrt(6.0) - 1) < 1e-3
