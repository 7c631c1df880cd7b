"""What a job of the GPU campaign is: a 3D run in the half box (half_y) in one of two precisions, writing ROWS
diagnostics rows; and its particles and time steps at a resolution, counted without building it."""
from __future__ import annotations

import math
from dataclasses import replace

DIM = 3
SCENE, BOX = "shear_drop", {"half_y": True}  # throughput's box: the clean drop in the half 8R x 4R x 4R box
TERMS = "surface_tension_half_y"  # this box's entry in benchmarks/throughput.py's TERMS (stage 1 runs its --worker)
PRECISIONS = ("f32", "f64")
SMALL_RES = 4  # the build whose dt limits are scaled to the target resolution
ROWS = 50  # diagnostics rows of a case (--output-interval t_end / ROWS; a row costs a snapshot on the host)


def resolve(preset: str | None):
    """(scene, values, t_end) of a preset (or the throughput box) in the half box."""
    from tisph.scenes import SCENES
    from tisph.scenes.presets import apply_preset

    if preset is None:
        return SCENES[SCENE], SCENES[SCENE].resolve(dict(BOX)), None
    name, overrides, t_end = apply_preset(preset, None, dict(BOX), None, DIM)
    return SCENES[name], SCENES[name].resolve(overrides), t_end


def particles(scene, values: dict, res: int) -> tuple[int, int]:
    """(total, fluid) particles of a run, without building it: the scene's estimate_particles; fluid = the box
    lattice."""
    from tisph.scenes.base import box_bounds

    lo, hi = box_bounds(values, DIM)
    if values.get("half_y"):
        lo[1] = 0.0
    cells = [int(round((hi[a] - lo[a]) * res)) for a in range(DIM)]
    fluid = math.prod(cells)
    return int(scene.estimate_particles(values, DIM, res)), fluid


def res_for(n_fluid: float) -> int:
    """The half box's R/dx for about n_fluid fluid particles (64 R^3 of fluid)."""
    return max(3, round((n_fluid / 64.0) ** (1 / 3)))


def time_steps(scene, values: dict, res: int, t_end: float) -> dict:
    """Steps to t_end at res: numerics.derive on a SMALL_RES build with its spacing set to the target's (the
    numerics depend on the particles only through dx, so every limit is derived at the target h)."""
    from tisph.model.numerics import derive_from

    setup = scene.build(values, DIM, SMALL_RES)
    setup = replace(setup, dx=1.0 / res)
    num = derive_from(setup, values)
    alpha_max = setup.surfactant.alpha_hat if setup.surfactant is not None else setup.alpha  # Solver.alpha_max
    dt = num.dt(abs(setup.u_wall), alpha_max)  # |v|max ~ the wall speed
    return {"dt": dt, "steps": math.ceil(t_end / dt), "surfactant_substeps": num.surfactant_substeps(dt),
            "surfactant": setup.surfactant is not None,  # each limit times its safety factor:
            "limits": {**num.limits(abs(setup.u_wall), alpha_max),
                       "surfactant": num.surfactant_substep()}}
