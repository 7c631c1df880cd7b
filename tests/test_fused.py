"""The fused step (Solver._cycle: one kernel launch a step) against the staged one (a launch per stage):
bitwise the same state after many steps, for every compile-time branch of the step: walls and surface tension
with surfactant (2D), several surfactant sub-steps a step (Pe_s = 0.2), the 3D half box with its symmetry
plane, a periodic clean drop without walls, and a soluble surfactant in both phases (bulk diffusion and
exchange, sub-steps, the bulk limiter)."""
import numpy as np
import pytest

from builders import scene_solver
from tisph.app.run import RunRequest, prepare
from tisph.sph.solver import init_taichi

SLOW = pytest.mark.slow  # the fast tier keeps one case: the static drop (walls off, surface tension on)
CASES = [  # (preset or scene, dim, res, steps, overrides)
    pytest.param("fig2-surfactant", 2, 6, 60, {}, marks=SLOW, id="fig2-surfactant-2d"),
    pytest.param("dilution", 2, 5, 30, {}, marks=SLOW, id="dilution-2d"),
    pytest.param("fig2-surfactant", 3, 3, 6, {"half_y": "true"}, marks=SLOW, id="fig2-surfactant-3d"),
    pytest.param("static_drop", 2, 6, 60, {}, id="static_drop-2d"),
    pytest.param("fig7-tipstreaming", 2, 6, 40, {"soluble_in": "both", "Bi": "20", "Pe_b": "0.3",
                                                 "adsorption_depth": "20"}, marks=SLOW, id="fig7-tipstreaming-2d"),
]


def final_state(name, dim, res, steps, overrides, fused):
    preset = name if "-" in name or name == "dilution" else None
    prep = prepare(RunRequest(scene=None if preset else name, preset=preset, dim=dim, res=res, out="unused",
                              overrides=dict(overrides)))
    init_taichi("cpu", "f64")
    sim = scene_solver(prep.setup, prep.values, fused=fused)
    substeps = []
    for _ in range(steps):
        dt = sim.step()
        if sim.surfactant is not None:
            substeps.append(prep.numerics.surfactant_substeps(dt))
    return sim.state(), substeps


@pytest.mark.parametrize("name, dim, res, steps, overrides", CASES)
def test_fused_step_is_bitwise_the_staged_step(name, dim, res, steps, overrides):
    case = (name, dim, res, steps, overrides)
    staged, substeps = final_state(*case, fused=False)
    fused, _ = final_state(*case, fused=True)
    if name in ("dilution", "fig7-tipstreaming"):
        assert min(substeps) > 1  # the branch where Python takes the sub-steps after the first
    for key in staged:
        assert np.array_equal(staged[key], fused[key]), key
