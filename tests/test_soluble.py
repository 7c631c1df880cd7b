"""Soluble surfactant (tisph/soluble.py; docs/equations.md SB, SX): Langmuir equilibrium is kept, well-mixed
exchange follows the kinetic ODE, bulk diffusion decays at the analytic rate at two resolutions, the total
sum m_s + sum m_b is conserved to round-off in 2D, 3D and the half box, and C, Gamma stay >= 0 where the
limiters act."""
import math

import numpy as np
import pytest

from builders import disturb_shear_drop
from tisph.model import FLUID
from tisph.numerics import derive
from tisph.params import InputError
from tisph.scenes import SCENES
from tisph.solver import Solver


def build(name, overrides, dim, res):
    scene = SCENES[name]
    values = scene.resolve(overrides)
    setup = scene.build(values, dim, res)
    return scene, values, setup


def solver(setup, values, density_error_bound=None):
    return Solver(setup, derive(setup, values["dt_factor"], values["density_variation"]),
                  density_error_bound or values["density_error_bound"])


def run_scene(overrides, dim, res, t_end, every=10):
    """The soluble_drop scene stepped to t_end: (scene, values, sim, history, metrics)."""
    scene, values, setup = build("soluble_drop", overrides, dim, res)
    sim = solver(setup, values)
    history = []

    def row():
        history.append({"t": sim.t, **sim.measure(), **scene.columns(sim, values, sim.snapshot())})

    row()
    while sim.t < t_end - 1e-12:
        sim.step()
        if sim.steps % every == 0:
            row()
    return scene, values, sim, history, scene.metrics(sim, values, history)


def test_parameters_and_derived_constants():
    """k_d = Bi, C_eq = Gamma0 / h_a and k_a = Bi h_a / (Gamma_inf - Gamma0): Gamma0 is the Langmuir equilibrium
    of C_eq; the dt limits follow; the insoluble default builds no bulk model; gamma0 >= gamma_inf refused."""
    _, values, setup = build("shear_drop", {"gamma0": 1.0, "soluble_in": "bulk", "Bi": 2.0, "Pe_b": 5.0,
                                            "adsorption_depth": 0.5}, 2, 5)
    model = setup.surfactant.soluble
    assert model.carriers == (0,) and model.k_d == 2.0 and model.c_eq == 2.0
    assert model.k_a == pytest.approx(2.0 * 0.5 / (3.0 - 1.0))
    assert model.equilibrium_gamma(model.c_eq) == pytest.approx(1.0, rel=1e-14)
    num = derive(setup)
    assert num.dt_exchange == pytest.approx(1.0 / (model.k_a * model.c_eq + model.k_d))
    assert num.dt_bulk_diffusion == pytest.approx(0.5 / (2.0 * 0.2 * 1.3776399350540194 / setup.h**2), rel=1e-9)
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


@pytest.mark.parametrize("dim, res, t_end", [(2, 8, 1.0), (3, 5, 0.5)])
def test_well_mixed_kinetics_follow_the_ode(ti_cpu, dim, res, t_end):
    """The drop carries the bulk (Pe_b = 0.1: diffusion across it ~150x faster than the exchange), starting
    clean (C = 0) with Gamma0 = 1 on the interface: the interface desorbs. Mean Gamma follows the well-mixed
    Langmuir ODE (scenes/soluble_drop.py) within 3 % of the change it predicts, and ends within 0.3 % of it.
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
    (3, 4, 40, {"Ly": 3.0, "half_y": True}),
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


def test_limiters_keep_c_and_gamma_non_negative(ti_cpu):
    """A hungry interface on a thin bulk: adsorption depth 100 (C_eq = 0.01, k_a = 50 Bi), Bi = 20, the drop's
    bulk starting at 5 C_eq: the exchange would empty carriers next to the interface within one step, so the
    bulk limiter acts; C and Gamma stay >= 0 and the total is conserved."""
    scene, values, setup = build("soluble_drop", {"adsorption_depth": 100.0, "Bi": 20.0, "bulk_start": 5.0}, 2, 8)
    sim = solver(setup, values)
    total0, acted, c_min, g_min = sim.surfactant_total(), False, math.inf, math.inf
    partners = sim.bulk.partners
    for _ in range(60):
        sim.step()
        n = sim.bulk.n_partners[None]
        acted |= bool(np.min(sim.bulk.limiter.to_numpy()[partners.to_numpy()[:n]]) < 1.0)
        out = sim.measure()
        c_min, g_min = min(c_min, out["bulk_c_min"]), min(g_min, out["gamma_min"])
    print(f"limiter acted: {acted}; C_min {c_min:.3g}, Gamma_min {g_min:.3g}")
    assert acted
    assert c_min >= -1e-15 and g_min >= -1e-12
    assert sim.surfactant_total() / total0 - 1.0 == pytest.approx(0.0, abs=1e-13)


def test_live_biot_number(ti_cpu):
    """Bi is live: a change reaches the exchange coefficients (k_d and k_a together, so Gamma0 stays the
    equilibrium) and the sub-step limit, without a rebuild; adsorption_depth is structural."""
    from tisph.live import LiveParameters

    scene, values, setup = build("shear_drop", {"gamma0": 1.0, "soluble_in": "bulk", "Bi": 1.0}, 2, 5)
    sim = solver(setup, values)
    live = LiveParameters(scene, values, 2, 5, sim)
    live.set(Bi=4.0)
    model = sim.setup.surfactant.soluble
    assert sim.bulk.coef[None].k_d == 4.0 and sim.bulk.coef[None].k_a == pytest.approx(model.k_a)
    assert model.equilibrium_gamma(model.c_eq) == pytest.approx(1.0)
    assert sim.numerics.dt_exchange == pytest.approx(1.0 / model.relaxation_rate)
    with pytest.raises(InputError, match="structural"):
        live.set(adsorption_depth=2.0)


BULK_KERNELS = ("seed", "bulk_concentration", "coefficients", "exchange", "bulk_update", "_measure")


def test_insoluble_run_compiles_no_bulk_kernel():
    """The insoluble default (soluble_in = none): no BulkTerms, none of its kernels compiled in the staged step
    and no bulk output; with a soluble surfactant the staged step launches them (the fused step compiles
    the passes into Solver._cycle under ti.static(has_bulk))."""
    import taichi as ti

    from tisph.soluble import BulkTerms

    for soluble_in, expected in (("none", set()), ("bulk", set(BULK_KERNELS))):
        ti.init(arch=ti.cpu, default_fp=ti.f64, default_ip=ti.i32, log_level=ti.WARN)  # empties the record
        _, values, st = build("shear_drop", {"gamma0": 1.0, "Lx": 3.0, "Lz": 3.0, "soluble_in": soluble_in}, 2, 5)
        sim = Solver(st, derive(st), values["density_error_bound"], fused=False)
        for _ in range(3):
            sim.step()
        out = sim.measure()
        assert (sim.bulk is None) == (soluble_in == "none") and ("bulk_mass" in out) == (soluble_in != "none")
        assert {name for name in BULK_KERNELS if getattr(BulkTerms, name)._primal.compiled_kernels} == expected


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
    from tisph.solver import GAMMA_CHECK_EVERY, NumericalFailure

    scene, values, setup = build("soluble_drop", {"Bi": 0.0}, 2, 6)
    sim = solver(setup, values)
    mass = sim.bulk.mass.to_numpy()
    carrier = np.flatnonzero(mass > 0)[0]
    mass[carrier] = -1e3 * mass[carrier]
    sim.bulk.mass.from_numpy(mass)
    with pytest.raises(NumericalFailure, match="negative bulk concentration"):
        for _ in range(GAMMA_CHECK_EVERY):
            sim.step()
