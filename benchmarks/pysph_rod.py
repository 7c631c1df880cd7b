"""PySPH's own surface-tension example, the equilibrium rod (pysph/examples/surface_tension/equilibrium_rod.py),
run in PySPH's environment with one of its schemes, for the time-against-error front of time_vs_error.py.

The case is tisph's 2D static drop in other units: a drop of radius R = 0.25 in a fully periodic 1 x 1 box
(4R), sigma = rho = 1, nu = 0.05, so La = sigma rho R / eta^2 = 100, density and viscosity ratios 1, exact
Laplace jump sigma / R = 4; its time unit is the capillary time sqrt(rho R^3 / sigma) = 0.125 of PySPH's.
The example runs as PySPH ships it (quintic kernel, h = 1.5 dx, its c0, dt, equations and integrator), with
one change: the resolution line `nx = 50` (R/dx = 12.5) is set to --nx. The Laplace jump is measured as
tisph measures it (tisph/scenes/drops.py, laplace_jump: mean p over r < R - 3h minus r > R + 3h) and also
as the example's own post-processing does (particles with N < 1, inside r < R minus outside).

    .pysph-venv/bin/python benchmarks/pysph_rod.py --scheme adami --nx 40 --tf 1.25 --out DIR

writes DIR/result.json: scheme, nx, R/dx, dt, steps, the output times (capillary units) and both jumps, and
wall_s (the whole Application.run: setup, PySPH's compile unless its cache has it, the time loop).
"""
import argparse
import json
import re
import sys
import time
import types
from pathlib import Path

import numpy as np

R = 0.25
CAPILLARY_TIME = np.sqrt(R**3)  # rho = sigma = 1
SCHEMES = ("morris", "tvf", "adami_stress", "adami", "shadloo")


def load_case(nx: int):
    """The example module with its resolution line set to nx (everything else as shipped)."""
    import pysph.examples.surface_tension.equilibrium_rod as shipped

    path = Path(shipped.__file__)
    source, count = re.subn(r"^nx = 50$", f"nx = {nx}", path.read_text(), flags=re.M)
    if count != 1:
        sys.exit(f"error: {path} has no single line 'nx = 50' to set the resolution (PySPH version changed?)")
    module = types.ModuleType("pysph_rod_case")
    module.__file__ = str(path)
    exec(compile(source, str(path), "exec"), module.__dict__)
    return module


def jumps(files, h):
    """Output times (capillary units) and the Laplace jump both ways, from the Application's output files."""
    from pysph.solver.utils import load

    t, ours, example = [], [], []
    for f in files:
        data = load(f)
        fluid = data["arrays"]["fluid"]
        r, p = np.hypot(fluid.x, fluid.y), fluid.p
        t.append(data["solver_data"]["t"] / CAPILLARY_TIME)
        ours.append(float(p[r < R - 3 * h].mean() - p[r > R + 3 * h].mean()))
        bulk = fluid.N < 1
        example.append(float(p[bulk & (r < R)].mean() - p[bulk & (r >= R)].mean()))
    return t, ours, example


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scheme", choices=SCHEMES, required=True)
    ap.add_argument("--nx", type=int, default=50, help="particles across the box (R/dx = nx / 4)")
    ap.add_argument("--tf", type=float, default=1.25, help="end time in PySPH's units (1.25 = 10 capillary times)")
    ap.add_argument("--outputs", type=int, default=80, help="output files over [0, tf]")
    ap.add_argument("--max-steps", type=int, default=None, help="stop early (a warm-up that only compiles)")
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    case = load_case(args.nx)
    out = Path(args.out)
    pfreq = max(1, int(round(args.tf / args.outputs / case.dt)))
    argv = ["--scheme", args.scheme, "--tf", str(args.tf), "--pfreq", str(pfreq), "-d", str(out), "-q"]
    if args.max_steps:
        argv += ["--max-steps", str(args.max_steps)]
    app = case.MultiPhase(fname="rod")
    start = time.perf_counter()
    app.run(argv)
    wall = time.perf_counter() - start
    t, ours, example = jumps(app.output_files, case.h0)
    result = {"scheme": args.scheme, "nx": args.nx, "res": args.nx * R, "h_over_dx": case.hdx, "dt": case.dt,
              "steps": int(app.solver.count), "tf": args.tf, "t": t, "laplace_dp": ours,
              "laplace_dp_example": example, "laplace_dp_exact": 1.0 / R, "wall_s": wall,
              "pysph_version": __import__("pysph").__version__}
    (out / "result.json").write_text(json.dumps(result) + "\n")


if __name__ == "__main__":
    main()
