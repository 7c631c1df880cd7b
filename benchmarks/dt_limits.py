"""Where does each time-step limit really fail? One limit scaled at a time, the solver driven directly.

`dt_factor` (allowed 0.05-1.5) scales all limits of docs/equations.md DT together, and each limit has its own
factor under it (`cfl_factor`, ...). Here one limit's own factor is set to f = 1, 1.5, 2, 3, 4, 6, 8 and the
others are kept at 1, in a case where that limit binds by a wide
margin, so the step is f times that limit until another one takes over (`binding_share` says how many steps
the scaled limit set):
  cfl        Couette start-up at Re = 10 (the viscous limit 11x looser), t = 1, error: L2 of u_x(z) against
             the Fourier series;
  viscous    Couette start-up at Re = 0.05 (the CFL limit 16x looser), t = 0.1, the same error;
  capillary  static drop, La = 1e5, R/dx = 30, density_variation 3 %, t = 0.5, error: the Laplace jump of
             the mean over t in [0.25, 0.5] (in the start-up transient: a blow-up shows, a small change does
             not). The sound speed follows the capillary pressure, c^2 >= dp_cap / (rho delta), so the CFL
             limit is only sqrt(2 pi delta R / h) times the capillary one: 1.37x looser at delta = 1 % and
             2.38x at 3 % (R/dx = 30; at 5 % the start-up density error passes 10 %); beyond that factor
             the CFL limit sets the step (binding_share < 1);
  surfactant surface diffusion of a k = 2 mode, Pe_s = 0.05 (its sub-step limit sets ~30 sub-steps), t = 0.05,
             error: the decay rate against k^2 D_s / R^2; the sub-step limit is scaled.
A run fails when the solver stops it (NaN, speed above the sound speed, density error past 10 %, Gamma < 0)
or when its error exceeds 10x the f = 1 error (an instability that the checks did not catch).
Writes benchmarks/results/dt_limits.json (with the commit) and .png. The largest factor that passes is each
limit's upper bound, STEP_FACTOR_MAX in tisph/model/numerics.py (tests/test_numerics.py checks the two agree).

    python benchmarks/dt_limits.py [--factors 1,1.5,2,3,4,6,8] [--limits cfl,viscous,capillary,surfactant]
"""
import argparse
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import figure, finish  # noqa: E402
from tisph.model.numerics import Numerics, derive_from  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def scaled(base: Numerics, limit: str, factor: float) -> Numerics:
    """The derived numerics with one limit's own safety factor (`<limit>_factor`, DT) set to factor, also beyond
    the range the scene parameter allows (tisph.model.numerics.STEP_FACTOR_MAX, which this benchmark sets)."""
    return dataclasses.replace(base, **{f"{limit}_factor": factor})


CASES = {  # limit: (scene, dim, res, overrides, t_end)
    "cfl": ("couette", 2, 10, {"Re": 10.0}, 1.0),
    "viscous": ("couette", 2, 10, {"Re": 0.05}, 0.1),
    "capillary": ("static_drop", 2, 30, {"La": 1e5, "density_variation": 0.03}, 0.5),
    "surfactant": ("surfactant_diffusion", 2, 10, {"Pe_s": 0.05}, 0.05),
}


def run(limit, factor):
    from tisph.scenes import SCENES
    from tisph.sph.solver import NumericalFailure, Solver, init_taichi

    init_taichi("cpu", "f64")
    scene_name, dim, res, overrides, t_end = CASES[limit]
    scene = SCENES[scene_name]
    values = scene.resolve({k: str(v) for k, v in overrides.items()})
    setup = scene.build(values, dim, res)
    base = derive_from(setup, values)
    sim = Solver(setup, base, values["density_error_bound"])
    sim.numerics = scaled(base, limit, factor)
    history, binding, steps, substeps = [], 0, 0, []
    out = {"limit": limit, "factor": factor, "scene": scene_name, "res": res, "overrides": overrides}
    try:
        while sim.t < t_end - 1e-12:
            lim = sim.numerics.limits(sim.v_max(), sim.alpha_max())
            binding += min(lim, key=lim.get) == limit
            if limit == "surfactant":
                substeps.append(sim.numerics.surfactant_substeps(sim.next_dt()))
            sim.step()
            steps += 1
            history.append({"t": sim.t, **sim.measure(), **scene.columns(sim, values, sim.snapshot())})
    except NumericalFailure as err:
        return {**out, "status": "failed", "failure": str(err).split(" at ")[0], "t_failed": sim.t, "steps": steps}
    metrics = scene.metrics(sim, values, history)
    error = {"cfl": "profile_l2_error", "viscous": "profile_l2_error", "capillary": "laplace_rel_error",
             "surfactant": "decay_rate_rel_error"}[limit]
    value = metrics.get(error, history[-1].get(error))
    return {**out, "status": "ok", "steps": steps, "error": float(value), "binding_share": binding / steps,
            "substeps_mean": float(np.mean(substeps)) if substeps else None,
            "density_error_max": float(max(h["density_error_max"] for h in history))}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--factors", default="1,1.5,2,3,4,6,8")
    ap.add_argument("--limits", default=",".join(CASES))
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results"))
    args = ap.parse_args()
    from tisph.studies.jobs import provenance

    results = {}
    for limit in args.limits.split(","):
        rows = []
        for f in (float(x) for x in args.factors.split(",")):
            row = run(limit, f)
            if row["status"] == "ok" and rows and rows[0].get("error") and row["error"] > 10 * rows[0]["error"]:
                row["status"] = "failed"
                row["failure"] = f"error {row['error']:.3g} > 10x the f = 1 error"
            rows.append(row)
            print(json.dumps(row), flush=True)
            if row["status"] == "failed":
                break
        results[limit] = rows
    out = Path(args.out)
    record = {**provenance("python benchmarks/dt_limits.py"), "results": results}
    (out / "dt_limits.json").write_text(json.dumps(record, indent=1) + "\n")
    fig, ax = figure(figsize=(7, 4.5), dpi=110)
    for limit, rows in results.items():
        ok = [r for r in rows if r["status"] == "ok"]
        line, = ax.semilogy([r["factor"] for r in ok], [r["error"] for r in ok], "o-", label=limit)
        for r in rows:
            if r["status"] == "failed":
                ax.axvline(r["factor"], color=line.get_color(), ls=":", lw=1)
    finish(fig, ax, out / "dt_limits.png", "factor on the one limit (dotted: first failing factor)",
           "error of the case", "time-step limits: error against the factor on each limit")
    print(f"wrote {out / 'dt_limits.json'} and .png")


if __name__ == "__main__":
    main()
