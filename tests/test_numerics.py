"""The derived time step (DT): each limit's own safety factor, the common one, and their allowed ranges."""
import json

import pytest

from builders import scene_setup
from launch import ROOT
from tisph.model.numerics import LIMITS, STEP_FACTOR_MAX, derive, derive_from
from tisph.model.params import InputError
from tisph.scenes import SCENES


def laden_drop():
    """(setup, values) of a small 2D drop with surfactant: all four limits finite."""
    _, values, setup = scene_setup("shear_drop", 2, 5, Pe_s="0.05", gamma0="1", beta=str(1 / 3), alpha_hat_ratio="1.5")
    return setup, values


def test_each_factor_scales_its_own_limit_only():
    setup = laden_drop()[0]
    base = derive(setup, **dict.fromkeys(LIMITS, 1.0))
    for limit, factor in zip(("cfl", "viscous", "capillary"), (2.0, 3.0, 1.5)):
        scaled = derive(setup, **{**dict.fromkeys(LIMITS, 1.0), limit: factor})
        for name, value in scaled.limits(0.3, 1.2).items():
            assert value == pytest.approx(base.limits(0.3, 1.2)[name] * (factor if name == limit else 1.0), rel=1e-14)
    both = derive(setup, 1.5, cfl=2.0, viscous=3.0, capillary=1.5)
    assert both.dt(0.3, 1.2) == pytest.approx(1.5 * min(both.limits(0.3, 1.2).values()), rel=1e-14)
    assert both.dt(0.3, 1.2) > 1.4 * base.dt(0.3, 1.2)  # so the factors act, not only the bookkeeping


def test_surfactant_factor_sets_the_substeps():
    num = derive(laden_drop()[0], surfactant=1.0)
    dt = 10.5 * num.dt_surfactant
    assert num.surfactant_substeps(dt) == 11
    assert derive(laden_drop()[0], surfactant=3.0).surfactant_substeps(dt) == 4  # ceil(10.5 / 3)
    assert derive(laden_drop()[0], 0.5, surfactant=3.0).surfactant_substeps(dt) == 7  # ceil(10.5 / 1.5)


def test_the_scene_parameters_reach_the_numerics():
    setup, values = laden_drop()
    values = {**values, "cfl_factor": 2.5, "viscous_factor": 0.5, "capillary_factor": 1.2, "surfactant_factor": 3.0}
    num = derive_from(setup, values)
    assert [getattr(num, f"{name}_factor") for name in LIMITS] == [2.5, 0.5, 1.2, 3.0]
    assert num.as_dict()["cfl_factor"] == 2.5  # saved in config.json
    with pytest.raises(TypeError, match="unknown limit factors"):
        derive(setup, cfl_factr=2.0)


@pytest.mark.parametrize("limit", list(STEP_FACTOR_MAX))
def test_factor_times_dt_factor_is_bounded(limit):
    scene, top = SCENES["shear_drop"], STEP_FACTOR_MAX[limit]
    ones = {f"{other}_factor": "1" for other in LIMITS}
    scene.resolve({**ones, f"{limit}_factor": str(top)})
    scene.resolve({**ones, "dt_factor": "0.5", f"{limit}_factor": str(top)})
    with pytest.raises(InputError, match=f"'dt_factor' x '{limit}_factor' = {1.5 * top:g}: allowed at most {top:g}"):
        scene.resolve({**ones, "dt_factor": "1.5", f"{limit}_factor": str(top)})


def test_bounds_are_where_dt_limits_found_the_limits_stable():
    """STEP_FACTOR_MAX is what benchmarks/dt_limits.py measured: each bound passed there, and a factor above it
    failed or was not tried (the committed result file, so a rerun that moves the front fails this test)."""
    results = json.loads((ROOT / "benchmarks/results/dt_limits.json").read_text())["results"]
    for limit, top in STEP_FACTOR_MAX.items():
        rows = results[limit]
        passed = [r["factor"] for r in rows if r["status"] == "ok"]
        assert top in passed, f"{limit}: the bound {top} was not measured stable"
        above = [r for r in rows if r["factor"] > top]
        assert not above or above[0]["status"] == "failed" or all(r.get("binding_share", 1.0) == 0.0 for r in above), \
            f"{limit}: {above[0]['factor']} passed too, raise the bound"
        if limit != "surfactant":  # the fluid limits: the measured factor really set the step
            assert next(r for r in rows if r["factor"] == top)["binding_share"] > 0.5, limit


def test_start_up_line_shows_each_limit_with_its_factor():
    from tisph.app.run import RunRequest, describe, prepare

    prep = prepare(RunRequest(scene="shear_drop", res=5, overrides={"cfl_factor": "2.5", "viscous_factor": "0.5"},
                              out="unused"))
    n = prep.numerics
    line = describe(prep)
    assert f"CFL {n.dt_cfl0:.3g} x 2.5, viscous {n.dt_viscous:.3g} x 0.5" in line
    assert f"= {n.dt(0.0):.3g} at rest" in line


def test_no_factor_lengthens_the_soluble_bounds():
    """The bulk-diffusion and exchange limits (positivity of C, no overshoot of the equilibrium) are bounds, not
    rules of thumb: the surfactant factor scales only the surface diffusion, and dt_factor > 1 not them at all
    (with the exchange limit at 3x the sub-step, the Bi = 500 drop at rest left its equilibrium: test_soluble)."""
    _, values, setup = scene_setup("soluble_drop", 2, 10, Bi="500", soluble_in="bulk")
    for dt_factor, surfactant in ((1.0, 4.0), (1.5, 1.0), (0.5, 4.0)):
        num = derive(setup, dt_factor, surfactant=surfactant)
        assert num.dt_exchange < num.dt_surface_diffusion  # the exchange is the binding limit here
        assert num.surfactant_substep() == pytest.approx(min(dt_factor, 1.0) * num.dt_exchange, rel=1e-15)
    assert derive(setup, 0.5, surfactant=4.0).surfactant_substep() < derive(setup).surfactant_substep()
