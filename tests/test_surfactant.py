"""Insoluble surfactant (tisph/sph/surfactant.py; paper P6, P10, P11, P14; Adami, Hu & Adams 2010).

Geometries are few on purpose: Taichi bakes n and the box into its kernels, so every new geometry is a new
compile (2D ~10 s, 3D ~35 s on 2 cores with a cold offline cache). Most 2D tests share the
surfactant_diffusion drop at res 10 (box 4, 1600 particles, linear isotherm, Marangoni compiled in).
"""
import dataclasses
import math
import types

import numpy as np
import pytest
import taichi as ti

from builders import disturb_shear_drop, record, scene_setup, scene_solver
from tisph.model.numerics import derive
from tisph.model.params import InputError
from tisph.model.setup import FLUID
from tisph.model.surfactant import LANGMUIR_GUARD, SurfactantModel
from tisph.scenes import SCENES
from tisph.scenes.surfactant_params import surfactant_model
from tisph.sph.solver import Solver, init_taichi
from tisph.sph.surfactant import SurfactantTerms

# the per-stage launchers; a fused step (Solver._cycle) compiles the passes into one kernel, tests/test_fused.py
SURFACTANT_KERNELS = ("seed", "hand_over", "concentration", "gradient", "transport", "_limiters", "_update", "_measure")
RES_2D = 10


# ---- helpers ---------------------------------------------------------------------------------------
def drop_2d(overrides=None, res=RES_2D):
    """The surfactant_diffusion drop (R = 1, box 4, periodic, at rest): scene, values, setup."""
    return scene_setup("surfactant_diffusion", 2, res, **(overrides or {}))


def paper_isotherm(setup):
    """Linear isotherm with beta = 1/3, alpha_hat = 1.5: alpha(Gamma0 = 1) = alpha0 = 1 (paper IV.C)."""
    return dataclasses.replace(setup.surfactant, alpha_hat=1.5 * setup.alpha, beta=1.0 / 3.0)


def solver(setup, density_error_bound=0.5):
    return Solver(setup, derive(setup), density_error_bound)


def index_of(sim, pid):
    """Current (cell-order) index of the particle with this id."""
    return int(np.flatnonzero(sim.pid.to_numpy() == pid)[0])


def launched(cls, names):
    """Kernels of cls (by method name) that were compiled, i.e. launched at least once, since ti.init
    (Kernel.compiled_kernels is emptied by ti.init and filled on the first launch)."""
    return {name for name in names if getattr(cls, name)._primal.compiled_kernels}


class BandTracker:
    """Which particles entered or left the interface band (has_normal changed) over a run."""

    def __init__(self, sim):
        self.sim = sim
        self.start = self.now()
        self.entered = np.zeros_like(self.start)
        self.left = np.zeros_like(self.start)

    def now(self):
        hn = np.zeros(self.sim.n, bool)
        hn[self.sim.pid.to_numpy()] = self.sim.interface.has_normal.to_numpy() == 1
        return hn

    def update(self, before):
        after = self.now()
        self.entered |= after & ~before
        self.left |= before & ~after
        return after


def run_tracked(sim, steps):
    """Steps the solver; returns the band tracker and the lowest Gamma of any interface particle after any
    step (the flux limiter of (P11) keeps m_s >= 0, so Gamma >= 0)."""
    band = BandTracker(sim)
    state, lowest = band.start, float("inf")
    for _ in range(steps):
        sim.step()
        state = band.update(state)
        lowest = min(lowest, sim.measure()["gamma_min"])
    return band, lowest


# ---- 1. exact conservation of sum m_s --------------------------------------------------------------
def test_conservation_2d_periodic_jittered(ti_cpu):
    """Jittered drop (0.15 dx), random Gamma in [0.5, 1.5], Marangoni on (beta = 1/3), a smooth periodic
    shear plus noise, 150 steps: sum m_s (stranded mass included) is conserved to round-off, while
    particles enter and leave the band. Injected mass on a bulk particle next to the band is handed over;
    on a particle at the drop centre (no interface neighbour) it stays stranded and is still counted.

    Measured: f64 relative change 2.2e-16; 25 particles left and 18 entered the band (253 at the start).
    The same kind of run in f32 (no injection, other seed) drifts by 1.5e-7 (not asserted here).
    """
    rng = np.random.default_rng(7)
    _, _, st = drop_2d()
    dx = st.dx
    st.x = st.x + 0.15 * dx * rng.uniform(-1.0, 1.0, st.x.shape)
    x, z = st.x[:, 0], st.x[:, 1]
    st.v = np.stack([np.sin(2 * np.pi * z / 4.0), 0.3 * np.cos(2 * np.pi * x / 4.0)], axis=1)
    st.v += 0.1 * rng.normal(size=st.x.shape)
    st.surfactant = paper_isotherm(st)
    st.gamma_init = 1.0 + 0.5 * rng.uniform(-1.0, 1.0, len(st.x))
    sim = solver(st)
    assert sim.has_surfactant and sim.surfactant.marangoni

    # inject: one particle at the centre (stranded), one just outside the band (handed over next step)
    r = np.linalg.norm(st.x, axis=1)
    snap = sim.snapshot()
    outside = (snap["has_normal"] == 0) & (r > 1.0)
    near = np.flatnonzero(outside & (np.abs(r - 1.0) < 2.5 * dx))
    near = near[np.argmax(r[near])]  # furthest out, but within the support of band particles
    centre = int(np.argmin(r))
    m_centre, m_near = 0.03, 0.02  # a band particle carries ~0.02
    mass = sim.surfactant.mass
    mass[index_of(sim, centre)] = m_centre
    mass[index_of(sim, near)] = m_near
    start = sim.measure()
    assert start["surfactant_stranded"] == pytest.approx(m_centre + m_near, rel=1e-15)
    total0 = start["surfactant_mass"]

    band, gamma_lowest = run_tracked(sim, 150)
    end = sim.measure()
    snap = sim.snapshot()
    fluid = snap["kind"] == FLUID
    drift = end["surfactant_mass"] / total0 - 1.0
    print(f"2D: sum m_s rel change {drift:.2e}; band: {band.start.sum()} at start, {band.left.sum()} left, "
          f"{band.entered.sum()} entered; stranded {end['surfactant_stranded']:.6g}")
    assert abs(drift) <= 1e-12
    assert band.left.sum() >= 5 and band.entered.sum() >= 3  # the motion did move particles across the band
    assert gamma_lowest >= 0.0
    # the centre particle kept its mass (stranded, counted); the near one handed all of its mass over
    assert snap["surfactant_mass"][centre] == m_centre and snap["has_normal"][centre] == 0
    assert snap["surfactant_mass"][near] == 0.0 or snap["has_normal"][near] == 1
    assert end["surfactant_stranded"] == pytest.approx(m_centre, rel=1e-12)
    # the total is the plain sum over all fluid particles, band or not
    assert end["surfactant_mass"] == pytest.approx(snap["surfactant_mass"][fluid].sum(), rel=1e-13)
    off_band = fluid & (snap["has_normal"] == 0)
    assert end["surfactant_stranded"] == pytest.approx(snap["surfactant_mass"][off_band].sum(), rel=1e-13)
    assert abs(end["gamma_max"] - start["gamma_max"]) > 1e-3  # Gamma did evolve


def test_conservation_3d_shear_half_box(ti_cpu):
    """3D shear box, half_y (mirror planes y = 0 and y = Ly/2), res 5, jittered, random Gamma, Marangoni
    on, initial shear profile v_x = G z plus noise, 100 steps: sum m_s conserved to round-off through the
    mirror pairs and the walls. Measured: f64 relative change -4.4e-16; 41 particles left and 39 entered the
    band (593 at the start)."""
    rng = np.random.default_rng(3)
    _, _, st = scene_setup("shear_drop", 3, 5, gamma0=1.0, Lx=3.0, Ly=3.2, Lz=3.0, half_y=True)
    assert st.axes == ("periodic", "mirror", "wall") and st.box_lo[1] == 0.0
    disturb_shear_drop(st, rng)
    sim = solver(st)
    assert sim.grid.mirror_axis == 1 and sim.surfactant.marangoni and sim.surfactant.coef[None].beta > 0
    start, m_start = sim.measure(), sim.snapshot()["surfactant_mass"]
    band, gamma_lowest = run_tracked(sim, 100)
    end, m_end = sim.measure(), sim.snapshot()["surfactant_mass"]
    drift = end["surfactant_mass"] / start["surfactant_mass"] - 1.0
    print(f"3D: sum m_s rel change {drift:.2e}; band: {band.start.sum()} at start, {band.left.sum()} left, "
          f"{band.entered.sum()} entered; stranded {end['surfactant_stranded']:.3g}")
    assert abs(drift) <= 1e-12
    assert band.left.sum() >= 5 and band.entered.sum() >= 3
    changed = np.abs(m_end - m_start)[band.start] > 0.01 * np.abs(m_start[band.start]).mean()
    assert changed.mean() > 0.5  # the fluxes were busy: measured 79 % of the band moved m_s by > 1 % of its mean
    assert gamma_lowest >= 0.0


# ---- 2. surface diffusion of a mode ----------------------------------------------------------------
def test_diffusion_decay_rate(ti_cpu):
    """cos(2 theta) mode on the drop at res 10 (Pe_s = 1, beta = 0), t = 0.25 (100 fluid steps of 2 surfactant
    sub-steps): the fitted decay rate matches k^2 D_s / R^2 = 4. Measured: 3.9866 (-0.34 %); tolerance 1 %.
    Mass drift 4e-16."""
    scene, values, st = drop_2d()
    sim = solver(st, values["density_error_bound"])
    history, out = record(scene, values, sim, 0.25)
    print(f"decay rate {out['decay_rate']:.5g} (exact {out['decay_rate_exact']:g}), rel error "
          f"{out['decay_rate_rel_error']:.2e}, mass drift {out['surfactant_mass_rel_drift']:.1e}")
    assert history[-1]["mode_amplitude"] < 0.5 * history[0]["mode_amplitude"]
    assert out["decay_rate_rel_error"] < 0.01
    assert abs(out["surfactant_mass_rel_drift"]) < 1e-13


def test_diffusion_in_substeps(ti_cpu):
    """Pe_s = 0.2 (D_s = 5): the diffusion limit (times its factor) is 7x below the fluid step, so each fluid
    step runs 7 surfactant sub-steps on its geometry. The decay rate k^2 D_s / R^2 = 20 must still come out
    (t = 0.05) and sum m_s stay constant. Measured: see the print."""
    scene, values, st = drop_2d({"Pe_s": "0.2"})
    sim = solver(st, values["density_error_bound"])
    dt, num = sim.next_dt(), sim.numerics
    assert dt == pytest.approx(min(num.limits(sim.v_max(), sim.alpha_max()).values()), rel=1e-12)  # no diffusion
    substeps = num.surfactant_substeps(dt)  # in the fluid step
    assert substeps == math.ceil(dt / (num.surfactant_factor * num.dt_surface_diffusion)) and substeps >= 5
    _, out = record(scene, values, sim, 0.05, every=1)
    print(f"{sim.steps} steps: decay rate {out['decay_rate']:.5g} (exact {out['decay_rate_exact']:g}), rel error "
          f"{out['decay_rate_rel_error']:.2e}, mass drift {out['surfactant_mass_rel_drift']:.1e}")
    assert out["decay_rate_exact"] == pytest.approx(20.0)
    assert abs(out["decay_rate_rel_error"]) < 0.02
    assert abs(out["surfactant_mass_rel_drift"]) < 1e-13


def _band_slope(sim):
    """Area-weighted slope d Gamma / d r across the interface band of the drop at rest (R = 1)."""
    snap = sim.snapshot()
    rim = (snap["kind"] == FLUID) & (snap["has_normal"] == 1)
    r, g, w = np.linalg.norm(snap["x"][rim], axis=1), snap["gamma"][rim], snap["area"][rim]
    dr = r - np.average(r, weights=w)
    return np.average((g - np.average(g, weights=w)) * dr, weights=w) / np.average(dr * dr, weights=w)


@pytest.mark.slow
def test_normal_diffusion_smooths_across_the_band(ti_cpu):
    """The D_n term (P11's normal part) acts across the interface band only. Seeded Gamma = 1 + 0.3 (r - R)/dx,
    uniform along the interface, 100 steps (t = 0.25, Pe_s = 1): with D_n = D_s the across-band slope decays
    (measured: to 0.015 of its start; the band is ~4 dx wide, so its lowest mode decays at ~D_n (pi/0.4)^2),
    with D_n = 0 it stays (1.008). Sum m_s is conserved either way."""
    remaining = {}
    for ratio in (0.0, 1.0):
        _, _, st = drop_2d({"D_n_ratio": str(ratio), "amplitude": "0"})
        r = np.linalg.norm(st.x, axis=1)
        st.gamma_init = 1.0 + 0.3 * (r - 1.0) / st.dx
        sim = solver(st)
        start, m0 = _band_slope(sim), sim.measure()["surfactant_mass"]
        for _ in range(100):
            sim.step()
        remaining[ratio] = _band_slope(sim) / start
        assert abs(sim.measure()["surfactant_mass"] / m0 - 1.0) < 1e-13
    print(f"across-band slope left after t = {sim.t:.3g}: "
          f"D_n = 0: {remaining[0.0]:.3f}, D_n = D_s: {remaining[1.0]:.3f}")
    assert remaining[1.0] < 0.4 and remaining[0.0] > 0.7


# ---- 3. isotherms ----------------------------------------------------------------------------------
LINEAR = SurfactantModel(gamma0=1.0, diffusivity=0.1, normal_diffusivity=0.1, alpha_hat=1.5, beta=1.0 / 3.0)
LANGMUIR = SurfactantModel(gamma0=1.0, diffusivity=0.1, normal_diffusivity=0.1, isotherm="langmuir",
                           alpha_hat=1.5, elasticity=0.05, gamma_inf=3.0)
LANGMUIR_STRONG = dataclasses.replace(LANGMUIR, elasticity=0.5)  # alpha reaches 0 below Gamma_inf


def test_isotherms_numpy():
    g = np.array([0.0, 1.0, 2.5, 3.0, 3.5, 100.0])
    np.testing.assert_allclose(LINEAR.alpha(g), [1.5, 1.0, 1.5 * (1 - 2.5 / 3), 0.0, 0.0, 0.0], atol=1e-15)
    assert LINEAR.alpha(1.0) == pytest.approx(1.0)
    # Langmuir: alpha_hat [1 + E ln(1 - Gamma/Gamma_inf)]; at and beyond Gamma_inf guarded (finite, >= 0)
    a = LANGMUIR.alpha(g)
    assert np.all(np.isfinite(a)) and np.all(a >= 0.0)
    np.testing.assert_allclose(a[:3], 1.5 * (1 + 0.05 * np.log(1 - g[:3] / 3.0)), rtol=1e-14)
    floor = 1.5 * (1 + 0.05 * np.log(LANGMUIR_GUARD))
    assert floor > 0
    np.testing.assert_allclose(a[3:], floor, rtol=1e-9)
    # strong elasticity: clipped at 0 before Gamma_inf, and monotone non-increasing everywhere
    s = LANGMUIR_STRONG.alpha(np.linspace(0.0, 5.0, 501))
    assert np.all(np.isfinite(s)) and s.min() == 0.0 and np.all(np.diff(s) <= 1e-15)
    zero_at = 3.0 * (1 - np.exp(-2.0))  # 1 + 0.5 ln(1 - Gamma/3) = 0
    assert LANGMUIR_STRONG.alpha(zero_at - 1e-3) > 0.0 and LANGMUIR_STRONG.alpha(zero_at + 1e-3) == 0.0


@ti.kernel
def _evaluate_isotherm(terms: ti.template(), g: ti.types.ndarray(), a: ti.types.ndarray(),
                       slope: ti.types.ndarray()):
    for i in range(g.shape[0]):
        r = terms.isotherm(g[i])
        a[i], slope[i] = r[0], r[1]


@pytest.mark.parametrize("model", [LINEAR, LANGMUIR, LANGMUIR_STRONG], ids=["linear", "langmuir", "langmuir-E0.5"])
def test_isotherm_taichi_matches_numpy(ti_cpu, model):
    """SurfactantTerms.isotherm (ti.func) against SurfactantModel.alpha, and its slope against a centred
    difference of the numpy isotherm (0 where alpha is clipped)."""
    fake = types.SimpleNamespace(n=4, dim=2, real=ti.f64, setup=types.SimpleNamespace(dx=0.1))
    terms = SurfactantTerms(fake, model)
    g = np.concatenate([np.linspace(-0.5, 4.0, 91), [2.999999, 3.0, 10.0]])
    a, slope = np.zeros_like(g), np.zeros_like(g)
    _evaluate_isotherm(terms, g, a, slope)
    np.testing.assert_allclose(a, model.alpha(g), rtol=1e-13, atol=1e-15)
    assert np.all(np.isfinite(slope)) and np.all(slope <= 0.0)
    smooth = (np.abs(g - 3.0) > 0.05) & (g < 3.0) & (a > 1e-3)
    eps = 1e-6
    fd = (model.alpha(g + eps) - model.alpha(g - eps)) / (2 * eps)
    np.testing.assert_allclose(slope[smooth], fd[smooth], rtol=1e-6)
    assert np.all(slope[a == 0.0] == 0.0)
    if model.isotherm == "linear":
        np.testing.assert_allclose(slope[a > 0], -model.alpha_hat * model.beta)


# ---- 4. scene parameters -> model ------------------------------------------------------------------
def _values(**overrides):
    return SCENES["shear_drop"].resolve(overrides)


def test_surfactant_model_parameters():
    assert surfactant_model(_values(), 5.0, 0.1) is None  # gamma0 = 0: clean
    model = surfactant_model(_values(gamma0=1.0), 5.0, 0.1)  # paper: beta = 1/3, alpha_hat = 1.5 alpha0
    assert model.alpha_hat == pytest.approx(7.5) and model.alpha(1.0) == pytest.approx(5.0, rel=1e-12)
    assert model.normal_diffusivity == pytest.approx(0.1) and model.marangoni
    for bad in (dict(gamma0=1.0, beta=0.5), dict(gamma0=1.0, alpha_hat_ratio=2.0), dict(gamma0=3.0)):
        with pytest.raises(InputError) as err:
            surfactant_model(_values(**bad), 5.0, 0.1)
        assert "alpha_hat_ratio" in str(err.value) and "beta" in str(err.value)
    with pytest.raises(InputError, match="alpha_hat_ratio"):  # through the scene
        SCENES["shear_drop"].build(_values(gamma0=1.0, beta=0.2), 2, 10)
    # Langmuir: E from alpha_hat_ratio so that alpha(gamma0) = alpha0
    for g0, ratio, g_inf in ((1.0, 1.5, 3.0), (0.5, 4.0, 0.8), (2.0, 1.1, 10.0)):
        lm = surfactant_model(_values(gamma0=g0, isotherm="langmuir", alpha_hat_ratio=ratio, gamma_inf=g_inf),
                              2.0, 0.1)
        assert lm.isotherm == "langmuir" and lm.elasticity > 0
        assert lm.alpha_hat == pytest.approx(2.0 * ratio)
        assert lm.alpha(g0) == pytest.approx(2.0, rel=1e-12)
    with pytest.raises(InputError, match="gamma_inf"):
        surfactant_model(_values(gamma0=3.0, isotherm="langmuir"), 2.0, 0.1)


# ---- 5. uniform Gamma on a static drop -------------------------------------------------------------
def _rest_run(st, steps):
    sim = solver(st)
    speeds = []
    for _ in range(steps):
        sim.step()
        speeds.append(sim.measure()["max_speed"])
    return sim, np.array(speeds)


def test_uniform_gamma_static_drop(ti_cpu):
    """Uniform Gamma0 = 1 on the drop at rest (beta = 1/3, alpha_hat = 1.5, so alpha = 1 as in the clean
    drop; Pe_s = 10), 200 steps (t = 0.5): Gamma stays uniform and the spurious currents stay those of the
    clean drop (no systematic Marangoni flow). The clean run launches no surfactant kernel, the other all.
    Measured: area-weighted Gamma mean 1.013 (the lattice relaxes, total area -1.3 %, m_s fixed), std 5.1e-2,
    max-min 0.21 (a smooth low-mode pattern driven by the area noise of the spurious currents; with the
    particles frozen it decays at ~k^2 D_s, k = 2); max speed (t > 0.25) 5.9e-2 vs 5.8e-2 clean, ratio 1.02.
    Gamma_max: particle 1.116, kernel-averaged 1.029 (the band-edge spikes averaged out)."""
    _, _, st = drop_2d(dict(Pe_s=10.0, amplitude=0.0))
    st.surfactant = paper_isotherm(st)
    sim, speed_s = _rest_run(st, 200)
    # the step's passes run inside Solver._cycle; measure() brings Gamma up to date (concentration) and sums
    assert launched(SurfactantTerms, SURFACTANT_KERNELS) == {"seed", "concentration", "_measure"}
    snap = sim.snapshot()
    rim = (snap["kind"] == FLUID) & (snap["has_normal"] == 1)
    g, w = snap["gamma"][rim], snap["area"][rim]
    mean = np.average(g, weights=w)
    std = np.sqrt(np.average((g - mean) ** 2, weights=w))
    spread = g.max() - g.min()
    end = sim.measure()

    init_taichi("cpu", "f64")  # fresh runtime
    _, _, clean = drop_2d(dict(Pe_s=10.0, amplitude=0.0))
    clean.surfactant = None
    sim_c, speed_c = _rest_run(clean, 200)
    assert not sim_c.has_surfactant and launched(SurfactantTerms, SURFACTANT_KERNELS) == set()
    late = slice(100, None)
    ratio = speed_s[late].max() / speed_c[late].max()
    print(f"uniform Gamma: mean {mean:.5f}, std {std:.2e}, max-min {spread:.3e}, alpha_min {end['alpha_min']:.4f}; "
          f"max speed (late half) surfactant {speed_s[late].max():.3e}, clean {speed_c[late].max():.3e}, "
          f"ratio {ratio:.3f}")
    assert abs(mean - 1.0) < 0.025
    assert std < 0.08 and spread < 0.35
    assert 0.8 < ratio < 1.25
    print(f"Gamma_max particle {end['gamma_max']:.4f}, kernel-averaged {end['gamma_max_smooth']:.4f}")
    assert end["gamma_max_smooth"] < end["gamma_max"] and end["gamma_max_smooth"] - mean < 0.5 * (g.max() - mean)


def test_smoothed_gamma_max_on_a_pattern(ti_cpu):
    """Gamma = 1 + 0.5 cos(2 theta) as seeded (m_s = Gamma A): the kernel-averaged maximum recovers the
    pattern's peak 1.5 (averaging over the support 3h = 0.3 R lowers it by a few per cent at most) and never
    exceeds the largest particle value; sum A is the circle's length and sum m_s / sum A the mean Gamma0.
    Measured: particle 1.4981, kernel-averaged 1.4938; length +1.0 %, mean 1.0000."""
    _, _, st = drop_2d({"amplitude": "0.5"})
    sim = solver(st)
    out = sim.measure()
    print(f"pattern peak 1.5: particle Gamma_max {out['gamma_max']:.4f}, kernel-averaged {out['gamma_max_smooth']:.4f}")
    assert 1.45 < out["gamma_max_smooth"] <= out["gamma_max"] + 1e-12
    print(f"interface length {out['interface_area']:.4f} (2 pi R = {2 * np.pi:.4f}), "
          f"mean Gamma {out['gamma_mean']:.4f}")
    assert out["interface_area"] == pytest.approx(2 * np.pi, rel=0.03)  # sum |grad c| V: the unit colour jump
    assert out["gamma_mean"] == pytest.approx(1.0, abs=0.01)  # the cos pattern averages out


# ---- 6. Marangoni direction ------------------------------------------------------------------------
def test_marangoni_direction(ti_cpu):
    """Gamma = 1 + 0.5 x on the circle (rich at +x), beta = 1/3: the Marangoni acceleration on interface
    particles is alpha'(Gamma) (I - n n) grad Gamma A / m, tangential, from surfactant-rich (low alpha) toward
    surfactant-poor (high alpha). Isolated by switching beta to 0 on the same state (the normal part
    alpha kappa n drops out of the tangential projection). Then 40 steps with beta = 1/3: the interface
    flows toward -x along the rim. Also: alpha on the particles is the numpy isotherm of their Gamma.
    Measured: tangential acceleration matches the formula to 5e-15 (grad Gamma is exact for a linear
    field); after 40 steps (t = 0.1) tangential speed toward low Gamma mean 0.040, std 0.049, 79 % of the
    rim particles positive (the drop also deforms: alpha varies 0.75..1.25, rms normal speed 0.10)."""
    _, _, st = drop_2d(dict(Pe_s=10.0, amplitude=0.0))
    model = paper_isotherm(st)
    st.surfactant = model
    st.gamma_init = 1.0 + 0.5 * st.x[:, 0]
    sim = solver(st)
    snap = sim.snapshot()
    rim = (snap["kind"] == FLUID) & (snap["has_normal"] == 1)
    np.testing.assert_allclose(snap["gamma"][rim], st.gamma_init[rim], rtol=1e-13)
    np.testing.assert_allclose(snap["alpha"][rim], model.alpha(snap["gamma"][rim]), rtol=1e-13)
    n = snap["normal"][rim]
    proj = np.eye(2)[None] - n[:, :, None] * n[:, None, :]

    def tangential(vec):
        return np.einsum("kab,kb->ka", proj, vec)

    acc_on = snap["acc"][rim]
    sim.surfactant.set_coefficients(dataclasses.replace(model, beta=0.0))
    sim.refresh()
    acc_off = sim.snapshot()["acc"][rim]
    marangoni = tangential(acc_on - acc_off)
    m = sim.mass.to_numpy()[snap["phase"][rim]]
    slope = -model.alpha_hat * model.beta
    expected = slope * tangential(np.tile([0.5, 0.0], (rim.sum(), 1))) * (snap["area"][rim] / m)[:, None]
    err = np.abs(marangoni - expected).max() / np.abs(expected).max()
    t_rich = tangential(np.tile([1.0, 0.0], (rim.sum(), 1)))  # tangential direction of grad Gamma
    along = np.einsum("ka,ka->k", marangoni, t_rich)
    clear = np.linalg.norm(t_rich, axis=1) > 0.3
    print(f"Marangoni acceleration vs formula: max rel error {err:.2e}; {clear.sum()} rim particles checked")
    assert err < 1e-9
    assert np.all(along[clear] < 0.0)  # toward low Gamma = toward high alpha

    sim.surfactant.set_coefficients(model)
    for _ in range(40):
        sim.step()
    snap = sim.snapshot()
    rim = (snap["kind"] == FLUID) & (snap["has_normal"] == 1)
    v, n = snap["v"][rim], snap["normal"][rim]
    t_poor = -(np.array([1.0, 0.0]) - n[:, :1] * n)  # -(I - n n) e_x: toward low Gamma
    t_poor /= np.maximum(np.linalg.norm(t_poor, axis=1), 1e-12)[:, None]
    u_t = np.einsum("ka,ka->k", v, t_poor)[np.abs(n[:, 0]) < 0.9]  # away from the poles (t flips there)
    print(f"after 40 steps (t = {sim.t:.3f}): tangential speed toward low Gamma mean {u_t.mean():.3e}, std "
          f"{u_t.std():.3e}, fraction > 0 {np.mean(u_t > 0):.2f} (of {len(u_t)}); rim mean v_x {v[:, 0].mean():.3e}")
    assert u_t.mean() > 0.5 * u_t.std()
    assert np.mean(u_t > 0) > 0.7
    assert v[:, 0].mean() < 0.0  # the surface moves from the rich pole (+x) to the poor one


# ---- 7. no surfactant kernel in a clean run --------------------------------------------------------
def test_clean_run_launches_no_surfactant_kernel(ti_cpu):
    """A clean shear_drop (gamma0 = 0): no SurfactantTerms, and none of its kernels was ever compiled (a
    Taichi kernel compiles on its first launch; ti.init empties the record). The fused step launches only
    Solver._cycle, which has no surfactant object to compile in; the staged step launches the interface
    kernels and no surfactant one. The positive side is in test_uniform_gamma_static_drop."""
    from tisph.sph.interface import InterfaceTerms

    _, values, st = scene_setup("shear_drop", 2, 5, Lx=3.0, Lz=3.0)
    assert st.surfactant is None
    for fused in (True, False):
        init_taichi("cpu", "f64")  # a fresh runtime empties the record
        sim = scene_solver(st, values, fused=fused)
        for _ in range(3):
            sim.step()
        sim.measure()
        assert sim.surfactant is None and sim.has_surfactant is False and sim.surface_tension
        assert "surfactant_mass" not in sim.measure() and "gamma" not in sim.snapshot()
        assert launched(SurfactantTerms, SURFACTANT_KERNELS) == set()
        staged = launched(InterfaceTerms, ("colour_gradient", "curvature_and_force"))
        assert staged == (set() if fused else {"colour_gradient", "curvature_and_force"})
        assert launched(Solver, ("_cycle", "_kick")) == ({"_cycle"} if fused else {"_kick"})


# ---- 8. mirror symmetry of the transport -----------------------------------------------------------
def test_mirror_half_box_matches_full_box(ti_cpu):
    """2D drop symmetric about z = 0: the periodic full box (the shared 1600-particle geometry) against its
    upper half with mirror planes at z = 0 (through the drop) and z = 2. Symmetric jitter, velocity and
    Gamma; Marangoni on; 30 steps: the half box reproduces the full box's upper half (positions and
    Gamma), and holds half its surfactant. Measured: |dx| 4e-16, |dGamma| 8e-15 (round-off only)."""
    rng = np.random.default_rng(5)
    _, _, full = drop_2d(dict(Pe_s=10.0, amplitude=0.0))
    dx = full.dx
    upper = full.x[full.x[:, 1] > 0.0]
    upper = upper + 0.1 * dx * rng.uniform(-1.0, 1.0, upper.shape)
    x = np.concatenate([upper, upper * [1.0, -1.0]])
    theta = np.arctan2(x[:, 1], x[:, 0])
    noise = np.tile(0.2 * rng.uniform(-1.0, 1.0, len(upper)), 2)
    gamma = 1.0 + 0.3 * np.cos(theta) + 0.2 * np.cos(2 * theta) + noise
    v = np.stack([0.3 * np.sin(np.pi * x[:, 0] / 2) * np.cos(np.pi * x[:, 1] / 2),
                  0.3 * np.cos(np.pi * x[:, 0] / 2) * np.sin(np.pi * x[:, 1] / 2)], axis=1)
    phase = (np.linalg.norm(x, axis=1) < 1.0).astype(int)
    model = paper_isotherm(full)
    full = dataclasses.replace(full, x=x, v=v, phase=phase, kind=np.full(len(x), FLUID), surfactant=model,
                               gamma_init=gamma)
    k = len(upper)
    half = dataclasses.replace(full, x=x[:k], v=v[:k], phase=phase[:k], kind=np.full(k, FLUID),
                               gamma_init=gamma[:k], box_lo=np.array([-2.0, 0.0]), axes=("periodic", "mirror"))
    results = []
    for st in (full, half):
        init_taichi("cpu", "f64")
        sim = solver(st)
        m0 = sim.measure()["surfactant_mass"]
        for _ in range(30):
            sim.step()
        snap = sim.snapshot()
        results.append((snap["x"][:k], snap["gamma"][:k], snap["has_normal"][:k], m0,
                        sim.measure()["surfactant_mass"], sim.grid.mirror_axis))
    (xf, gf, hf, m0f, m1f, axis_f), (xh, gh, hh, m0h, m1h, axis_h) = results
    assert axis_f == -1 and axis_h == 1
    dpos, dgam = np.abs(xf - xh).max(), np.abs(gf - gh).max()
    print(f"mirror vs full: max |dx| {dpos:.1e}, max |dGamma| {dgam:.1e}; mass full/half {m1f / m1h:.15f}")
    assert np.array_equal(hf, hh)
    assert dpos < 1e-9 and dgam < 1e-9
    assert m0f == pytest.approx(2 * m0h, rel=1e-13) and m1f == pytest.approx(2 * m1h, rel=1e-12)
    assert abs(m1h / m0h - 1) < 1e-12
    assert np.abs(xf - x[:k]).max() > 0.1 * dx and np.abs(gf - gamma[:k])[hf == 1].max() > 1e-3


def test_flux_limiter_keeps_gamma_non_negative_and_conserves(ti_cpu):
    """A step 50x past the diffusive dt limit on a steep Gamma pattern: the limiter must engage, keep every
    m_s >= 0 (to round-off) and leave sum m_s unchanged to round-off (the pair fluxes stay antisymmetric).
    Without the limiter the same step drives m_s well below zero (checked below)."""
    scene, values, setup = drop_2d({"amplitude": "0.9", "mode": "8"})
    sim = solver(setup)
    sf = sim.surfactant
    before = sf.mass.to_numpy().sum()
    big_dt = 50 * sim.numerics.dt_surfactant
    assert sf._limiters(big_dt) > 0  # some particles would pay out more than they hold
    unlimited = sf.mass.to_numpy() + big_dt * sf.rate.to_numpy()
    assert unlimited.min() < -0.01 * unlimited.max()
    sf.advance(big_dt)
    mass = sf.mass.to_numpy()
    assert mass.min() >= -1e-14 * mass.max()  # a fully drained particle lands on 0 up to round-off
    assert abs(mass.sum() / before - 1.0) < 1e-13
