"""How well does the discrete surface force hold a deformed drop together? The tension pull of one half.

For any closed surface, the capillary force on the half x > 0, integral of alpha kappa n over that half, equals
alpha times the length of the cut (the boundary conormal integral): 2 pi b for a spheroid with semi-axes
(a, b, b) cut at x = 0, 2 for an ellipse in 2D (alpha = 1). The CSF force of a particle is alpha kappa_i grad c_i
V_i = alpha kappa_i A_i n_i (interface.py, P10), so the SPH pull is sum over band particles with x > 0 of
kappa_i A_i n_x,i. A drop in shear is held by this pull: a pull p % weak acts like a surface tension p % low,
i.e. Ca and, to first order, D p % high. The drops are volume-preserving spheroids (b = a^-1/2; 2D ellipses
b = 1/a) on the lattice, as the shear runs start, with D = (a - b)/(a + b); one refresh of the solver, no step.
Also the band's total area sum A_i against the exact surface area.

    python benchmarks/tension_pull.py [--res 6,8,10] [--a 1,1.36,1.6] [--dim 3]

Writes benchmarks/results/tension_pull-<dim>d.json (with the commit).
"""
import argparse
import json
import math
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def spheroid_area(a, b):
    if a == b:
        return 4 * math.pi * a * a
    e = math.sqrt(1 - b * b / (a * a))
    return 2 * math.pi * b * b * (1 + a / (b * e) * math.asin(e))


def ellipse_perimeter(a, b):  # Ramanujan's second approximation (relative error ~1e-10 at these shapes)
    h = ((a - b) / (a + b)) ** 2
    return math.pi * (a + b) * (1 + 3 * h / (10 + math.sqrt(4 - 3 * h)))


def measure(dim, res, a):
    from tisph.model.numerics import derive
    from tisph.model.setup import FLUID
    from tisph.scenes import SCENES
    from tisph.sph.solver import Solver, init_taichi

    init_taichi("cpu", "f64")
    scene = SCENES["static_drop"]
    values = scene.resolve({"box": "4"})
    setup = scene.build(values, dim, res)
    b = a ** -0.5 if dim == 3 else 1.0 / a
    inside = (setup.x[:, 0] / a) ** 2 + ((setup.x[:, 1:] / b) ** 2).sum(axis=1) < 1.0
    setup.phase = ((setup.kind == FLUID) & inside).astype(int)
    sim = Solver(setup, derive(setup), values["density_error_bound"])
    sim.refresh()
    snap = sim.snapshot()
    band = snap["has_normal"] == 1
    right = band & (snap["x"][:, 0] > 0)
    pull = float(np.sum(snap["curvature"][right] * snap["area"][right] * snap["normal"][right, 0]))
    exact_pull = 2 * math.pi * b if dim == 3 else 2.0
    area = float(snap["area"][band].sum())
    exact_area = spheroid_area(a, b) if dim == 3 else ellipse_perimeter(a, b)
    return {"dim": dim, "res": res, "a": a, "b": b, "D": (a - b) / (a + b), "pull": pull, "pull_exact": exact_pull,
            "pull_rel_error": pull / exact_pull - 1, "area": area, "area_exact": exact_area,
            "area_rel_error": area / exact_area - 1}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--res", default="6,8,10")
    ap.add_argument("--a", default="1,1.36,1.6")
    ap.add_argument("--dim", type=int, default=3)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results"))
    args = ap.parse_args()
    from tisph.studies.jobs import provenance

    rows = []
    for a in (float(v) for v in args.a.split(",")):
        for res in (float(v) for v in args.res.split(",")):
            rows.append(measure(args.dim, res, a))
            r = rows[-1]
            print(f"{args.dim}D R/dx {res:g}, D = {r['D']:.3f}: pull {r['pull_rel_error']:+.2%}, "
                  f"area {r['area_rel_error']:+.2%}", flush=True)
    record = {**provenance("python benchmarks/tension_pull.py"), "rows": rows}
    out = Path(args.out) / f"tension_pull-{args.dim}d.json"
    out.write_text(json.dumps(record, indent=1) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
