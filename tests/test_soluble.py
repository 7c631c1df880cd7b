"""Soluble surfactant (tisph/sph/soluble.py; docs/equations.md SB, SX, SXT): Langmuir equilibrium is kept, also with
a fast exchange (the exchange's step limit, SXT, against the linearised exchange built here from the
positions), well-mixed exchange follows the kinetic ODE, bulk diffusion decays at the analytic rate at two
resolutions and does not cross the interface, adsorption stops at saturation, the total sum m_s + sum m_b is
conserved to round-off in 2D, 3D and the half box, C and Gamma stay >= 0 where the limiters act and the
limiters give no NaN without outflow, and the live Bi and Pe_b reach the coefficients and the dt limits."""
import math
from dataclasses import replace

import numpy as np
import pytest

from builders import disturb_shear_drop, record, scene_setup
from builders import scene_solver as solver
from tisph.model.numerics import derive, derive_from
from tisph.model.params import InputError
from tisph.model.setup import FLUID
from tisph.sph.solver import Solver, init_taichi


def build(name, overrides, dim, res):
    """(scene, values, setup) of a scene with these overrides."""
    return scene_setup(name, dim, res, **overrides)


def run_scene(overrides, dim, res, t_end, every=10):
    """The soluble_drop scene stepped to t_end: (scene, values, sim, history, metrics)."""
    scene, values, setup = build("soluble_drop", overrides, dim, res)
    sim = solver(setup, values)
    history, metrics = record(scene, values, sim, t_end, every)
    return scene, values, sim, history, metrics


def quintic(q, dim):
    """The quintic spline W and dW/dr at h = 1 (K), written out here as an independent reference."""
    sigma = {2: 7.0 / (478.0 * math.pi), 3: 1.0 / (120.0 * math.pi)}[dim]
    w = sum(c * np.where(q < a, (a - q) ** 5, 0.0) for a, c in ((3, 1), (2, -6), (1, 15)))
    dw = sum(-5 * c * np.where(q < a, (a - q) ** 4, 0.0) for a, c in ((3, 1), (2, -6), (1, 15)))
    return sigma * w, sigma * dw


def test_parameters_and_derived_constants():
    """k_d = Bi and C_eq = Gamma0 / h_a (the definitions of the numbers); Gamma0 is the Langmuir equilibrium
    of C_eq; the bulk diffusion limit against a direct sum over the lattice (quintic written out here); the
    sub-step limit is the smallest; the insoluble default builds no bulk model; gamma0 >= gamma_inf refused.
    (The exchange's limit is checked against the linearised exchange in test_exchange_dt_bounds_the_
    linearised_exchange, its live change in test_live_biot_number.)"""
    _, values, setup = build("shear_drop", {"gamma0": 1.0, "soluble_in": "bulk", "Bi": 2.0, "Pe_b": 5.0,
                                            "adsorption_depth": 0.5}, 2, 5)
    model = setup.surfactant.soluble
    assert model.carriers == (0,) and model.k_d == 2.0 and model.c_eq == 2.0
    assert model.equilibrium_gamma(model.c_eq) == pytest.approx(1.0, rel=1e-14)
    num = derive(setup)
    h, dx = setup.h, setup.dx
    offsets = np.stack(np.meshgrid(np.arange(-4, 5), np.arange(-4, 5)), -1).reshape(-1, 2)
    r = np.linalg.norm(offsets[np.any(offsets != 0, axis=1)], axis=1) * dx
    pair_sum = np.sum(np.abs(quintic(r / h, 2)[1] / h**3) / r) * dx**2  # sum_j dx^d |dW/dr| / r
    assert num.dt_bulk_diffusion == pytest.approx(0.5 / (2.0 * (1.0 / values["Pe_b"]) * pair_sum), rel=1e-12)
    assert num.dt_surfactant == min(0.125 * setup.h**2 * values["Pe_s"], num.dt_bulk_diffusion, num.dt_exchange)
    assert build("shear_drop", {"gamma0": 1.0}, 2, 5)[2].surfactant.soluble is None
    with pytest.raises(InputError, match="'gamma0' = 1 must be below 'gamma_inf' = 0.5"):
        build("shear_drop", {"gamma0": 1.0, "gamma_inf": 0.5, "soluble_in": "drop"}, 2, 5)


def test_equilibrium_stays(ti_cpu):
    """Uniform Gamma0 and C_eq in both phases, Bi = 10 (fast exchange), res 8, t = 0.5: at t = 0 every
    exchange pair cancels (the rates are round-off), and later C stays within 1 % of C_eq and the mean Gamma
    within 1 % of Gamma0: the band's area settles by -0.8 % in the first steps (the drop's density relaxes),
    which raises Gamma by as much, and the exchange hands that to the carriers next to the interface.
    Measured: C within 4.2e-3, mean Gamma 1.0024."""
    scene, values, setup = build("soluble_drop", {"soluble_in": "both", "Bi": 10.0}, 2, 8)
    sim = solver(setup, values)
    model = setup.surfactant.soluble
    carriers = sim.kind.to_numpy() == FLUID
    scale = model.k_d * float(np.max(sim.surfactant.mass.to_numpy()))
    assert np.max(np.abs(sim.bulk.rate.to_numpy()[carriers])) < 1e-12 * scale
    while sim.t < 0.5:
        sim.step()
    out = sim.measure()
    c_dev = max(out["bulk_c_max"] - model.c_eq, model.c_eq - out["bulk_c_min"]) / model.c_eq
    print(f"C deviation {c_dev:.2e}, mean Gamma {out['gamma_mean']:.5f}")
    assert c_dev < 1e-2
    assert out["gamma_mean"] == pytest.approx(1.0, abs=0.01)


@pytest.mark.parametrize("dim, res, t_end", [(2, 8, 1.0), pytest.param(3, 5, 0.5, marks=pytest.mark.slow)])
def test_well_mixed_kinetics_follow_the_ode(ti_cpu, dim, res, t_end):
    """The drop carries the bulk (Pe_b = 0.1: diffusion across it ~150x faster than the exchange), starting
    clean (C = 0) with Gamma0 = 1 on the interface: the interface desorbs. Mean Gamma follows the well-mixed
    Langmuir ODE (tisph/scenes/soluble_drop.py) within 3 % of the change it predicts, and ends within 0.3 % of it.
    Measured 2D res 8: see the print (final error 8e-4 of Gamma at t = 1)."""
    *_, history, out = run_scene({"bulk_start": 0.0, "Pe_b": 0.1}, dim, res, t_end)
    print(f"{dim}D: max error {out['kinetics_max_error']:.3g} of a change {out['kinetics_change']:.3g}; final "
          f"Gamma {out['gamma_final']:.5f} (ODE {out['gamma_final_ode']:.5f}), C {out['c_final']:.5f} (ODE "
          f"{out['c_final_ode']:.5f}); total drift {out['surfactant_total_rel_drift']:.1e}")
    assert out["kinetics_change"] > 0.1
    assert out["kinetics_max_error"] < 0.03 * out["kinetics_change"]
    assert out["gamma_final"] == pytest.approx(out["gamma_final_ode"], rel=3e-3)
    assert out["c_final"] == pytest.approx(out["c_final_ode"], rel=1e-2)
    assert abs(out["surfactant_total_rel_drift"]) < 1e-13


@pytest.mark.slow
def test_bulk_diffusion_decays_at_the_analytic_rate(ti_cpu):
    """Bi = 0 (no exchange), C = C_eq (1 + 0.5 J_0(k r)) in the drop with J_0'(k R) = 0 (no flux through the
    interface), Pe_b = 1: decay rate D_b k^2 = 14.68. Measured: 14.37 at res 10 (-2.1 %), 14.55 at res 20
    (-0.9 %): it converges."""
    errors = {}
    for res in (10, 20):
        *_, out = run_scene({"Bi": 0.0, "bulk_mode": 0.5, "Pe_b": 1.0}, 2, res, 0.1, every=5)
        errors[res] = out["decay_rate_rel_error"]
        print(f"res {res}: decay rate {out['decay_rate']:.4g} (exact {out['decay_rate_exact']:.4g})")
        assert abs(out["surfactant_total_rel_drift"]) < 1e-13
    assert errors[10] < 0.035 and errors[20] < 0.015 and errors[20] < errors[10]


def jittered_shear_drop(dim, res, overrides, seed):
    """A shear drop with a soluble surfactant in both phases, jittered positions, the shear profile plus
    noise, random Gamma and C (builders.disturb_shear_drop): far from equilibrium, so every pair flux is busy."""
    rng = np.random.default_rng(seed)
    scene, values, st = build("shear_drop", {"gamma0": 1.0, "soluble_in": "both", "Bi": 5.0, "Pe_b": 2.0,
                                             "Lx": 3.0, "Lz": 3.0, **overrides}, dim, res)
    disturb_shear_drop(st, rng)
    st.bulk_init = st.surfactant.soluble.c_eq * (1.0 + 0.9 * rng.uniform(-1.0, 1.0, len(st.x)))
    return values, st


@pytest.mark.parametrize("dim, res, steps, overrides", [
    (2, 6, 150, {}),
    (2, 6, 60, {"isotherm": "langmuir"}),  # the exchange with the other isotherm (its Marangoni stress)
    pytest.param(3, 4, 40, {"Ly": 3.0, "half_y": True}, marks=pytest.mark.slow),
], ids=["2d-walls", "2d-langmuir", "3d-half-box"])
def test_total_surfactant_conserved_to_round_off(ti_cpu, dim, res, steps, overrides):
    """sum m_s + sum m_b (math.fsum of the fields) changes by <= 1e-13 relative while surfactant moves
    between the phases, the interface and across the mirror plane; both parts change by far more."""
    values, st = jittered_shear_drop(dim, res, overrides, seed=dim)
    sim = solver(st, values, density_error_bound=0.5)  # the jitter and the noise compress by up to 13 %
    total0, surface0 = sim.surfactant_total(), sim.measure()["surfactant_mass"]
    for _ in range(steps):
        sim.step()
    out = sim.measure()
    drift = sim.surfactant_total() / total0 - 1.0
    moved = abs(out["surfactant_mass"] - surface0) / total0
    print(f"{dim}D: total drift {drift:.1e}; moved between bulk and interface {moved:.2e} of the total")
    assert abs(drift) <= 1e-13
    assert moved > 1e-4
    assert out["bulk_c_min"] >= 0.0 and out["gamma_min"] >= -1e-12


def current_state(sim):
    """(Gamma = m_s / A of every particle with a normal, C = m_b / V of every carrier, the carriers' C_s,i
    weights) from the masses after the step: the `gamma` field (and gamma_min/max in measure()) holds the Gamma
    that the last sub-step's rates used, one update behind the masses."""
    snap = sim.snapshot()
    band, carrier = snap["has_normal"] == 1, snap["bulk_carrier"]
    return snap, snap["surfactant_mass"][band] / snap["area"][band], snap["bulk_mass"][carrier] / snap["vol"][carrier]


FAST_EXCHANGE = [  # (dim, res, box, overrides): the regime where the exchange's carrier side sets the step
    (2, 8, 4.0, {"Bi": 500.0}),
    pytest.param(2, 8, 4.0, {"Bi": 1000.0}, marks=pytest.mark.slow),  # the fast tier keeps Bi = 500 and 20
    (2, 8, 4.0, {"Bi": 20.0, "adsorption_depth": 100.0}),
    pytest.param(3, 5, 3.4, {"Bi": 500.0}, marks=pytest.mark.slow),
    pytest.param(3, 5, 3.4, {"Bi": 1000.0}, marks=pytest.mark.slow),
    pytest.param(3, 5, 3.4, {"Bi": 20.0, "adsorption_depth": 100.0}, marks=pytest.mark.slow),
]


@pytest.mark.parametrize("dim, res, box, overrides", FAST_EXCHANGE,
                         ids=["2d-Bi500", "2d-Bi1000", "2d-Bi20-ha100", "3d-Bi500", "3d-Bi1000", "3d-Bi20-ha100"])
def test_fast_exchange_keeps_the_equilibrium(ti_cpu, dim, res, box, overrides):
    """A drop at rest in Langmuir equilibrium (Gamma0, C_eq in the suspending liquid) with a fast exchange
    stays there to t = 0.05: mean Gamma within 2 % of Gamma0, every particle's Gamma >= 0.9 Gamma0, every
    carrier's C >= 0.9 C_eq. With the exchange limit of the interface side alone, 1/(k_a C_eq + k_d), the
    explicit exchange between Gamma and the carriers next to the interface (each holding ~dx C per unit
    area) oscillates and the limiters clamp it into a cycle: carriers at C = 0, Gamma 0.42-1.2 Gamma0 (SXT)."""
    scene, values, setup = build("soluble_drop", {"soluble_in": "bulk", "box": box, **overrides}, dim, res)
    sim = solver(setup, values)
    model, total0 = setup.surfactant.soluble, sim.surfactant_total()
    while sim.t < 0.05:
        sim.step()
    _, gamma, c = current_state(sim)
    mean = sim.measure()["gamma_mean"]
    print(f"{sim.steps} steps x {sim.numerics.surfactant_substeps(sim.next_dt())} sub-steps: mean Gamma {mean:.4f}, "
          f"Gamma {gamma.min():.4f}-{gamma.max():.4f}, C/C_eq {c.min() / model.c_eq:.4f}-{c.max() / model.c_eq:.4f}")
    assert mean == pytest.approx(1.0, abs=0.02)
    assert gamma.min() >= 0.9
    assert c.min() >= 0.9 * model.c_eq
    assert abs(sim.surfactant_total() / total0 - 1.0) < 1e-13


def exchange_weights(sim, carrier):
    """(i, j, W_ij) over the pairs of an interface particle i and a carrier j in reach (i = j included), from
    the positions (scipy's periodic k-d tree and the quintic written out here), in snapshot order."""
    from scipy.spatial import cKDTree

    snap, st = sim.snapshot(), sim.setup
    lo, hi = np.asarray(st.box_lo), np.asarray(st.box_hi)
    pairs = cKDTree(snap["x"] - lo, boxsize=hi - lo).query_pairs(3.0 * st.h, output_type="ndarray")
    n = len(snap["x"])
    i, j = np.r_[pairs[:, 0], pairs[:, 1], np.arange(n)], np.r_[pairs[:, 1], pairs[:, 0], np.arange(n)]
    r = snap["x"][i] - snap["x"][j]
    r -= (hi - lo) * np.round(r / (hi - lo))
    w = quintic(np.linalg.norm(r, axis=1) / st.h, sim.dim)[0] / st.h**sim.dim
    keep = (snap["has_normal"][i] == 1) & carrier[j]
    return snap, i[keep], j[keep], w[keep]


@pytest.mark.slow
def test_exchange_dt_bounds_the_linearised_exchange(ti_cpu):
    """The exchange (SX) linearised about the equilibrium, in the masses m_s,i and m_b,j of the initial drop,
    built here from the positions: d(dm_s,i/dt)/dm_s,i = -(k_a C_eq + k_d), d(dm_s,i/dt)/dm_b,j = W_ij A_i k_a
    (Gamma_inf - Gamma0) / S_i, and the carriers' columns that conserve the total. Its spectral radius rho
    times dt_exchange is <= 1 (an explicit step does not overshoot) and > 0.8 (the limit is not needlessly
    small), for each carrier choice; the interface-only limit 1/(k_a C_eq + k_d) gives rho dt > 2 (unstable).
    Measured: rho dt 0.90 (bulk), 0.94 (drop), 0.90 (both); with the interface-only limit 6.2, 6.5, 2.8."""
    overrides = {"Bi": 100.0}
    _, values, setup = build("soluble_drop", {**overrides, "soluble_in": "both"}, 2, 8)
    sim = solver(setup, values)
    for soluble_in in ("bulk", "drop", "both"):
        _, _, st = build("soluble_drop", {**overrides, "soluble_in": soluble_in}, 2, 8)
        model, num = st.surfactant.soluble, derive(st)
        phase = sim.snapshot()["phase"]
        snap, i, j, w = exchange_weights(sim, (sim.snapshot()["kind"] == FLUID) & np.isin(phase, model.carriers))
        vol, area = snap["vol"], snap["area"]
        weight = np.bincount(i, w * vol[j], len(vol))  # S_i
        rate_s = model.k_a * model.c_eq + model.k_d
        coupling = w / weight[i] * area[i] * model.k_a * (model.gamma_inf - 1.0)  # Gamma0 = 1
        surface, bulk = np.unique(i), np.unique(j)
        row_s, row_b = np.searchsorted(surface, i), len(surface) + np.searchsorted(bulk, j)
        jac = np.zeros((len(surface) + len(bulk),) * 2)
        jac[row_s, row_s] = -rate_s
        np.add.at(jac, (row_s, row_b), coupling)
        np.add.at(jac, (row_b, row_b), -coupling)
        np.add.at(jac, (row_b, row_s), w * vol[j] / weight[i] * rate_s)
        assert np.allclose(jac.sum(axis=0), 0.0, atol=1e-10 * np.max(np.abs(jac)))  # conservative
        rho = float(np.max(np.abs(np.linalg.eigvals(jac))))
        print(f"{soluble_in}: rho dt_exchange {rho * num.dt_exchange:.3f}, interface-only {rho / rate_s:.3f}")
        assert 0.8 < rho * num.dt_exchange <= 1.0
        assert rho / rate_s > 2.0


def test_limiters_keep_c_and_gamma_non_negative(ti_cpu):
    """A hungry interface on a thin bulk: adsorption depth 100 (C_eq = 0.01, k_a = 50 Bi), Bi = 20, the drop's
    bulk starting at 5 C_eq, Pe_b = 0.1. At the derived sub-step the interface takes up the excess without a
    cycle: by t = 0.03 mean Gamma is within 0.3 % of the Langmuir equilibrium of the total mass (the end state
    of the well-mixed ODE, tisph/scenes/soluble_drop.py, A; the interface holds 600x the bulk), and no carrier is
    below 0.9 of that equilibrium's C (the bulk comes down from 5 C_eq, the carriers next to the interface
    first; the rest is still diffusing in), C and Gamma >= 0, the total conserved. Measured: mean Gamma -0.05 %,
    carriers' C 0.997-1.40 of the equilibrium; with the interface-only exchange limit 1/(k_a C_eq + k_d)
    carriers at C = 0 next to carriers at 2.9x. At the sub-step of that limit (Pe_b = 1: then bulk diffusion's
    limit binds, ~50x the exchange's) adsorption empties the carriers next to the interface in one sub-step:
    the bulk limiter acts, and C, Gamma >= 0 and the total still hold."""
    overrides = {"adsorption_depth": 100.0, "Bi": 20.0, "bulk_start": 5.0, "Pe_b": 0.1}
    *_, sim, history, out = run_scene(overrides, 2, 8, 0.03, every=4)
    _, gamma, c = current_state(sim)
    scale = out["c_final_ode"]
    print(f"derived sub-step: Gamma {out['gamma_final']:.5f} (equilibrium {out['gamma_final_ode']:.5f}), carriers' "
          f"C / equilibrium {c.min() / scale:.4f}-{c.max() / scale:.4f}; particles' Gamma {gamma.min():.4f}-"
          f"{gamma.max():.4f}")
    assert out["kinetics_change"] > 0.02
    assert out["gamma_final"] == pytest.approx(out["gamma_final_ode"], rel=3e-3)
    assert c.min() >= 0.9 * scale and gamma.min() >= 0.0
    assert abs(out["surfactant_total_rel_drift"]) < 1e-13

    scene, values, setup = build("soluble_drop", {**overrides, "Pe_b": 1.0}, 2, 8)
    num = derive_from(setup, values)
    interface_only = 1.0 / setup.surfactant.soluble.relaxation_rate  # the exchange limit of the interface alone
    sim = Solver(setup, replace(num, dt_exchange=interface_only), values["density_error_bound"])
    total0, acted, c_min, g_min = sim.surfactant_total(), False, math.inf, math.inf
    partners = sim.bulk.partners
    for _ in range(10):
        sim.step()
        n = sim.bulk.n_partners[None]
        acted |= bool(np.min(sim.bulk.limiter.to_numpy()[partners.to_numpy()[:n]]) < 1.0)
        out = sim.measure()
        c_min, g_min = min(c_min, out["bulk_c_min"]), min(g_min, out["gamma_min"])
    _, gamma, c = current_state(sim)
    c_min, g_min = min(c_min, c.min()), min(g_min, gamma.min())
    print(f"sub-step {interface_only:.3g} ({interface_only / num.dt_exchange:.0f}x dt_exchange): limiter acted: "
          f"{acted}; C_min {c_min:.3g}, Gamma_min {g_min:.3g}")
    assert acted
    assert c_min >= -1e-15 and g_min >= -1e-12
    assert sim.surfactant_total() / total0 - 1.0 == pytest.approx(0.0, abs=1e-13)


def test_live_biot_number(ti_cpu):
    """Bi is live: a change reaches the exchange coefficients (k_d and k_a together, 4x for Bi 1 -> 4, so
    Gamma0 stays the equilibrium) and the sub-step limit (every exchange rate is proportional to Bi at a
    fixed h_a and coverage, so dt_exchange falls 4x), without a rebuild; adsorption_depth is structural."""
    from tisph.app.live import LiveParameters

    scene, values, setup = build("shear_drop", {"gamma0": 1.0, "soluble_in": "bulk", "Bi": 1.0}, 2, 5)
    sim = solver(setup, values)
    live = LiveParameters(scene, values, 2, 5, sim)
    k_a, dt_exchange = sim.bulk.coef[None].k_a, sim.numerics.dt_exchange
    live.set(Bi=4.0)
    model = sim.setup.surfactant.soluble
    assert sim.bulk.coef[None].k_d == 4.0 and sim.bulk.coef[None].k_a == pytest.approx(4.0 * k_a, rel=1e-14)
    assert model.equilibrium_gamma(model.c_eq) == pytest.approx(1.0)
    assert sim.numerics.dt_exchange == pytest.approx(dt_exchange / 4.0, rel=1e-14)
    with pytest.raises(InputError, match="structural"):
        live.set(adsorption_depth=2.0)


def test_live_bulk_peclet_number(ti_cpu):
    """Pe_b is live (shear_drop): Pe_b 10 -> 2.5 reaches D_b on the device, the bulk diffusion rate dm_b/dt of a
    noisy C (Bi = 0: diffusion alone) computed by refresh() grows 4x, and its dt limit falls 4x."""
    from tisph.app.live import LiveParameters

    scene, values, setup = build("shear_drop", {"gamma0": 1.0, "soluble_in": "bulk", "Bi": 0.0, "Pe_b": 10.0}, 2, 5)
    model = setup.surfactant.soluble
    setup.bulk_init = model.c_eq * (1.0 + 0.5 * np.random.default_rng(1).uniform(-1.0, 1.0, len(setup.x)))
    sim = solver(setup, values)
    live = LiveParameters(scene, values, 2, 5, sim)
    sim.refresh()
    rate, dt_bulk = sim.bulk.rate.to_numpy(), sim.numerics.dt_bulk_diffusion
    live.set(Pe_b=2.5)
    sim.refresh()
    assert sim.bulk.coef[None].D_b == pytest.approx(0.4, rel=1e-14)
    assert np.max(np.abs(rate)) > 0.1 * model.c_eq
    np.testing.assert_allclose(sim.bulk.rate.to_numpy(), 4.0 * rate, rtol=1e-12, atol=1e-14 * np.max(np.abs(rate)))
    assert sim.numerics.dt_bulk_diffusion == pytest.approx(dt_bulk / 4.0, rel=1e-14)
    assert sim.numerics.dt_surfactant == min(sim.numerics.dt_bulk_diffusion, 0.125 * setup.h**2 * values["Pe_s"])


def test_limiters_give_no_nan_without_outflow(ti_cpu):
    """refresh() runs the step's passes with dt = 0, so no particle has an outflow dt sum max(-f, 0) to scale;
    an interface particle with m_s = -1e-18 and a carrier with m_b = -1e-18 (round-off) would give the limiters
    (FL, SX) 0/0 = NaN, and the NaN would reach the masses through the pair fluxes. They keep psi = 1: every
    mass, rate and limiter stays finite, through refresh() and a step."""
    scene, values, setup = build("soluble_drop", {"soluble_in": "both", "Bi": 5.0}, 2, 8)
    sim = solver(setup, values)
    sf, bulk, it = sim.surfactant, sim.bulk, sim.interface
    member, partner = it.members.to_numpy()[0], bulk.partners.to_numpy()[0]
    for field, index in ((sf.mass, member), (bulk.mass, partner)):
        mass = field.to_numpy()
        mass[index] = -1e-18
        field.from_numpy(mass)
    fields = {"m_s": sf.mass, "dm_s/dt": sf.rate, "psi_s": sf.limiter, "m_b": bulk.mass, "dm_b/dt": bulk.rate,
              "psi_b": bulk.limiter}
    sim.refresh()
    bad = {name: int(np.sum(~np.isfinite(f.to_numpy()))) for name, f in fields.items()}
    assert not any(bad.values()), f"non-finite values after refresh(): {bad}"
    sim.step()
    bad = {name: int(np.sum(~np.isfinite(f.to_numpy()))) for name, f in fields.items()}
    assert not any(bad.values()), f"non-finite values after a step: {bad}"


def test_adsorption_stops_at_saturation(ti_cpu):
    """Gamma >= Gamma_inf takes up nothing (SX): with half the interface set to 1.2 Gamma_inf and the rest at
    Gamma0, one exchange evaluation (the staged passes, a sub-step too short for any limiter) gives the
    saturated particles the same gain, desorption only (-k_d m_s), whatever the bulk holds, C = C_eq or 3 C_eq,
    while the particles below saturation take up more from the richer bulk."""
    scene, values, setup = build("soluble_drop", {"soluble_in": "both", "Bi": 5.0}, 2, 8)
    sim = solver(setup, values)
    sf, bulk, it, model = sim.surfactant, sim.bulk, sim.interface, setup.surfactant.soluble
    members = it.members.to_numpy()[:it.n_members[None]]
    area, x = it.area.to_numpy(), sim.x.to_numpy()
    saturated = members[x[members, 0] > 0.0]
    mass = sf.mass.to_numpy()
    mass[saturated] = 1.2 * model.gamma_inf * area[saturated]
    sf.mass.from_numpy(mass)
    carrier_mass = bulk.mass.to_numpy()
    gains = []
    for factor in (1.0, 3.0):
        bulk.mass.from_numpy(factor * carrier_mass)
        sf.rates()
        transport = sf.rate.to_numpy()
        bulk.bulk_concentration()
        bulk.coefficients()
        assert sf._limiters(1e-12) == 0
        bulk.exchange(1e-12)
        gains.append(sf.rate.to_numpy() - transport)
    below = np.setdiff1d(members, saturated)
    below = below[area[below] > 0.1 * np.max(area)]
    print(f"saturated: gain / (k_d m_s) {np.min(-gains[0][saturated] / (model.k_d * mass[saturated])):.15f}-"
          f"{np.max(-gains[0][saturated] / (model.k_d * mass[saturated])):.15f}")
    np.testing.assert_allclose(gains[0][saturated], -model.k_d * mass[saturated], rtol=1e-12)
    np.testing.assert_array_equal(gains[1][saturated], gains[0][saturated])
    assert np.all(gains[1][below] > gains[0][below] + 1.0 * model.k_a * model.c_eq * area[below])


def test_bulk_diffusion_does_not_cross_the_interface(ti_cpu):
    """soluble_in = both, Bi = 0 (no exchange), C = 2 C_eq in the drop and C_eq outside, each with +-50 % noise,
    Pe_b = 0.1 (the noise is gone in ~1e-3): diffusion (SB) smooths C within each phase, but each phase keeps
    its sum m_b to round-off, so nothing diffuses through the interface."""
    scene, values, setup = build("soluble_drop", {"soluble_in": "both", "Bi": 0.0, "Pe_b": 0.1}, 2, 8)
    model = setup.surfactant.soluble
    noise = 1.0 + 0.5 * np.random.default_rng(2).uniform(-1.0, 1.0, len(setup.x))
    setup.bulk_init = model.c_eq * np.where(setup.phase == 1, 2.0, 1.0) * noise
    sim = solver(setup, values)

    def per_phase():
        snap = sim.snapshot()
        carrier = snap["bulk_carrier"]
        conc = snap["bulk_mass"] / snap["vol"]
        return [(math.fsum(snap["bulk_mass"][carrier & (snap["phase"] == p)]),
                 np.std(conc[carrier & (snap["phase"] == p)])) for p in (0, 1)]

    before = per_phase()
    for _ in range(8):
        sim.step()
    after = per_phase()
    for p, ((m0, s0), (m1, s1)) in enumerate(zip(before, after)):
        print(f"phase {p}: sum m_b {m0:.15g} -> {m1:.15g} ({m1 / m0 - 1.0:.1e}), spread of C {s0:.3g} -> {s1:.3g}")
        assert abs(m1 / m0 - 1.0) < 1e-13
        assert s1 < 0.2 * s0


def test_soluble_in_bulk_runs(tmp_path):
    """`--set soluble_in=bulk` from the command line: exit 0; the carrier is the suspending liquid (its volume
    the box's 16 R^2 less the drop's pi R^2, within 1 %); starting at C = 0.5 C_eq the interface gives off
    surfactant to it, and the total is kept; config.json saves the exchange limit and the sub-step count."""
    import csv
    import json

    from launch import run_in_process

    out = tmp_path / "bulk"
    assert run_in_process("soluble_drop", "--res", "6", "--set", "soluble_in=bulk", "--set", "bulk_start=0.5",
                          "--t-end", "0.05", "--out", out, "--no-render", "--quiet") == 0
    rows = list(csv.DictReader((out / "diagnostics.csv").open()))
    first, last = ({k: float(v) for k, v in row.items()} for row in (rows[0], rows[-1]))
    assert first["bulk_volume"] == pytest.approx(16.0 - math.pi, rel=0.01)
    assert last["bulk_c_mean"] > first["bulk_c_mean"] and last["surfactant_mass"] < first["surfactant_mass"]
    assert abs(last["surfactant_total"] / first["surfactant_total"] - 1.0) < 1e-13
    derived = json.loads((out / "config.json").read_text())["derived"]
    assert derived["dt_surfactant"] <= derived["dt_exchange"] and derived["surfactant_substeps_max"] >= 1
    assert json.loads((out / "summary.json").read_text())["status"] == "ok"


@pytest.mark.slow
def test_bulk_diffusion_on_a_mirror_plane_stays_finite(ti_cpu):
    """A 3D lattice whose first and last y layers lie on the two symmetry planes (as in tests/test_rest.py), a
    liquid slab carrying the bulk around a drop-phase slab, Bi = 0, D_b = 10 (bulk diffusion's limit makes a
    fluid step ~17 sub-steps): each particle on a plane meets its own image at r = 0, where the sub-steps'
    diffusion pass (SB) divided 0 by 0 for (dW/dr)/r; with Kernel.f, as the force pass has it, every bulk mass
    and rate stays finite, and sum m_b holds to round-off."""
    from tisph.model.setup import Phase, Setup, lattice
    from tisph.model.soluble import SolubleModel
    from tisph.model.surfactant import SurfactantModel

    dx = 0.1
    x = lattice(np.zeros(3), np.ones(3), dx)
    x[:, 1] -= 0.5 * dx  # y layers at 0, dx, ..., 1 - dx: the first and last on the planes
    phase = ((x[:, 2] > 0.3) & (x[:, 2] < 0.7)).astype(int)
    bulk = SolubleModel(carriers=(0,), bulk_diffusivity=10.0, k_a=0.0, k_d=0.0, gamma_inf=3.0, c_eq=1.0)
    setup = Setup(dim=3, dx=dx, h_factor=1.0, box_lo=np.zeros(3), box_hi=np.array([1.0, 1.0 - dx, 1.0]),
                  axes=("periodic", "mirror", "periodic"), x=x, phase=phase, kind=np.full(len(x), FLUID),
                  phases=(Phase(1.0, 0.1), Phase(1.0, 0.1)), alpha=1.0,
                  surfactant=SurfactantModel(gamma0=1.0, diffusivity=0.1, normal_diffusivity=0.1, soluble=bulk))
    setup.bulk_init = 1.0 + 0.5 * np.sin(2 * np.pi * x[:, 0]) * np.cos(np.pi * x[:, 1] / (1.0 - dx))
    sim = Solver(setup, derive(setup), density_error_bound=1.0)  # the image doubles W(0) in the density sum
    assert sim.numerics.surfactant_substeps(sim.next_dt()) > 1
    total0 = math.fsum(sim.bulk.mass.to_numpy())
    for _ in range(3):
        sim.step()
    mass, rate = sim.bulk.mass.to_numpy(), sim.bulk.rate.to_numpy()
    assert np.isfinite(mass).all() and np.isfinite(rate).all(), f"{np.sum(~np.isfinite(mass))} non-finite m_b"
    assert abs(math.fsum(mass) / total0 - 1.0) < 1e-13


BULK_KERNELS = ("seed", "bulk_concentration", "coefficients", "exchange", "bulk_update", "_measure")


@pytest.mark.slow
def test_insoluble_run_compiles_no_bulk_kernel():
    """The insoluble default (soluble_in = none): no BulkTerms, none of its kernels compiled in the staged step
    and no bulk output; with a soluble surfactant the staged step launches them (the fused step compiles
    the passes into Solver._cycle under ti.static(has_bulk))."""
    from tisph.sph.soluble import BulkTerms

    for soluble_in, expected in (("none", set()), ("bulk", set(BULK_KERNELS))):
        init_taichi("cpu", "f64")  # a fresh runtime empties the record
        _, values, st = build("shear_drop", {"gamma0": 1.0, "Lx": 3.0, "Lz": 3.0, "soluble_in": soluble_in}, 2, 5)
        sim = solver(st, values, fused=False)
        for _ in range(3):
            sim.step()
        out = sim.measure()
        assert (sim.bulk is None) == (soluble_in == "none") and ("bulk_mass" in out) == (soluble_in != "none")
        assert {name for name in BULK_KERNELS if getattr(BulkTerms, name)._primal.compiled_kernels} == expected


@pytest.mark.slow
def test_soluble_run_resumes_bitwise(tmp_path):
    """A soluble run stopped between checkpoints and resumed equals the uninterrupted run byte for byte (the
    bulk mass travels in the checkpoint with the other state fields)."""
    from launch import run_in_process
    from test_checkpoint import assert_same_run

    common = ["soluble_drop", "--res", "6", "--set", "bulk_start=0.5", "--t-end", "0.06", "--output-interval",
              "0.01", "--checkpoint-every", "10", "--no-render", "--quiet"]
    assert run_in_process(*common, "--out", tmp_path / "whole") == 0
    assert run_in_process(*common, "--out", tmp_path / "split", "--max-steps", 15) == 0
    assert run_in_process("--resume", tmp_path / "split", "--quiet") == 0
    assert_same_run(tmp_path / "whole", tmp_path / "split")
    with np.load(tmp_path / "whole" / "checkpoint.npz") as saved:
        assert "solver.bulk_mass" in saved.files


def test_negative_bulk_concentration_stops_the_run(ti_cpu):
    """The positivity check covers C: a carrier driven far below 0 stops the run (NumericalFailure, exit 3)
    at the next check, naming the bulk concentration."""
    from tisph.sph.solver import GAMMA_CHECK_EVERY, NumericalFailure

    scene, values, setup = build("soluble_drop", {"Bi": 0.0}, 2, 6)
    sim = solver(setup, values)
    mass = sim.bulk.mass.to_numpy()
    carrier = np.flatnonzero(mass > 0)[0]
    mass[carrier] = -1e3 * mass[carrier]
    sim.bulk.mass.from_numpy(mass)
    with pytest.raises(NumericalFailure, match="negative bulk concentration"):
        for _ in range(GAMMA_CHECK_EVERY):
            sim.step()


def test_start_up_line_prints_the_sub_steps():
    """The start-up line names the most surfactant sub-steps a fluid step takes (16 at Bi = 500, R/dx = 10:
    the exchange limit), the number config.json saves."""
    from tisph.app.run import RunRequest, describe, prepare

    prep = prepare(RunRequest(scene="soluble_drop", res=10, overrides={"Bi": "500", "soluble_in": "bulk"},
                              out="unused"))
    most = prep.numerics.surfactant_substeps_max
    assert most > 1 and f"up to {most} a step" in describe(prep)


def test_no_exchange_has_no_exchange_limit():
    """Bi = 0 (k_a = k_d = 0): no exchange, so no exchange limit, and no 0/0 of the equilibrium Gamma on the way
    (numpy warnings are errors here)."""
    _, values, setup = build("soluble_drop", {"Bi": 0.0}, 2, 6)
    with np.errstate(all="raise"):
        assert setup.surfactant.soluble.exchange_rate(1.0 / setup.dx) == 0.0
        assert math.isinf(derive(setup).dt_exchange)
